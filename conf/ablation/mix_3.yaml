# @package _global_
# 3 translation and 3 rotation mixture components
ablation: mix_3
n_mix_trans: 3
n_mix_rot: 3
