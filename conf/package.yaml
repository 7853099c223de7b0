# Primary config of the `package` stage: python src/package.py
defaults:
  - config
  - _self_

stage: package
