#!/usr/bin/env bash
# Regenerates the committed pymdp cases with pymdp itself and fails if any byte differs.
#   bash tests/pymdp/regenerate.sh        (makes target/pymdp-venv from PyPI the first time)
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=target/pymdp-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q numpy==2.4.6 inferactively-pymdp==1.0.4
fi
"$venv/bin/python" tests/pymdp/generate_learning.py
"$venv/bin/python" tests/pymdp/generate_planning.py
git diff --exit-code --stat -- tests/golden/pymdp_learning.json tests/golden/pymdp_planning.json
echo "the committed pymdp cases are what pymdp 1.0.4 writes"
