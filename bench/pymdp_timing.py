#!/usr/bin/env python3
"""Time pymdp's legacy agent on the UEE model, side by side with `cargo bench` (not run by CI).

    pip install numpy inferactively-pymdp==1.0.4
    python3 bench/pymdp_timing.py

Builds the UEE controller of the paper from tests/golden/model.json (A, B_E), one-step policies
over the admissible settings 3..8, and times infer_states and infer_policies on the observations
of operator 0 of the main experiment (tests/golden/main_traces.json).
"""
import json
import os
import time

import numpy as np
from pymdp.legacy import utils
from pymdp.legacy.agent import Agent

here = os.path.dirname(os.path.abspath(__file__))
golden = os.path.join(here, "..", "tests", "golden")
model = json.load(open(os.path.join(golden, "model.json")))
traces = json.load(open(os.path.join(golden, "main_traces.json")))["traces"]
steps = [t for t in traces if t["condition"] == "UEE"][0]["steps"]

A = utils.obj_array(5)
for m, a in enumerate(model["A_controller"]):
    A[m] = np.array(a)
B = utils.obj_array(3)
B[0] = np.array(model["B_embodiment"])            # [E', E, W, u]
B[1] = np.eye(5).reshape(5, 5, 1)
B[2] = np.zeros((9, 9, 9))
for u in range(9):
    B[2][u, :, u] = 1.0
C = utils.obj_array(5)
C[0] = np.zeros(3)
C[1] = np.array([1.0, 0.0, -1.0])
C[2] = np.zeros(3)
C[3] = np.array([-1.0, 0.0, 1.0])
C[4] = np.array([2.0, -2.0])
D = utils.obj_array(3)
D[0] = np.array([0.5, 0.35, 0.15])
D[1] = np.ones(5) / 5
D[2] = np.eye(9)[7]
policies = [np.array([[u, 0, u]]) for u in range(3, 9)]
agent = Agent(
    A=A, B=B, C=C, D=D, policies=policies,
    A_factor_list=[[0, 1, 2]] * 5, B_factor_list=[[0, 1], [1], [2]],
    control_fac_idx=[0, 2], use_utility=True, use_states_info_gain=True,
)


def per_call(f, n):
    t0 = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t0) / n


obs = [steps[k]["obs"] for k in range(30)]
for o in obs:
    agent.infer_states(o)
n = 300
t_states = per_call(lambda: agent.infer_states(obs[-1]), n)
t_policies = per_call(agent.infer_policies, n)
print(f"pymdp {__import__('pymdp').__version__ if hasattr(__import__('pymdp'), '__version__') else '1.0.4'} legacy agent, UEE model, {n} calls each:")
print(f"  infer_states   {t_states * 1e6:9.1f} us per call")
print(f"  infer_policies {t_policies * 1e6:9.1f} us per call (6 policies)")
