#!/usr/bin/env bash
# Runs inside a network namespace of its own (`unshare -n`), so that the cluster's daemons
# listen on loopback only: starts a one-node cluster, submits an experiment with `uee slurm
# --submit`, waits for the merge job, then deletes one shard and corrupts another and submits
# again (only those two are rerun), and stops the daemons it started.
#
#   unshare -n tests/slurm/sweep-on-cluster.sh UEE EXPERIMENT.toml WORKDIR TASKS
set -euo pipefail
uee=$1 experiment=$2 work=$3 tasks=$4
here=$(cd "$(dirname "$0")" && pwd)
ip link set lo up
# A second loopback address: glibc's getaddrinfo(AI_ADDRCONFIG), which the daemons use to bind,
# finds no IPv4 address to offer when 127.0.0.1 is the only one.
ip addr add 127.0.0.2/8 dev lo
"$here/cluster.sh" start "$work/cluster" >/dev/null
trap '"$here/cluster.sh" stop "$work/cluster"' EXIT
export SLURM_CONF="$work/cluster/slurm.conf"

# Submits, then waits until the jobs have left the queue; fails fast if the merge cannot run.
submit_and_wait() {
  "$uee" slurm "$experiment" --tasks "$tasks" --out "$work/run" --submit | tee -a "$work/submit.txt"
  local ids merge
  ids=$(tail -1 "$work/submit.txt" | grep -oE 'job [0-9]+' | awk '{print $2}' | paste -sd, -)
  merge=${ids##*,}
  for _ in $(seq 1 600); do
    [ -z "$(squeue -h -j "$ids" 2>/dev/null)" ] && return 0
    if squeue -h -j "$merge" -o '%r' 2>/dev/null | grep -q DependencyNeverSatisfied; then
      echo "a shard task failed; logs:" >&2
      cat "$work"/run/slurm/logs/* >&2 || true
      return 1
    fi
    sleep 0.5
  done
  echo "the jobs did not finish in 300 s" >&2
  return 1
}

submit_and_wait
cp -r "$work/run/results" "$work/first-results"
# An interrupted task's shard is missing, a damaged one fails its checksum: both are rerun.
rm "$work/run/shards/shard-1-of-$tasks.json"
sed -i 's/"e_last60":1\./"e_last60":2./' "$work/run/shards/shard-2-of-$tasks.json"
rm -r "$work/run/results"
submit_and_wait
grep -q "running the other 2" "$work/submit.txt"
echo "cluster run done"
