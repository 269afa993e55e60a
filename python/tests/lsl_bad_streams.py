"""Streams `uee control --lsl` must refuse, each at the start with a message naming it, run by
test_lsl.py in a network namespace of its own:

    python lsl_bad_streams.py UEE_BIN WORKDIR CONFIG     (writes WORKDIR/bad.json)
"""
import json
import subprocess
import sys
from pathlib import Path

import pylsl

uee_bin, work, config = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
(work / "bad.toml").write_text("resolve_timeout = 3.0\n")


def outlet(name, labels, fmt, source):
    info = pylsl.StreamInfo(name, "Gaze", len(labels), 250.0, fmt, source)
    chans = info.desc().append_child("channels")
    for label in labels:
        chans.append_child("channel").append_child_value("label", label)
    return pylsl.StreamOutlet(info)


cases = {
    "strings": [("tracker", ["x"], "string", "a")],
    "no y": [("tracker", ["x", "pupil"], "double64", "a")],
    "unknown channel": [("tracker", ["x", "y", "mood"], "double64", "a")],
    "two trackers": [("tracker", ["x", "y"], "double64", "a"), ("tracker", ["x", "y"], "double64", "b")],
    "none": [],
}
out = {}
for case, streams in cases.items():
    outlets = [outlet(*s) for s in streams]
    run = subprocess.run([uee_bin, "control", "--lsl", "--lsl-config", work / "bad.toml", "--config", config],
                         capture_output=True, text=True, timeout=60)
    out[case] = [run.returncode, run.stderr[-600:]]
    del outlets
(work / "bad.json").write_text(json.dumps(out))
