# @package _global_
# 1 translation and 1 rotation mixture components
ablation: mix_1
n_mix_trans: 1
n_mix_rot: 1
