# @package _global_
# 10 translation and 10 rotation mixture components
ablation: mix_10
n_mix_trans: 10
n_mix_rot: 10
