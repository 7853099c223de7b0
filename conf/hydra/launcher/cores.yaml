# @package hydra.launcher
# The stages' own sweeps (ablations, crossval) on this machine: Hydra's joblib launcher, one job per
# core, each job in a process of its own. On a SLURM cluster: hydra/launcher=slurm (slurm.yaml).
defaults:
  - joblib

n_jobs: -1      # one job per core
backend: loky
prefer: processes
