#!/usr/bin/env python3
"""Drive `uee control` from Python over a pipe, as a study's acquisition loop would.

It takes a simulated session (`uee simulate --format jsonl`) as the stand-in for a person, sends
one observation per step, waits for the decision before sending the next one (as in real time),
checks that the live controller chose exactly the simulated UEE's settings, and reports the
round-trip latency per line. Only the Python standard library is needed.

    cargo build --release
    python3 examples/drive_control.py --uee target/release/uee --sessions 20
"""
import argparse
import json
import subprocess
import time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--uee", default="target/release/uee")
    ap.add_argument("--sessions", type=int, default=5, help="operators 0..N-1 of the main experiment")
    ap.add_argument("--log-dir", help="write each session's log there (operator-K.log) and replay it")
    args = ap.parse_args()

    latencies = []
    for operator in range(args.sessions):
        sim = subprocess.run(
            [args.uee, "simulate", "--condition", "UEE", "--operator", str(operator), "--format", "jsonl"],
            check=True, capture_output=True, text=True,
        )
        steps = [json.loads(line) for line in sim.stdout.splitlines()]
        log = ["--log", f"{args.log_dir}/operator-{operator}.log", "--overwrite"] if args.log_dir else []
        ctl = subprocess.Popen([args.uee, "control", *log], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        for k, step in enumerate(steps):
            line = json.dumps({"t": step["t"], **step["bins"]})
            t0 = time.perf_counter()
            ctl.stdin.write(line + "\n")
            ctl.stdin.flush()
            decision = json.loads(ctl.stdout.readline())
            latencies.append(time.perf_counter() - t0)
            expected = steps[k + 1]["setting"] if k + 1 < len(steps) else decision["setting"]
            if decision["setting"] != expected:
                raise SystemExit(f"operator {operator} step {k}: live chose {decision['setting']}, simulation {expected}")
        ctl.stdin.close()
        if ctl.wait() != 0:
            raise SystemExit(f"operator {operator}: uee control exited with {ctl.returncode}")
        if args.log_dir:
            subprocess.run([args.uee, "replay", log[1]], check=True, capture_output=True)
    latencies.sort()
    pick = lambda q: latencies[min(len(latencies) - 1, int(q * len(latencies)))] * 1e3
    print(f"{args.sessions} sessions, {len(latencies)} lines: every decision equals the simulated UEE's")
    print(f"round-trip latency per line: p50 {pick(0.50):.3f} ms, p99 {pick(0.99):.3f} ms, max {latencies[-1] * 1e3:.3f} ms")


if __name__ == "__main__":
    main()
