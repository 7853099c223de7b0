# @package _global_
# The thesis's ablations as one Hydra sweep: one job per file in conf/ablation/ (each holds
# only what it changes from the defaults), run in parallel by the launcher.
#   python src/ablations.py                 # the default sweep
#   python src/ablations.py seed=0,1,2      # repeated runs: every ablation with three seeds
hydra:
  mode: MULTIRUN
  sweeper:
    params:
      ablation: glob(*)
