# @package _global_
# context variant 'none' (thesis Table 5-3)
ablation: context_none
context: none
