# Primary config of the `crossval` stage: one job per fold of the cross-validated evaluation,
# run in parallel by the joblib launcher (one job per core; on SLURM: hydra/launcher=slurm).
defaults:
  - config
  - override hydra/launcher: joblib
  - override hparams_search: crossval
  - _self_

stage: crossval

hydra:
  launcher:
    n_jobs: -1      # one job per core
    backend: loky
    prefer: processes
