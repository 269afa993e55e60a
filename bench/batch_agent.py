#!/usr/bin/env python3
"""`uee.BatchedAgent` beside pymdp 1.0.4's JAX `Agent` (jit-compiled, CPU, pymdp's default
float32; uee computes in float64) on the UEE controller's model (bench/uee_model.py: 3 factors,
5 modalities over all three, 6 one-step policies), for N agents with random observations: one
step = infer_states, infer_policies, sample_action, update_empirical_prior. Each side runs in its
own process: the best of 7 steps after warm-up (JAX's compilation excluded), per agent-step, and
the peak resident memory above the process's after the imports and the model's arrays (not run by
CI).

    target/py-venv/bin/python bench/batch_agent.py            # N = 1,000 and 10,000
    target/py-venv/bin/python bench/batch_agent.py 100000
"""
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from uee_model import uee_model  # noqa: E402

REPEATS = 7


def arguments():
    m = uee_model()
    policies = np.array([p for p in m["policies"]])  # (6, 1, 3)
    return dict(A=[np.asarray(a) for a in m["A"]], B=[np.asarray(b) for b in m["B"]], C=[np.asarray(c) for c in m["C"]],
                D=[np.asarray(d) for d in m["D"]], A_dependencies=m["A_factor_list"], B_dependencies=m["B_factor_list"],
                policies=policies, control_fac_idx=m["control_fac_idx"])


def rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run_uee(n, obs):
    import uee
    base = rss_mb()
    agent = uee.BatchedAgent(batch_size=n, **arguments())

    def step():
        qs = agent.infer_states(obs, agent.D)
        q_pi, _ = agent.infer_policies(qs)
        action = agent.sample_action(q_pi)
        return agent.update_empirical_prior(action, qs)

    return timed(step), rss_mb() - base


def run_jax(n, obs):
    import jax
    import jax.numpy as jnp
    from pymdp.agent import Agent
    base = rss_mb()
    args = arguments()
    args = dict(args, A=[jnp.asarray(a, jnp.float32) for a in args["A"]], B=[jnp.asarray(b, jnp.float32) for b in args["B"]],
                C=[jnp.asarray(c, jnp.float32) for c in args["C"]], D=[jnp.asarray(d, jnp.float32) for d in args["D"]],
                policies=jnp.asarray(args["policies"]))
    agent = Agent(batch_size=n, **args)
    o = [jnp.asarray(x) for x in obs]

    @jax.jit
    def step(agent, o, prior):
        qs = agent.infer_states(o, prior)
        q_pi, _ = agent.infer_policies(qs)
        action = agent.sample_action(q_pi)
        return agent.update_empirical_prior(action, qs)

    return timed(lambda: jax.block_until_ready(step(agent, o, agent.D))), rss_mb() - base


def timed(step):
    step()
    step()
    best = float("inf")
    for _ in range(REPEATS):
        t = time.perf_counter()
        step()
        best = min(best, time.perf_counter() - t)
    return best


def one(side, n):
    rng = np.random.default_rng(0)
    num_obs = [a.shape[0] for a in arguments()["A"]]
    obs = [rng.integers(0, k, size=n) for k in num_obs]
    seconds, mb = (run_uee if side == "uee" else run_jax)(n, obs)
    print(json.dumps(dict(side=side, n=n, us_per_agent_step=seconds / n * 1e6, step_ms=seconds * 1e3, peak_mb=mb)))


def main(sizes):
    print(f"{'N':>7} {'uee us/agent-step':>18} {'pymdp JAX':>10} {'ratio':>6}   {'uee MB':>7} {'JAX MB':>7}")
    for n in sizes:
        out = {}
        for side in ("uee", "jax"):
            done = subprocess.run([sys.executable, __file__, "--one", side, str(n)], capture_output=True, text=True, check=True)
            out[side] = json.loads(done.stdout.strip().splitlines()[-1])
        u, j = out["uee"], out["jax"]
        print(f"{n:>7} {u['us_per_agent_step']:>18.3f} {j['us_per_agent_step']:>10.3f} "
              f"{j['us_per_agent_step'] / u['us_per_agent_step']:>5.1f}x   {u['peak_mb']:>7.1f} {j['peak_mb']:>7.1f}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--one":
        one(sys.argv[2], int(sys.argv[3]))
    else:
        main([int(x) for x in sys.argv[1:]] or [1000, 10000])
