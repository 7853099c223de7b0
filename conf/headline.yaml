# Primary config of the `headline` stage: python src/headline.py [key=value ...]
defaults:
  - config
  - _self_

stage: headline
