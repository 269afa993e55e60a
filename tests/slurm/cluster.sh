#!/usr/bin/env bash
# A one-node SLURM cluster on this machine, from Debian's packages, for the tests and for trying
# `uee slurm` on a laptop: munged, slurmctld and slurmd. Run it in a network namespace of its own
# (`unshare -n`, as tests/slurm/sweep-on-cluster.sh does) and the daemons are reachable on
# loopback only.
#
#   tests/slurm/cluster.sh install      # apt-get install slurmd slurmctld slurm-client munge (root)
#   tests/slurm/cluster.sh start DIR    # config, state, logs and pid files under DIR
#   tests/slurm/cluster.sh stop DIR     # stops exactly the daemons that start started
#
# After start, `export SLURM_CONF=DIR/slurm.conf` points sbatch, squeue and sacct at it.
set -euo pipefail

cmd=${1:?usage: cluster.sh install|start DIR|stop DIR}

case "$cmd" in
install)
  if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v munged >/dev/null \
     || ! command -v sbatch >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq --no-install-recommends slurmd slurmctld slurm-client munge >/dev/null
  fi
  ;;
start)
  dir=$(realpath -m "${2:?start needs a folder}")
  mkdir -p "$dir"/{state,spool,munge}
  chmod 700 "$dir/munge"
  node=$(hostname -s)
  cpus=$(nproc)
  mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 * 3 / 4 ))
  # munge: our own key and socket, so nothing system-wide is touched.
  dd if=/dev/urandom of="$dir/munge/munge.key" bs=1 count=1024 status=none
  chmod 400 "$dir/munge/munge.key"
  munged --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/seed"
  cat > "$dir/slurm.conf" <<CONF
ClusterName=uee-test
SlurmctldHost=$node(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$dir/munge/munge.socket
CredType=cred/munge
SlurmctldPort=46817
SlurmdPort=46818
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=3600
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF="$dir/slurm.conf"
  slurmctld -f "$dir/slurm.conf"
  slurmd -f "$dir/slurm.conf"
  # Wait until the node takes jobs.
  for _ in $(seq 1 60); do
    if sinfo -h -o '%T' 2>/dev/null | grep -Eq '^(idle|mixed|allocated)'; then
      # The daemons' pids, for stop (and for a test to check they are gone).
      cat "$dir/munge/munged.pid" "$dir/slurmctld.pid" "$dir/slurmd.pid" > "$dir/pids"
      echo "cluster up: export SLURM_CONF=$dir/slurm.conf"
      exit 0
    fi
    sleep 0.5
  done
  echo "the cluster did not come up; logs in $dir" >&2
  tail -5 "$dir/slurmctld.log" "$dir/slurmd.log" >&2 || true
  exit 1
  ;;
stop)
  dir=$(realpath -m "${2:?stop needs a folder}")
  # slurmd, slurmctld, then munged; from the pids recorded at start, else the pid files.
  pids=$(tac "$dir/pids" 2>/dev/null || cat "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid" 2>/dev/null || true)
  for pid in $pids; do
    kill "$pid" 2>/dev/null || true
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
  ;;
*)
  echo "usage: cluster.sh install|start DIR|stop DIR" >&2
  exit 2
  ;;
esac
