# @package _global_
# The default profile: params.yaml's values as they are.
