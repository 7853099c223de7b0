# Primary config of the `train_encoder` stage: python src/train_encoder.py [key=value ...]
defaults:
  - config
  - _self_

stage: train_encoder
