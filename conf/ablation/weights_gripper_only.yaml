# @package _global_
# only the gripper term (thesis Figure 5-2)
ablation: weights_gripper_only
alpha: 0.0
beta: 0.0
gamma: 1.0
