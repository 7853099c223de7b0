# Primary config of the `preprocess` stage: python src/preprocess.py [key=value ...]
defaults:
  - config
  - _self_

stage: preprocess
