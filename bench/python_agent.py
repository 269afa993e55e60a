#!/usr/bin/env python3
"""The UEE model's agent loop written in Python, with pymdp's legacy Agent and with `uee.Agent`
(not run by CI).

    bash tests/all.sh                      # or: python3 -m venv venv && venv/bin/pip install ./python inferactively-pymdp==1.0.4
    target/py-venv/bin/python bench/python_agent.py

The loop of one operator: 120 steps of infer_states + infer_policies + sample_action on the UEE
controller's model (tests/golden/model.json; one-step policies over the admissible settings 3..8),
fed the observations of the reference's operators 0-2 under the UEE (tests/golden/main_traces.json),
operator k taking trace k mod 3. pymdp runs 6 operators (its time per operator is scaled to 300);
uee.Agent runs all 300. The same script, only the class differs; the first operator's actions are
checked equal. Third, `uee.run("experiments/main.toml", threads=2)`: the whole main experiment
(300 operators in nine conditions, the UEE's agent loop among them), median of three.
"""
import json
import os
import sys
import time
import warnings

import numpy as np
from pymdp.legacy.agent import Agent as PymdpAgent
from uee_model import GOLDEN, uee_model

import uee

warnings.filterwarnings("ignore")
here_root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
traces = [t for t in json.load(open(os.path.join(GOLDEN, "main_traces.json")))["traces"] if t["condition"] == "UEE"]
observations = [[s["obs"] for s in t["steps"]] for t in traces]


def build(cls):
    return cls(**uee_model())


def operator(cls, k):
    agent = build(cls)
    actions = []
    for obs in observations[k % len(observations)]:
        agent.infer_states(obs)
        agent.infer_policies()
        actions.append(agent.sample_action().copy())
    return actions


def timed(cls, n):
    t0 = time.perf_counter()
    first = None
    for k in range(n):
        a = operator(cls, k)
        first = a if first is None else first
    return time.perf_counter() - t0, first


if __name__ == "__main__":
    n_pymdp = int(sys.argv[1]) if len(sys.argv) > 1 else 6
    t_pymdp, a_pymdp = timed(PymdpAgent, n_pymdp)
    t_uee, a_uee = timed(uee.Agent, 300)
    assert all(np.array_equal(x, y) for x, y in zip(a_pymdp, a_uee)), "the actions differ"
    per_pymdp, per_uee = t_pymdp / n_pymdp, t_uee / 300
    print(f"pymdp legacy Agent: {per_pymdp * 1e3:.1f} ms per operator ({n_pymdp} run), {per_pymdp * 300:.1f} s for 300 (scaled)")
    print(f"uee.Agent:          {per_uee * 1e3:.2f} ms per operator, {t_uee:.2f} s for 300")
    print(f"ratio:              {per_pymdp / per_uee:.0f}x")
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        uee.run(os.path.join(here_root, "experiments", "main.toml"), threads=2)
        runs.append(time.perf_counter() - t0)
    t_run = sorted(runs)[1]
    print(f"uee.run(main.toml): {t_run:.2f} s for the whole main experiment (runs: {', '.join(f'{r:.2f}' for r in runs)})")
    print(f"ratio to pymdp's 300-operator loop: {per_pymdp * 300 / t_run:.0f}x")
