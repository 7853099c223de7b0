# @package _global_
# context variant 'embedding' (thesis Table 5-3)
ablation: context_embedding
context: embedding
