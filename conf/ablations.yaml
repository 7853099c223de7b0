# Primary config of the `ablations` stage: python src/ablations.py [key=value ...]
defaults:
  - config
  - _self_

stage: ablations
