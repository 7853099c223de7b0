# Primary config of the `ablations` stage: a sweep of short decoder trainings, declared in
# conf/hparams_search/ablations.yaml, run in parallel by the joblib launcher (one job per core).
#   python src/ablations.py                 (on SLURM: hydra/launcher=slurm, see that file)
defaults:
  - config
  - override hydra/launcher: cores  # joblib, one job per core (hydra/launcher=slurm on a cluster)
  - override hparams_search: ablations
  - _self_

stage: ablations
sweep_summary: ${paths.reports}/ablations.csv   # the sweep's table, also under logs/multirun/
