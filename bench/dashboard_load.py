"""Does the dashboard slow the controller? A live session of raw samples (a simulated recording's
1,000 Hz gaze, hand and task events, fed on stdin at their real rate in 10 ms batches) run twice:
without a dashboard, and with one that 20 clients read (server-sent events, each on a thread of
its own: `curl -N`, so that the readers share no interpreter with the bench's own timing) while one
more client connects and never reads. For each decision, the latency is from
writing the batch that holds the line that closed its step (the log says which) to reading the
decision on stdout.

    python bench/dashboard_load.py [--seconds 60]          (build first: cargo build --release -p uee)
"""
import argparse
import csv
import json
import math
import os
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
UEE = ROOT / "target" / "release" / "uee"


def lines_of(rec):
    rows = lambda name: list(csv.DictReader(open(rec / name)))
    num = lambda v: float(v) if v not in ("", "nan") else None
    out = []
    for r in rows("gaze.csv"):
        out.append((float(r["t"]), 2, {"stream": "gaze", "t": float(r["t"]), "x": num(r["x"]), "y": num(r["y"]),
                                       "pupil": num(r["pupil"])}))
    for r in rows("hand.csv"):
        out.append((float(r["t"]), 1, {"stream": "hand", "t": float(r["t"]), "x": float(r["x"]), "y": float(r["y"])}))
    for r in rows("task.csv"):
        e = {"stream": "task", "t": float(r["t"]), "kind": r["kind"]}
        e.update({k: int(r[k]) for k in ("id", "setting") if r[k] != ""})
        e.update({k: float(r[k]) for k in ("x", "y", "radius") if r[k] != ""})
        out.append((float(r["t"]), 0, e))
    out.sort(key=lambda x: (x[0], x[1]))
    return [(t, json.dumps(e)) for t, _, e in out]


def run(work, config, lines, dashboard, k):
    log = work / f"log-{k}.jsonl"
    args = [UEE, "control", "--config", config, "--log", log] + (["--dashboard"] if dashboard else [])
    proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            bufsize=1 << 16)
    readers, stalled = [], None
    if dashboard:
        url = proc.stderr.readline().split()[-1]
        events = url.replace("/?token=", "/events?token=")
        readers = [subprocess.Popen(["curl", "-s", "-N", events, "-o", work / f"client-{k}-{c}.txt"])
                   for c in range(20)]
        host, port = url.split("//")[1].split("/")[0].split(":")
        stalled = socket.create_connection((host, int(port)))
        stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        stalled.sendall(f"GET /events?{url.split('?')[1]} HTTP/1.1\r\nHost: {host}:{port}\r\n\r\n".encode())
        time.sleep(0.5)
    got = []

    def read_out():
        for line in proc.stdout:
            got.append((time.monotonic(), json.loads(line)))

    out = threading.Thread(target=read_out, daemon=True)
    out.start()
    written = np.zeros(len(lines))
    t0, first, i = time.monotonic(), lines[0][0], 0
    while i < len(lines):
        now = time.monotonic() - t0
        batch = []
        while i < len(lines) and lines[i][0] - first <= now:
            batch.append(lines[i][1])
            i += 1
        if batch:
            proc.stdin.write("\n".join(batch) + "\n")
            proc.stdin.flush()
            written[i - len(batch):i] = time.monotonic()
        time.sleep(0.01)
    proc.stdin.close()
    proc.wait(timeout=60)
    out.join(timeout=10)
    for r in readers:
        r.wait(timeout=30)
    if stalled:
        stalled.close()
    frames = [sum(l.startswith("data:") for l in open(work / f"client-{k}-{c}.txt")) for c in range(len(readers))]
    closed_by = {}
    for rec in map(json.loads, open(log)):
        if rec.get("kind") == "step":
            for o in rec["outputs"]:
                closed_by[round(o["t"], 9)] = rec["line"]
    lat = [came - written[closed_by[round(d["t"], 9)] - 1] for came, d in got if round(d["t"], 9) in closed_by]
    lat = np.array(lat[6:]) * 1000.0  # the baseline period's steps come together at its end
    return {"decisions": len(lat), "p50_ms": float(np.percentile(lat, 50)), "p99_ms": float(np.percentile(lat, 99)),
            "max_ms": float(lat.max()), "frames_read_per_client": (min(frames), max(frames)) if frames else None}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=int, default=60)
    args = p.parse_args()
    work = Path(tempfile.mkdtemp())
    subprocess.run([UEE, "simulate", "--raw", work / "rec", "--steps", str(args.seconds), "--rate", "1000",
                    "--format", "jsonl"], check=True, capture_output=True)
    lines = lines_of(work / "rec")
    results = {}
    for k, dashboard in enumerate((False, True, False, True)):
        key = "with the dashboard, 20 clients and a stalled one" if dashboard else "without a dashboard"
        results.setdefault(key, []).append(run(work, work / "rec" / "config.toml", lines, dashboard, k))
    print(json.dumps(results, indent=1))


main()
