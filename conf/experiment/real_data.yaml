# @package _global_
# The real Robobarista export, into folders of its own beside the synthetic run:
#   python src/<stage>.py experiment=real_data      (all stages: scripts/run_real_data.sh)
defaults:
  - override /data: dme_npy

paths:
  data: ${.root}/data/real
  models: ${.root}/models/real
  reports: ${.root}/reports/real
