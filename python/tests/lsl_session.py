"""The other end of `uee control --lsl`, run by test_lsl.py inside a network namespace of its own
(only loopback up): pylsl publishes a recording's gaze (250 Hz), hand (100 Hz) and task markers
at their real rates, on LSL's clock, and listens to uee's decisions and markers.

    python lsl_session.py UEE_BIN WORKDIR [unplug | jump | kill]     (writes WORKDIR/result.json)

With `jump`, the tracker's clock jumps 5 s ahead at 9 s (its later samples are stamped 5 s late).
With `kill`, uee is killed (SIGKILL) at 10 s, in the middle of its session.
With `unplug` (16 s of session), the tracker's outlet goes away from 9 s to 15 s of the recording (its samples
then are lost) and comes back with the same source id, as an unplugged tracker would.
"""
import csv
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pylsl

uee_bin, work = Path(sys.argv[1]), Path(sys.argv[2])
unplug = sys.argv[3:] == ["unplug"]
jump = sys.argv[3:] == ["jump"]
kill = sys.argv[3:] == ["kill"]
rec = work / "rec"
subprocess.run([uee_bin, "simulate", "--raw", rec, "--steps", "16" if unplug else "12", "--rate", "250", "--format",
                "jsonl"],
               check=True, capture_output=True)


def rows(name):
    with open(rec / name) as f:
        return list(csv.DictReader(f))


num = lambda v: float(v) if v not in ("", "nan") else math.nan
gaze = [(float(r["t"]), [num(r["x"]), num(r["y"]), num(r["pupil"])]) for r in rows("gaze.csv")]
hand = [(float(r["t"]), [float(r["x"]), float(r["y"])]) for r in rows("hand.csv")]
task = []
for r in rows("task.csv"):
    e = {"kind": r["kind"]}
    for k in ("id", "setting"):
        if r[k] != "":
            e[k] = int(r[k])
    for k in ("x", "y", "radius"):
        if r[k] != "":
            e[k] = float(r[k])
    task.append((float(r["t"]), json.dumps(e)))


def outlet(name, kind, labels, rate, fmt):
    info = pylsl.StreamInfo(name, kind, len(labels), rate, fmt, name + "-id")
    chans = info.desc().append_child("channels")
    for label in labels:
        chans.append_child("channel").append_child_value("label", label)
    return pylsl.StreamOutlet(info)


out_gaze = outlet("tracker", "Gaze", ["x", "y", "pupil"], 250.0, "double64")
out_hand = outlet("hand", "MoCap", ["x", "y"], 100.0, "double64")
out_task = outlet("task", "Markers", ["event"], 0.0, "string")

log = work / "log.jsonl"
err_file = open(work / "control.err", "w")
control = subprocess.Popen([uee_bin, "control", "--lsl", "--lsl-config", work / "lsl.toml", "--config",
                            rec / "config.toml", "--log", log, "--xdf", work / "session.xdf", "--dashboard"],
                           stderr=err_file, text=True)
# The session's dashboard, read as a page would (server-sent events): its LSL stream health.
frames = []


def dashboard():
    for _ in range(400):
        said = [l for l in (work / "control.err").read_text().splitlines() if "dashboard at" in l]
        if said:
            break
        time.sleep(0.05)
    url = said[0].split()[-1].replace("/?token=", "/events?token=")
    try:
        with urllib.request.urlopen(url, timeout=30) as events:
            for line in events:
                if line.startswith(b"data:"):
                    frames.append(json.loads(line[5:]))
    except OSError:
        pass  # the session ended


threading.Thread(target=dashboard, daemon=True).start()
decisions_info = pylsl.resolve_byprop("name", "uee-decisions", 1, 20.0)
markers_info = pylsl.resolve_byprop("name", "uee-markers", 1, 20.0)
assert decisions_info and markers_info, "uee's outlets were not found"
decisions = pylsl.StreamInlet(decisions_info[0])
markers = pylsl.StreamInlet(markers_info[0])
decisions.open_stream(10.0)
markers.open_stream(10.0)
labels = []
ch = decisions.info().desc().child("channels").child("channel")
while not ch.empty():
    labels.append(ch.child_value("label"))
    ch = ch.next_sibling()

# Every sample at its time on LSL's clock, from a start a little ahead.
t0 = pylsl.local_clock() + 0.5
streams = [(gaze, out_gaze), (hand, out_hand), (task, out_task)]
index = [0, 0, 0]
got, marks = [], []
end = max(s[-1][0] for s, _ in streams)
lost = []
while True:
    now = pylsl.local_clock() - t0
    if unplug and streams[0][1] is not None and 9.0 <= now < 15.0:
        streams[0] = (gaze, None)
        out_gaze = None  # the last reference: the outlet goes away
    if unplug and streams[0][1] is None and now >= 15.0:
        streams[0] = (gaze, outlet("tracker", "Gaze", ["x", "y", "pupil"], 250.0, "double64"))
    for k, (samples, out) in enumerate(streams):
        while index[k] < len(samples) and samples[index[k]][0] <= now:
            t, v = samples[index[k]]
            if out is None:
                lost.append(t)
            else:
                ahead = 5.0 if jump and k == 0 and t >= 9.0 else 0.0
                out.push_sample(v if isinstance(v, list) else [v], t0 + t + ahead)
            index[k] += 1
    chunk, _ = decisions.pull_chunk(timeout=0.0)
    got.extend(chunk)
    chunk, _ = markers.pull_chunk(timeout=0.0)
    marks.extend(m[0] for m in chunk)
    if now > end + 2.0 or (kill and now > 10.0):
        break
    time.sleep(0.002)
control.send_signal(signal.SIGKILL if kill else signal.SIGINT)
control.wait(timeout=30)
err_file.close()
err = (work / "control.err").read_text()
for _ in range(50):
    chunk, _ = decisions.pull_chunk(timeout=0.05)
    got.extend(chunk)
    chunk, _ = markers.pull_chunk(timeout=0.0)
    marks.extend(m[0] for m in chunk)
(work / "result.json").write_text(json.dumps({
    "returncode": control.returncode, "stderr": err, "labels": labels,
    "decisions": [[None if math.isnan(x) else x for x in d] for d in got], "markers": marks, "t0": t0,
    "gaze": [[t0 + t] + [None if math.isnan(x) else x for x in v] for t, v in gaze],
    "task": [[t0 + t, e] for t, e in task],
    "lost": lost,
    "health": [f["health"] for f in frames if "health" in f],
}))
