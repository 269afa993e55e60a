#!/usr/bin/env python3
"""`uee features` on an hour of 1,000 Hz gaze (3.6 million samples: fixations at random places,
tracker noise, a pupil trace), against what a user would otherwise run: pymovements 0.28 reading
the same CSV with NumPy and finding its fixations (I-VT) and blinks, without the features. Best
of 3 runs each. Not run by CI.

    cargo build --release -p uee && target/py-venv/bin/python bench/features.py
"""
import os
import subprocess
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORK = os.path.join(ROOT, "target", "bench-features")
os.makedirs(WORK, exist_ok=True)
CSV, CONFIG = os.path.join(WORK, "hour.csv"), os.path.join(WORK, "config.toml")

if not os.path.exists(CSV):
    rng = np.random.default_rng(2)
    n = 3_600_000
    t = np.arange(n) / 1000.0
    x, y, i = np.empty(n), np.empty(n), 0
    while i < n:
        d = int(rng.uniform(150, 450))
        x[i:i + d], y[i:i + d] = rng.random(2)
        i += d
    x += rng.normal(0, 0.0002, n)
    y += rng.normal(0, 0.0002, n)
    pupil = 3.5 + 0.3 * np.sin(t / 4) + rng.normal(0, 0.01, n)
    with open(CSV, "w") as f:
        f.write("t,x,y,pupil\n")
        np.savetxt(f, np.column_stack([t, x, y, pupil]), fmt=["%.4f", "%.5f", "%.5f", "%.3f"], delimiter=",")
with open(CONFIG, "w") as f:
    f.write("[signals]\ndisplay = { width_px = 1920, height_px = 1080, width_cm = 53.0, height_cm = 30.0, "
            "distance_cm = 65.0 }\nrate = 1000.0\n")


def best(run):
    times = []
    for _ in range(3):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


uee = best(lambda: subprocess.run([os.path.join(ROOT, "target", "release", "uee"), "features", CSV, "--config", CONFIG,
                                   "--out", os.path.join(WORK, "features.csv"), "--overwrite"], check=True,
                                  capture_output=True))


def pymovements():
    import pymovements.events.detection as detection
    import pymovements.transforms.numpy as transforms
    t, x, y, p = np.loadtxt(CSV, delimiter=",", skiprows=1).T
    deg = transforms.pix2deg(np.column_stack([x * 1920, y * 1080]), screen_px=(1920, 1080), screen_cm=(53.0, 30.0),
                             distance_cm=65.0, origin="upper left")
    vel = transforms.pos2vel(deg, sampling_rate=1000.0, method="smooth")
    detection.ivt(vel, timesteps=t, minimum_duration=0.1, velocity_threshold=20.0)
    detection.blink(p, timesteps=t * 1000.0, minimum_duration=50.0, maximum_duration=500.0)


peer = best(pymovements)
print(f"uee features, one hour at 1,000 Hz: {uee:.2f} s (every feature, bins, quality, the file written)")
print(f"pymovements 0.28 (np.loadtxt, pix2deg, pos2vel, ivt, blink): {peer:.2f} s; ratio {peer / uee:.2f}x")
