# Primary config of the `export_contexts` stage: python src/export_contexts.py [key=value ...]
defaults:
  - config
  - _self_

stage: export_contexts
