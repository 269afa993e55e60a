#!/usr/bin/env bash
# Regenerates the committed pymdp cases with pymdp itself (its legacy Agent, and its JAX Agent in
# float64 for the batched agent's) and compares: every integer, string and
# action equal, every float within 1e-12 (OpenBLAS and NumPy pick their kernels by CPU, which moves
# the last bit; the Rust tests compare at 1e-9). On success the committed files are left as they were.
#   bash tests/pymdp/regenerate.sh        (makes target/py-venv from PyPI the first time)
set -euo pipefail
cd "$(dirname "$0")/../.."
source tests/venv.sh
committed=$(mktemp -d)
cp tests/golden/pymdp_learning.json tests/golden/pymdp_planning.json tests/golden/pymdp_batch.json "$committed/"
# The JAX Agent's cases on the second core while the legacy Agent's are written.
"$venv/bin/python" tests/pymdp/generate_batch.py &
batch=$!
"$venv/bin/python" tests/pymdp/generate_learning.py
"$venv/bin/python" tests/pymdp/generate_planning.py
wait "$batch"
for f in pymdp_learning pymdp_planning pymdp_batch; do
  "$venv/bin/python" tests/pymdp/compare.py "$committed/$f.json" "tests/golden/$f.json"
done
cp "$committed"/*.json tests/golden/
rm -rf "$committed"
echo "the committed pymdp cases are what pymdp 1.0.4 writes (to 1e-12)"
