# @package _global_
# The real Robobarista export: its own params file (pipelines/real/params.yaml, which selects
# data=dme_npy) and folders of its own beside the synthetic run:
#   python src/<stage>.py experiment=real_data      (all stages: dvc repro pipelines/real/dvc.yaml)
defaults:
  - override /params@_global_: real

paths:
  params: ${.root}/pipelines/real/params.yaml
  data: ${.root}/data/real
  models: ${.root}/models/real
  reports: ${.root}/reports/real
