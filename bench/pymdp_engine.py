#!/usr/bin/env python3
"""pymdp's legacy Agent on the operations uee-aif implements, side by side with
`cargo bench -p uee-embodiment --bench pymdp_ops` (not run by CI).

    python3 -m venv venv && venv/bin/pip install numpy inferactively-pymdp==1.0.4
    venv/bin/python bench/pymdp_engine.py

Two models, the same as the Rust benchmark's:
- the UEE controller of the paper, from tests/golden/model.json (A, B_E), one-step policies over
  the admissible settings 3..8;
- a random model: 3 factors of 10 states with 4 controls (64 one-step policies), factor 1's B
  also over factor 0, 4 modalities of 6 outcomes over [0], [1], [2], [0, 1, 2]; entries
  0.05 + frac((k + 1) * 2654435761 / 2^32) over each tensor's C-order index k offset by
  1000003 * tensor, columns normalized.

Each call is timed over at least 1 s (and at least 3 calls); the median of 3 such runs is printed.
pymdp 1.0.4's MMP prints a line per factor and time step; that print is silenced here so that
its time is not counted against pymdp.
"""
import statistics
import time

import numpy as np
from pymdp.legacy import control, utils
from pymdp.legacy.agent import Agent
from pymdp.legacy.algos import mmp as mmp_module
from uee_model import uee_model as shared_uee_model

mmp_module.print = lambda *args, **kwargs: None



def uee_model():
    return dict(shared_uee_model(), si_horizon=3)


def normalized(shape, tensor):
    n = int(np.prod(shape))
    k = np.arange(n, dtype=np.uint64) + np.uint64(tensor * 1000003 + 1)
    x = (k * np.uint64(2654435761)) % np.uint64(1 << 32)
    v = 0.05 + x.astype(float) / float(1 << 32)
    v = v.reshape(shape)
    return v / v.sum(axis=0, keepdims=True)


def random_model():
    deps = [[0], [1], [2], [0, 1, 2]]
    A = utils.obj_array(4)
    C = utils.obj_array(4)
    for m, d in enumerate(deps):
        A[m] = normalized([6] + [10] * len(d), m)
        C[m] = np.arange(6) / 5.0 - 0.5
    B = utils.obj_array(3)
    B[0] = normalized([10, 10, 4], 4)
    B[1] = normalized([10, 10, 10, 4], 5)
    B[2] = normalized([10, 10, 4], 6)
    D = utils.obj_array_uniform([10, 10, 10])
    policies = control.construct_policies([10, 10, 10], [4, 4, 4], 1)
    return dict(A=A, B=B, C=C, D=D, policies=policies, A_factor_list=deps, B_factor_list=[[0], [0, 1], [2]],
                control_fac_idx=None, si_horizon=2)


def per_call(f):
    f()
    runs = []
    for _ in range(3):
        n, t0 = 0, time.perf_counter()
        while n < 3 or time.perf_counter() - t0 < 1.0:
            f()
            n += 1
        runs.append((time.perf_counter() - t0) / n)
    return statistics.median(runs)


def agent(M, **kw):
    return Agent(A=M["A"], B=M["B"], C=M["C"], D=M["D"], policies=M["policies"], A_factor_list=M["A_factor_list"],
                 B_factor_list=M["B_factor_list"], control_fac_idx=M["control_fac_idx"], **kw)


def ops(label, M):
    obs = [(m + 1) % M["A"][m].shape[0] for m in range(len(M["A"]))]
    pA = utils.obj_array(len(M["A"]))
    for m, a in enumerate(M["A"]):
        pA[m] = 4.0 * a
    pB = utils.obj_array(len(M["B"]))
    for f, b in enumerate(M["B"]):
        pB[f] = 4.0 * b
    times = {}
    vanilla = agent(M)
    times["infer_states (VANILLA)"] = per_call(lambda: vanilla.infer_states(obs))
    vanilla.infer_states(obs)
    times["infer_policies"] = per_call(vanilla.infer_policies)
    novelty = agent(M, pA=pA, pB=pB, use_param_info_gain=True)
    novelty.infer_states(obs)
    times["infer_policies (parameter information gain)"] = per_call(novelty.infer_policies)
    # The same window as the Rust benchmark: three observations, the first policy's actions.
    mmp = agent(M, inference_algo="MMP", inference_horizon=3)
    a0 = np.asarray(M["policies"][0][0], dtype=float)
    mmp.prev_obs = [obs, obs]
    mmp.prev_actions = [a0, a0]

    def mmp_call():
        mmp.prev_obs = [obs, obs]
        mmp.infer_states(obs)
    times["infer_states (MMP, horizon 3)"] = per_call(mmp_call)
    learner = agent(M, pA=pA, pB=pB)
    learner.infer_states(obs)
    learner.infer_policies()
    learner.sample_action()
    qs_prev = learner.qs
    learner.infer_states(obs)
    times["update_A"] = per_call(lambda: learner.update_A(obs))
    times["update_B"] = per_call(lambda: learner.update_B(qs_prev))

    def learning_step():
        before = learner.qs
        learner.infer_states(obs)
        learner.infer_policies()
        learner.sample_action()
        learner.update_A(obs)
        learner.update_B(before)
    times["learning step"] = per_call(learning_step)
    si = agent(M, sophisticated=True, si_horizon=M["si_horizon"])
    si.infer_states(obs)
    times["sophisticated decision"] = per_call(si.infer_policies)
    for k, v in times.items():
        print(f"{label}/{k}: {v * 1e6:.1f} us")


if __name__ == "__main__":
    ops("UEE model", uee_model())
    ops("random model", random_model())
