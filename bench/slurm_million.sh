#!/usr/bin/env bash
# One million operators, UEE against MT, as 16 array tasks on a one-node SLURM cluster started
# here (tests/slurm/cluster.sh, in a network namespace of its own), then the merge job; wall time
# of the whole, and the peak memory (/usr/bin/time -v) of one task's command and of the merge.
#
#   cargo build --release && sudo bench/slurm_million.sh [WORKDIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
uee="$here/target/release/uee"
work=$(realpath -m "${1:-/tmp/uee-million}")
rm -rf "$work" && mkdir -p "$work"
unshare -n bash -c '
  set -euo pipefail
  here=$1 uee=$2 work=$3
  ip link set lo up
  ip addr add 127.0.0.2/8 dev lo
  "$here/tests/slurm/cluster.sh" start "$work/cluster" >/dev/null
  trap "\"$here/tests/slurm/cluster.sh\" stop \"$work/cluster\"" EXIT
  export SLURM_CONF="$work/cluster/slurm.conf"
  t0=$(date +%s.%N)
  "$uee" slurm "$here/bench/million.toml" --tasks 16 --out "$work/run" --submit | tee "$work/submit.txt"
  ids=$(tail -1 "$work/submit.txt" | grep -oE "job [0-9]+" | awk "{print \$2}" | paste -sd, -)
  while [ -n "$(squeue -h -j "$ids" 2>/dev/null)" ]; do sleep 1; done
  t1=$(date +%s.%N)
  echo "cluster: 16 tasks and the merge in $(echo "$t1 - $t0" | bc) s wall"
' _ "$here" "$uee" "$work"
ls "$work/run/results"
# The same commands the tasks and the merge job ran, measured one at a time.
peak() { /usr/bin/time -v "$@" 2>&1 >/dev/null | awk -F: '/Maximum resident/ {print $2 " KiB"} /Elapsed/ {print "wall" $0}' | tr -s ' ' | paste -sd' ' -; }
echo "one task (shard 0/16, 62,500 operators): $(peak "$uee" run "$here/bench/million.toml" --threads 1 --shard 0/16 --out "$work/probe16")"
sed 's/operators = 1000000/operators = 500000/' "$here/bench/million.toml" > "$work/half.toml"
echo "one task of half the total (shard 0/8 of 500,000, again 62,500 operators): $(peak "$uee" run "$work/half.toml" --threads 1 --shard 0/8 --out "$work/probe8")"
echo "the merge of 16 shards: $(peak "$uee" merge "$work/run/shards" --out "$work/merge-probe")"
cmp "$work/run/results/per_operator.json" "$work/merge-probe/per_operator.json" && echo "the merge is reproducible"
