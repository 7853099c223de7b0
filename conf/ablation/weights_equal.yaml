# @package _global_
# equal loss weights (thesis 5-4-1: the gripper term then dominates the loss)
ablation: weights_equal
alpha: 1.0
beta: 1.0
gamma: 1.0
