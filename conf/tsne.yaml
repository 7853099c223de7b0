# Primary config of the `tsne` stage: python src/tsne.py [key=value ...]
defaults:
  - config
  - _self_

stage: tsne
