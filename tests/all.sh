#!/usr/bin/env bash
# Every test: the Rust workspace, then the Python package `uee` (built from source into a venv
# from PyPI) against pymdp 1.0.4.   bash tests/all.sh
set -euo pipefail
cd "$(dirname "$0")/.."
python3 tests/architecture.py
cargo test --workspace --locked
source tests/venv.sh
echo "== pip install ./python (builds the native module with maturin)"
"$venv/bin/pip" install -q --force-reinstall --no-deps ./python
"$venv/bin/python" -m pytest -q python/tests
