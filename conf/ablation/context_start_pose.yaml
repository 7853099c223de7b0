# @package _global_
# context variant 'start_pose' (thesis Table 5-3)
ablation: context_start_pose
context: start_pose
