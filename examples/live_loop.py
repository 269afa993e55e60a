#!/usr/bin/env python3
"""An acquisition loop driving the UEE live controller from Python.

    pip install ./python && python3 examples/live_loop.py

Replace `read_sample` by your eye tracker and task: every 0.2 s it gives the five signals as bins
(or raw values, with a calibration in the controller's config; docs/live.md), and the decision's
`setting` is what the device applies next. A bad sample is not an exception: the decision holds
the setting and says why in `decision["error"]`. The session log replays afterwards.
"""
import os
import random
import tempfile

import uee


def read_sample(t, rng):
    """Stands in for the eye tracker and the task: one 0.2 s sample as the five bins."""
    return {"t": round(t * 0.2, 1), "pupil": rng.randrange(3), "gte": rng.randrange(3), "ghlt": rng.randrange(3),
            "lat": rng.randrange(3), "task": int(rng.random() < 0.3)}


def main():
    rng = random.Random(7)
    log = os.path.join(tempfile.mkdtemp(), "session.jsonl")
    with uee.LiveController(log=log) as live:
        for t in range(600):  # two minutes
            decision = live.step(read_sample(t, rng))
            if decision["changed"]:
                print(f"t = {decision['t']:5.1f} s: apply setting {decision['setting']} ({decision['gain']}, {decision['mapping']})")
    summary = uee.replay(log)
    print(f"{summary['lines']} samples, {summary['changes']} changes; the log {log} replays exactly")


if __name__ == "__main__":
    main()
