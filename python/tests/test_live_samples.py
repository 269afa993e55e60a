"""Raw samples in a live session: `uee control` (and `uee.LiveController.push`) with [signals] in
its config takes the tracker's, hand's and task's samples one line at a time and decides on each
step they close, through the same pipeline as `uee features`: every decision's signals, quality
and bins equal the recording's features row of that step, to the bit, and the log replays."""
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import uee

from test_features import ROOT, config_text, task

ORDER = {"task": 0, "hand": 1, "gaze": 2}


def sample_lines(t, gx, gy, pupil, hand, events):
    """The recording as JSON lines in time order, task events first, then hand, then gaze among
    samples of one time (the order `uee features` merges a recording's streams in)."""
    rows = []
    for tt, x, y, p in zip(t.tolist(), gx.tolist(), gy.tolist(), pupil.tolist()):
        rows.append((tt, 2, dict(stream="gaze", t=tt, x=None if math.isnan(x) else x, y=None if math.isnan(y) else y,
                                 pupil=p)))
    rows += [(float(h[0]), 1, dict(stream="hand", t=float(h[0]), x=float(h[1]), y=float(h[2]))) for h in hand]
    for when, e in events:
        rows.append((float(when), 0, dict(stream="task", t=float(when), **e)))
    rows.sort(key=lambda r: (r[0], r[1]))
    return [json.dumps(r[2]) for r in rows]


def uee_bin():
    path = Path(os.environ.get("UEE_BIN", ROOT / "target" / "debug" / "uee"))
    assert path.exists(), f"{path}: build the CLI first (cargo build -p uee), or set UEE_BIN"
    return path


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("live_samples")
    rng = np.random.default_rng(11)
    lines = sample_lines(*task(rng, 60.0, 250.0))
    (tmp / "rec.jsonl").write_text("\n".join(lines) + "\n")
    (tmp / "config.toml").write_text(config_text(250.0))
    run = subprocess.run([uee_bin(), "control", "--config", tmp / "config.toml", "--log", tmp / "log.jsonl"],
                         input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    decisions = [json.loads(d) for d in run.stdout.splitlines()]
    rows = uee.features(tmp / "rec.jsonl", tmp / "config.toml")
    return tmp, lines, decisions, rows


def test_each_decision_is_on_its_steps_features(session):
    tmp, lines, decisions, rows = session
    # Every step the samples settle is decided; at the end of the input the last one or two
    # (their samples after them never came) are not.
    assert len(rows) - 2 <= len(decisions) <= len(rows), (len(decisions), len(rows))
    signals = ["pupil_diameter", "gaze_entropy", "gaze_hand_lead", "look_ahead_ratio", "task_success"]
    bins = ["pupil_bin", "gte_bin", "ghlt_bin", "lat_bin", "task_bin"]
    for d, (_, r) in zip(decisions, rows.iterrows()):
        f = d["features"]
        assert d["t"] == r["t"] == f["end"] and "error" not in d
        for key in signals:
            ours = f[key]
            theirs = None if r[key] is None or (isinstance(r[key], float) and math.isnan(r[key])) else r[key]
            assert ours == theirs, (key, d["t"], ours, theirs)
        for key in ["samples", "valid_share", "effective_rate", "blinks", "longest_gap"]:
            assert f["quality"][key] == r[key], (key, d["t"])
        for k, key in enumerate(bins):
            theirs = None if math.isnan(r[key]) else int(r[key])
            assert d["bins"][k] == theirs, (key, d["t"], d["bins"], theirs)
    # Beliefs move, settings are chosen, and some modality was missing at some step.
    assert sum(d["choice_step"] for d in decisions) >= len(decisions) // 6
    assert any(None in d["bins"] for d in decisions) and any(None not in d["bins"][:4] for d in decisions)


def test_the_log_replays_and_the_python_controller_decides_the_same(session):
    tmp, lines, decisions, _ = session
    replay = subprocess.run([uee_bin(), "replay", tmp / "log.jsonl"], capture_output=True, text=True, timeout=300)
    assert replay.returncode == 0, replay.stderr
    summary = uee.replay(tmp / "log.jsonl")
    assert summary["lines"] == len(lines) and summary["decisions"] == summary["delivered"] == len(decisions)
    with uee.LiveController(tmp / "config.toml") as live:
        assert live.takes_samples
        ours = []
        for line in lines[: len(lines) // 2]:
            ours += live.push(json.loads(line))
        for line in lines[len(lines) // 2:]:
            ours += live.push_line(line)
    assert ours == decisions
    with pytest.raises(ValueError, match="use push"):
        uee.LiveController(tmp / "config.toml").step({"pupil": 1})


def test_bad_samples_are_refused_and_hold_the_setting(session):
    tmp, lines, decisions, _ = session
    with uee.LiveController(tmp / "config.toml") as live:
        for line in lines[:3000]:
            live.push_line(line)
        last = json.loads(lines[2999])
        cases = [
            (dict(stream="gaze", t=last["t"] - 1.0, x=0.5, y=0.5, pupil=3.0), "goes back from"),
            (dict(stream="eye", t=last["t"] + 0.001, x=0.5), "unknown stream"),
            (dict(stream="gaze", t=last["t"] + 0.001, x=0.5, y=0.5, pupil=3.0, colour=1), "unknown column \"colour\""),
            (dict(pupil_diameter=3.1, t=last["t"] + 0.001), "is a per-second signal"),
            (dict(t=last["t"] + 0.001, x=0.5, y=0.5), "needs its stream"),
            (dict(stream="hand", t=last["t"] + 0.001, x="left", y=0.5), "x"),
            (dict(stream="task", t=last["t"] + 0.001, kind="target", id=1, x=0.5, y=0.5), "radius"),
            (dict(stream="gaze", t=2e12, x=0.5, y=0.5, pupil=3.0), "t must be a time"),
            (dict(stream="gaze", t=last["t"] + 9e6, x=0.5, y=0.5, pupil=3.0), "more than 1000000 steps"),
        ]
        for sample, says in cases:
            out = live.push(sample)
            assert len(out) == 1 and says in out[0]["error"] and not out[0]["changed"], (sample, out)
            assert live.last_error == out[0]["error"]
        rest = []
        for line in lines[3000:]:
            rest += live.push_line(line)
    # The refused samples changed nothing: the rest of the session decides as it did without them.
    assert rest == decisions[len(decisions) - len(rest):] and len(rest) > 40
    # Lost gaze (null coordinates) is an invalid sample, taken, counted in the step's quality.
    with uee.LiveController(tmp / "config.toml") as live:
        assert live.push(dict(stream="gaze", t=0.0, x=None, y=None, pupil=0.0)) == [] and live.last_error is None


def test_a_session_of_samples_needs_a_calibration(tmp_path):
    text = config_text(250.0)
    bare = text[: text.index("[calibration]")]
    with pytest.raises(ValueError, match=r"calibration: a session of raw samples \(\[signals\]\) needs a \[calibration\]"):
        uee.LiveController(bare)
    # uee features needs none: it writes the signals without their bins.
    (tmp_path / "rec.jsonl").write_text(json.dumps(dict(stream="gaze", t=0.0, x=0.5, y=0.5, pupil=3.0)) + "\n")
    assert len(uee.features(tmp_path / "rec.jsonl", bare)) == 1
