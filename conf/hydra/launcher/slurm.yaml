# @package hydra.launcher
# Run the sweep's jobs on a SLURM cluster with Hydra's submitit launcher, no code change:
#   pip install hydra-submitit-launcher
#   python src/ablations.py hydra/launcher=slurm hydra.launcher.partition=<partition>
# (Point tracking.uri at an MLflow server the nodes can reach, or keep the SQLite store on a
# shared file system.)
defaults:
  - submitit_slurm

timeout_min: 60
cpus_per_task: 1
mem_gb: 4
tasks_per_node: 1
nodes: 1
setup:
  - export OMP_NUM_THREADS=1
