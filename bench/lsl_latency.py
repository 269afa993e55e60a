"""`uee control --lsl` on the Lab Streaming Layer: the loop's latency and the controller's CPU.

pylsl (1.18, its wheel's liblsl) publishes a simulated recording's gaze (1,000 Hz: x, y, pupil),
hand (250 Hz) and task markers at their real rates on LSL's clock, and receives uee's decisions
on a thread of its own. For each decision, the latency is from pylsl pushing the last gaze sample
of the decided second to pylsl receiving the decision (which holds what the field's definitions
wait for after the second: the blink padding, 0.1 s after a sample, before its pupil is clean),
and from pylsl pushing the sample that settled the step (the log says which) to pylsl receiving
the decision: the loop's own latency. The controller's CPU is its process's user
and system time over the session's wall time (/proc/PID/stat), with all three streams.

    python bench/lsl_latency.py [--seconds 60] [--latency S]      (as root: a private network)

It runs itself in a network namespace with only loopback up (`unshare --net`), liblsl resolving
on this machine only, as the tests do. Build first: cargo build --release -p uee.
"""
import argparse
import csv
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pylsl

ROOT = Path(__file__).resolve().parent.parent
UEE = ROOT / "target" / "release" / "uee"


def private():
    """Re-runs this script in a network namespace of its own (only loopback up)."""
    liblsl = Path(pylsl.__file__).parent / "lib" / "liblsl.so"
    cfg = Path(tempfile.mkdtemp()) / "lsl_api.cfg"
    cfg.write_text("[multicast]\nResolveScope = machine\n")
    env = dict(os.environ, UEE_LIBLSL=str(liblsl), LSLAPICFG=str(cfg), UEE_BENCH_PRIVATE="1")
    line = " ".join([sys.executable, str(Path(__file__).resolve()), *sys.argv[1:]])
    sys.exit(subprocess.run(["unshare", "--net", "sh", "-c", f"ip link set lo up && exec {line}"], env=env).returncode)


def outlet(name, kind, labels, rate, fmt):
    info = pylsl.StreamInfo(name, kind, len(labels), rate, fmt, name + "-id")
    chans = info.desc().append_child("channels")
    for label in labels:
        chans.append_child("channel").append_child_value("label", label)
    return pylsl.StreamOutlet(info)


def cpu_seconds(pid):
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=int, default=60)
    p.add_argument("--latency", type=float, default=None, help="the lsl config's latency (default: uee's)")
    p.add_argument("--blink-padding", type=float, default=None,
                   help="the signals' blink padding in seconds (default: the field's 0.1 s)")
    args = p.parse_args()
    if not os.environ.get("UEE_BENCH_PRIVATE"):
        private()
    work = Path(tempfile.mkdtemp())
    rec = work / "rec"
    subprocess.run([UEE, "simulate", "--raw", rec, "--steps", str(args.seconds), "--rate", "1000", "--format",
                    "jsonl"], check=True, capture_output=True)
    # The simulated hand is at 100 Hz; the bench's at 250 Hz (interpolated), as a motion tracker's.
    rows = lambda name: list(csv.DictReader(open(rec / name)))
    num = lambda v: float(v) if v not in ("", "nan") else math.nan
    gaze = [(float(r["t"]), [num(r["x"]), num(r["y"]), num(r["pupil"])]) for r in rows("gaze.csv")]
    h = rows("hand.csv")
    ht, hx, hy = (np.array([float(r[k]) for r in h]) for k in ("t", "x", "y"))
    t250 = np.arange(ht[0], ht[-1], 0.004)
    hand = [(t, [x, y]) for t, x, y in zip(t250, np.interp(t250, ht, hx), np.interp(t250, ht, hy))]
    task = []
    for r in rows("task.csv"):
        e = {"kind": r["kind"]}
        e.update({k: int(r[k]) for k in ("id", "setting") if r[k] != ""})
        e.update({k: float(r[k]) for k in ("x", "y", "radius") if r[k] != ""})
        task.append((float(r["t"]), json.dumps(e)))
    if args.blink_padding is not None:
        text = (rec / "config.toml").read_text()
        text = text.replace("[signals]", f"[signals]\nblink_padding = {args.blink_padding}", 1)
        (rec / "config.toml").write_text(text)
    config = "resolve_timeout = 20.0\n" + (f"latency = {args.latency}\n" if args.latency is not None else "")
    (work / "lsl.toml").write_text(config)

    outs = [outlet("tracker", "Gaze", ["x", "y", "pupil"], 1000.0, "double64"),
            outlet("hand", "MoCap", ["x", "y"], 250.0, "double64"),
            outlet("task", "Markers", ["event"], 0.0, "string")]
    wrap = os.environ.get("UEE_BENCH_WRAP", "").split()  # e.g. a profiler: "perf record -o FILE"
    control = subprocess.Popen([*wrap, UEE, "control", "--lsl", "--lsl-config", work / "lsl.toml", "--config",
                                rec / "config.toml", "--log", work / "log.jsonl"], stderr=subprocess.PIPE, text=True)
    found = pylsl.resolve_byprop("name", "uee-decisions", 1, 20.0)
    assert found, "uee's decisions outlet was not found"
    inlet = pylsl.StreamInlet(found[0])
    inlet.open_stream(10.0)
    got = []
    done = threading.Event()

    def receive():
        while not done.is_set():
            d, _ = inlet.pull_sample(timeout=0.2)
            if d is not None:
                got.append((pylsl.local_clock(), d))

    reader = threading.Thread(target=receive)
    reader.start()
    time.sleep(1.0)
    t0 = pylsl.local_clock() + 0.2
    streams = [gaze, hand, task]
    index = [0, 0, 0]
    pushed = [np.full(len(s), np.nan) for s in streams]
    cpu0, wall0 = cpu_seconds(control.pid), time.monotonic()
    end = max(s[-1][0] for s in streams)
    while True:
        now = pylsl.local_clock() - t0
        for k, samples in enumerate(streams):
            while index[k] < len(samples) and samples[index[k]][0] <= now:
                t, v = samples[index[k]]
                outs[k].push_sample(v if isinstance(v, list) else [v], t0 + t)
                pushed[k][index[k]] = pylsl.local_clock()
                index[k] += 1
        if now > end + 1.5:
            break
        time.sleep(0.0002)
    cpu, wall = cpu_seconds(control.pid) - cpu0, time.monotonic() - wall0
    control.send_signal(signal.SIGINT)
    control.communicate(timeout=30)
    done.set()
    reader.join()

    pushed_at = pushed[0]
    times = np.array([g[0] for g in gaze])
    lat = []
    # A decision's t is its step's end. The steps of the baseline period (the first 5 s) wait for
    # the baseline and come together at its end: they are left out.
    for received, d in got:
        end_of_step = d[0] - t0
        last = np.searchsorted(times, end_of_step) - 1  # the second's last gaze sample
        if end_of_step > times[0] + 5.5 and 0 <= last < len(times) and not math.isnan(pushed_at[last]):
            lat.append(received - pushed_at[last])
    # The sample whose line closed each step, from the log.
    received_at = {round(d[0], 6): r for r, d in got}
    kinds = {"gaze": 0, "hand": 1, "task": 2}
    loop = []
    for line in open(work / "log.jsonl"):
        r = json.loads(line)
        if r.get("kind") != "step" or not r["outputs"] or "input" not in r:
            continue
        sample = json.loads(r["input"])
        k = kinds[sample["stream"]]
        at = np.array([x[0] for x in streams[k]]) + t0
        i = int(np.argmin(np.abs(at - sample["t"])))
        for o in r["outputs"]:
            got_at = received_at.get(round(o["t"], 6))
            if got_at is not None and o["t"] - t0 > times[0] + 5.5:
                loop.append(got_at - pushed[k][i])
    pct = lambda a: {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)),
                     "p99": float(np.percentile(a, 99)), "max": float(np.max(a))}
    lat = np.array(lat) * 1000.0
    print(json.dumps({
        "decisions": len(lat),
        "latency_ms_from_the_seconds_last_gaze_sample": pct(lat),
        "latency_ms_from_the_settling_sample": pct(np.array(loop) * 1000.0),
        "cpu_share_of_one_core": cpu / wall,
        "config_latency": args.latency,
        "blink_padding": args.blink_padding,
        "seconds": args.seconds,
    }, indent=1))


main()
