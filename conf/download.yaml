# Primary config of the `download` stage: python src/download.py [key=value ...]
defaults:
  - config
  - _self_

stage: download
