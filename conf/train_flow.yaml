# Primary config of the `train_flow` stage: python src/train_flow.py
# The deployed flow: the recipe the cross-validation scores (evaluate.flow), trained once on the
# pipeline's training split.
defaults:
  - config
  - _self_

stage: train_flow
