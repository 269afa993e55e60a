#!/usr/bin/env bash
# Regenerates the committed pymdp cases with pymdp itself and fails if any byte differs.
#   bash tests/pymdp/regenerate.sh        (makes target/py-venv from PyPI the first time)
set -euo pipefail
cd "$(dirname "$0")/../.."
source tests/venv.sh
"$venv/bin/python" tests/pymdp/generate_learning.py
"$venv/bin/python" tests/pymdp/generate_planning.py
git diff --exit-code --stat -- tests/golden/pymdp_learning.json tests/golden/pymdp_planning.json
echo "the committed pymdp cases are what pymdp 1.0.4 writes"
