#!/usr/bin/env bash
# Regenerates the committed NumPy/SciPy statistics cases and fails if any byte differs.
#   bash tests/scipy/regenerate.sh        (makes target/py-venv from PyPI the first time)
set -euo pipefail
cd "$(dirname "$0")/../.."
source tests/venv.sh
"$venv/bin/python" tests/scipy/generate_stats.py
git diff --exit-code --stat -- tests/golden/scipy_stats.json
echo "the committed statistics cases are what numpy 2.4.6 and scipy 1.17.1 write"
