# Primary config of the `dtw_matrix` stage: python src/dtw_matrix.py [key=value ...]
defaults:
  - config
  - _self_

stage: dtw_matrix
