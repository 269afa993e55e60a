#!/usr/bin/env bash
# uee fit on 300 simulated pilot sessions of 120 s (issue 14's target: all free parameters with
# CIs in under 5 s). Usage: bash bench/fit.sh [runs]   (needs a release build: cargo build --release)
set -euo pipefail
runs=${1:-3}
uee=${UEE:-target/release/uee}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for schedule in balanced uee; do
  "$uee" pilot --operators 300 --steps 120 --schedule "$schedule" --out "$work/$schedule.csv" 2>/dev/null
  for free in default all; do
    args=()
    [ "$free" = all ] && args=(--free all)
    for ((i = 1; i <= runs; i++)); do
      start=$(date +%s.%N)
      "$uee" fit "$work/$schedule.csv" "${args[@]}" --out "$work/fit" > /dev/null
      end=$(date +%s.%N)
      printf '%-9s %-8s run %d: %.2f s\n' "$schedule" "$free" "$i" "$(echo "$end - $start" | bc)"
      rm -rf "$work/fit"
    done
  done
done
