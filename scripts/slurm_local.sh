#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, for the tests and for trying the cluster path:
#
#   scripts/slurm_local.sh start [DIR]   # munged, slurmctld and slurmd for this host, state in DIR
#   export SLURM_CONF=DIR/slurm.conf     # (start prints this line) then sbatch, sinfo, squeue work
#   scripts/slurm_local.sh stop [DIR]    # stops the three daemons by their PIDs
#
# DIR defaults to ${TMPDIR:-/tmp}/trajsynth-slurm-$(id -u). Needs Debian's slurm-wlm and munge
# (scripts/setup.sh installs them). No cgroups: processes are tracked by proctrack/linuxproc, and
# the daemons run in the foreground under this script's control, on ports of their own, so two
# clusters on one machine do not meet. Jobs finished are listed in DIR/log/jobcomp.log (there is no
# accounting database, so sacct has nothing to show).
set -euo pipefail

cmd=${1:-}
dir=${2:-${TMPDIR:-/tmp}/trajsynth-slurm-$(id -u)}

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

stop() {
  for daemon in slurmd slurmctld munged; do
    pidfile="$dir/run/$daemon.pid"
    if [ -f "$pidfile" ]; then
      pid=$(cat "$pidfile")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -9 "$pid" 2>/dev/null || true
      rm -f "$pidfile"
    fi
  done
}

start() {
  for exe in munged slurmctld slurmd sinfo; do
    command -v "$exe" >/dev/null || { echo "error: $exe not found: install slurm-wlm and munge (scripts/setup.sh)" >&2; exit 2; }
  done
  stop  # a cluster left in this folder by an earlier start
  mkdir -p "$dir"/{state,spool,log,run,munge}
  host=$(hostname)
  user=$(id -un)
  mem=$(awk '/MemTotal/ { print int($2 / 1024 * 0.8) }' /proc/meminfo)
  cpus=$(nproc)
  cat > "$dir/slurm.conf" <<EOF
ClusterName=trajsynth
SlurmctldHost=$host
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/run/slurmctld.daemon.pid
SlurmdPidFile=$dir/run/slurmd.daemon.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/log/jobcomp.log
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
  [ -f "$dir/munge/munge.key" ] || { head -c 1024 /dev/urandom > "$dir/munge/munge.key"; chmod 400 "$dir/munge/munge.key"; }
  munged --foreground --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/seed" \
    > "$dir/log/munged.out" 2>&1 &
  echo $! > "$dir/run/munged.pid"
  for _ in $(seq 50); do [ -S "$dir/munge/munge.socket" ] && break; sleep 0.1; done
  export SLURM_CONF="$dir/slurm.conf"
  slurmctld -D -f "$SLURM_CONF" > "$dir/log/slurmctld.out" 2>&1 &
  echo $! > "$dir/run/slurmctld.pid"
  slurmd -D -f "$SLURM_CONF" > "$dir/log/slurmd.out" 2>&1 &
  echo $! > "$dir/run/slurmd.pid"
  for _ in $(seq 100); do
    if sinfo -h -o '%t' 2>/dev/null | grep -qx idle; then
      echo "export SLURM_CONF=$SLURM_CONF"
      return 0
    fi
    sleep 0.2
  done
  echo "error: the SLURM node did not come up idle within 20 s; logs in $dir/log" >&2
  stop
  exit 1
}

case "$cmd" in
  start) start ;;
  stop) stop ;;
  *) echo "usage: $0 start|stop [DIR]" >&2; exit 2 ;;
esac
