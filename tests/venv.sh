# Sourced by tests/all.sh and tests/pymdp/regenerate.sh: the Python venv the tests use, made
# once from PyPI under target/ (numpy, scipy and pymdp pinned to the versions the cases came from).
venv=target/py-venv
if [ ! -x "$venv/bin/python" ]; then
  echo "== making $venv (numpy 2.4.6, scipy 1.17.1, inferactively-pymdp 1.0.4, pytest, pandas)"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q numpy==2.4.6 scipy==1.17.1 inferactively-pymdp==1.0.4 pytest pandas
fi
