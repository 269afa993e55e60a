"""`uee.run` against `uee run`: the same files byte for byte (report.html aside, which carries the
command, the time and the wall time), the same numbers in its arrays, its frame and its errors."""
import os
import subprocess

import numpy as np
import pytest

import uee
from util import files

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
UEE = os.environ.get("UEE_BIN", os.path.join(ROOT, "target", "debug", "uee"))
MAIN = os.path.join(ROOT, "experiments", "main.toml")




def test_main_equals_the_cli(tmp_path):
    subprocess.run([UEE, "run", MAIN, "--out", str(tmp_path / "cli")], check=True, capture_output=True)
    results = uee.run(MAIN, threads=2)
    results.write(tmp_path / "py")
    ours, theirs = files(tmp_path / "py"), files(tmp_path / "cli")
    assert sorted(ours) == sorted(theirs)
    for name in theirs:
        if name != "report.html":
            assert ours[name] == theirs[name], name
    assert results.summary is results.files["summary.json"] and results.summary
    label = results.labels[0]
    assert set(results.conditions(label)) >= {"UEE", "MT", "Oracle"}
    e = results.outcomes[(label, "UEE")]["e_last60"]
    assert e.shape == (300,) and np.all((e >= 0) & (e <= 2))


def test_threads_change_nothing_and_pandas_is_long():
    text = open(MAIN).read().replace("operators = 300", "operators = 40")
    assert "operators = 40" in text
    one, two = uee.run(text, threads=1), uee.run(text, threads=2)
    for key, metrics in one.outcomes.items():
        for m, v in metrics.items():
            assert np.array_equal(v, two.outcomes[key][m]), (key, m)
    import pandas as pd
    frame = one.to_pandas()
    assert list(frame.columns) == ["scenario", "condition", "operator", "metric", "value"]
    assert len(frame) == sum(len(v) for m in one.outcomes.values() for v in m.values())
    assert isinstance(frame, pd.DataFrame)


def test_bad_input_is_an_exception():
    with pytest.raises(FileNotFoundError):
        uee.run("no/such/file.toml")
    with pytest.raises(ValueError, match="threads"):
        uee.run(MAIN, threads=0)
    with pytest.raises(ValueError, match="shard"):
        uee.run(MAIN, shard=(3, 2))
    with pytest.raises(TypeError):
        uee.run(12)
    with pytest.raises(ValueError, match="<text>"):
        uee.run("[experiment]\nname = 3\n")


def test_ctrl_c_stops_a_long_run():
    import signal
    import sys
    import time
    text = open(MAIN).read().replace("operators = 300", "operators = 30000")
    code = "import sys, uee; print('started', flush=True); uee.run(sys.stdin.read(), threads=2)"
    p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    p.stdin.write(text)
    p.stdin.close()
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    p.wait(timeout=30)
    stopped = time.monotonic() - t0
    err = p.stderr.read()
    assert "KeyboardInterrupt" in err, err
    assert stopped < 5.0, f"the run took {stopped:.1f} s to stop"


def test_reproduce_equals_the_cli(tmp_path):
    only = ["main", "ablation"]
    subprocess.run([UEE, "reproduce", "--only", ",".join(only), "--out", str(tmp_path / "cli")], check=True,
                   capture_output=True)
    rep = uee.reproduce(only=only, threads=2)
    assert rep.names == only and set(rep.results) == set(only)
    rep.write(tmp_path / "py")
    ours, theirs = files(tmp_path / "py"), files(tmp_path / "cli")
    assert sorted(ours) == sorted(theirs)
    for name in theirs:
        if name != "report.html":
            assert ours[name] == theirs[name], name
    assert rep.files["main"]["summary.json"] and rep.tables["ablation"]
    with pytest.raises(ValueError, match="nosuch"):
        uee.reproduce(only=["nosuch"])
    with pytest.raises(TypeError):
        uee.reproduce(only="main")


def test_simulate_equals_the_cli():
    import csv
    import io
    for condition, extra, kw in [("UEE", [], {}), ("MT", ["--type", "2"], {"cue_type": 2}),
                                 ("Oracle", ["--position", "-0.4", "--operator", "5"], {"position": -0.4, "operator": 5})]:
        out = subprocess.run([UEE, "simulate", "--condition", condition, *extra], check=True, capture_output=True,
                             text=True).stdout
        rows = list(csv.DictReader(io.StringIO(out)))
        trace = uee.simulate(condition, **kw)
        assert len(rows) == len(trace["setting"]) == 120
        for t, row in enumerate(rows):
            assert int(row["setting"]) == trace["setting"][t] and row["gain"] == trace["gain"][t]
            assert int(row["E"]) == trace["E"][t] and int(row["pupil"]) == trace["pupil"][t]
            assert int(row["success"]) == int(trace["success"][t]) and int(row["choice_step"]) == int(trace["choice_step"][t])
            if row["q_E_low"]:
                assert float(row["q_W0"]) == trace["q_W"][t][0] and float(row["q_E_high"]) == trace["q_E"][t][2]
            else:
                assert np.isnan(trace["q_E"][t]).all()
    with pytest.raises(ValueError, match="condition"):
        uee.simulate("Nope")
    with pytest.raises(ValueError, match="cue_type"):
        uee.simulate(cue_type=7)
    with pytest.raises(ValueError, match="position"):
        uee.simulate(position=2.0)
