# Primary config of the `train_decoder` stage: python src/train_decoder.py [key=value ...]
defaults:
  - config
  - _self_

stage: train_decoder
