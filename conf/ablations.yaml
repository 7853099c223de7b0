# Primary config of the `ablations` stage: a sweep of short decoder trainings, declared in
# conf/hparams_search/ablations.yaml, run in parallel by the joblib launcher (one job per core).
#   python src/ablations.py                 (on SLURM: hydra/launcher=slurm, see that file)
defaults:
  - config
  - override hydra/launcher: joblib
  - override hparams_search: ablations
  - _self_

stage: ablations
sweep_summary: ${paths.reports}/ablations.csv   # the sweep's table, also under logs/multirun/

hydra:
  launcher:
    n_jobs: -1      # one job per core
    backend: loky
    prefer: processes
