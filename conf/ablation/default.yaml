# @package _global_
# the thesis's model: loss weights 1/1/100, no dropout, 5+5 mixtures, full context
ablation: default

