# @package _global_
# The real Robobarista export: python src/<stage>.py experiment=real_data
defaults:
  - override /data: dme_npy
