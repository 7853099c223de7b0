# @package hydra.launcher
# Run a sweep's jobs on a SLURM cluster (Hydra's submitit launcher: one sbatch job array per sweep,
# each job's logs under <sweep dir>/.submitit/<job id>/):
#   python src/train_decoder.py -m dropout=0,0.2 hydra/launcher=slurm hydra.launcher.partition=<partition>
# On several hosts point tracking.uri at an MLflow server the nodes can reach (README: On a cluster):
# the SQLite store is for one machine. A local one-node cluster: scripts/slurm_local.sh start.
defaults:
  - submitit_slurm

partition: null  # the cluster's default partition
timeout_min: 60
cpus_per_task: 1
mem_gb: 4
tasks_per_node: 1
nodes: 1
array_parallelism: 16  # jobs of the sweep running at once, at most
setup:  # run on the node before each job
  - export OMP_NUM_THREADS=${hydra.launcher.cpus_per_task}
  - export PYTHONUNBUFFERED=1
