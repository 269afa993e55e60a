# Sourced by tests/all.sh and tests/pymdp/regenerate.sh: the Python venv the tests use, made
# once from PyPI under target/ (numpy, scipy and pymdp pinned to the versions the cases came from;
# matplotlib and seaborn because pymdp's own test_demos.py imports them; pymovements, the field's
# fixation detection, which python/tests/test_signals.py compares with), and pymdp 1.0.4's
# source distribution, whose own tests python/tests/test_pymdp_suite.py runs.
venv=target/py-venv
if [ ! -x "$venv/bin/python" ]; then
  echo "== making $venv (numpy 2.4.6, scipy 1.17.1, inferactively-pymdp 1.0.4, pytest, pandas, matplotlib, seaborn)"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q numpy==2.4.6 scipy==1.17.1 inferactively-pymdp==1.0.4 pytest pandas
fi
if ! "$venv/bin/python" -c "import seaborn" >/dev/null 2>&1; then
  "$venv/bin/pip" install -q matplotlib==3.11.2 seaborn==0.13.2
fi
if ! "$venv/bin/python" -c "import pymovements" >/dev/null 2>&1; then
  # The field's tool for fixations (python/tests/test_signals.py checks uee.signals against it).
  "$venv/bin/pip" install -q pymovements==0.28.0
fi
if ! "$venv/bin/python" -c "import pyxdf" >/dev/null 2>&1; then
  # The field's reader of XDF recordings (python/tests/test_xdf.py reads with it what uee reads).
  "$venv/bin/pip" install -q pyxdf==1.17.5
fi
if ! "$venv/bin/python" -c "import pylsl" >/dev/null 2>&1; then
  # The Lab Streaming Layer's Python end, whose wheel carries liblsl 1.18: the other end of
  # python/tests/test_lsl.py, and the liblsl uee loads there.
  "$venv/bin/pip" install -q pylsl==1.18.6
fi
if ! "$venv/bin/python" -c "import websocket" >/dev/null 2>&1; then
  # A DevTools-protocol client: python/tests/test_dashboard.py drives Debian's Chromium with it.
  "$venv/bin/pip" install -q websocket-client==1.9.2
fi
if [ ! -f target/pymdp-sdist/inferactively_pymdp-1.0.4.tar.gz ]; then
  echo "== downloading pymdp 1.0.4's source distribution (its own tests) from PyPI"
  "$venv/bin/pip" download -q --no-deps --no-binary :all: inferactively-pymdp==1.0.4 -d target/pymdp-sdist
fi
