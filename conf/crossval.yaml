# Primary config of the `crossval` stage: one job per fold of the cross-validated evaluation,
# run in parallel by the joblib launcher (one job per core; on SLURM: hydra/launcher=slurm).
defaults:
  - config
  - override hydra/launcher: cores  # joblib, one job per core (hydra/launcher=slurm on a cluster)
  - override hparams_search: crossval
  - _self_

stage: crossval
