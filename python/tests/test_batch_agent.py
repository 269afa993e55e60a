"""`uee.BatchedAgent` and `uee.rollout` against pymdp 1.0.4's JAX Agent in float64.

- Every case of tests/golden/pymdp_batch.json (written by tests/pymdp/generate_batch.py from
  pymdp itself: random models with per-agent and shared arrays, multi-factor dependencies, C over
  time, learning; the T-maze, simplified T-maze and grid world), given to `uee.BatchedAgent` with
  the very arrays, shapes and arguments pymdp was given: beliefs, q_pi and G within 1e-9, every
  action equal, learned pA, A, pB, B within 1e-9.
- `uee.rollout` against pymdp's own T-maze environment object, then pymdp's JAX Agent (a
  subprocess with jax_enable_x64) fed the rollout's observations: the same beliefs and actions.
- The same numbers with one thread as with two; stochastic draws by NumPy's rule; bad arguments
  are ValueErrors that name them.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import uee

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
GOLDEN = os.path.join(ROOT, "tests", "golden", "pymdp_batch.json")
TOL = 1e-9


def shaped(given, base_shape, n):
    data = np.asarray(given["data"], dtype=float)
    return data.reshape(([n] if given["batched"] else []) + list(base_shape))


def agent_from(case, **extra):
    n, ns, no, nc = case["batch"], case["num_states"], case["num_obs"], case["num_controls"]
    a_deps, b_deps = case["a_dependencies"], case["b_dependencies"]
    A = [shaped(g, [no[m]] + [ns[f] for f in a_deps[m]], n) for m, g in enumerate(case["A"])]
    B = [shaped(g, [ns[f]] + [ns[h] for h in b_deps[f]] + [nc[f]], n) for f, g in enumerate(case["B"])]
    C = []
    for m, g in enumerate(case["C"]):
        data = np.asarray(g["data"], dtype=float)
        rows = data.size // ((n if g["batched"] else 1) * no[m])
        C.append(data.reshape(([n] if g["batched"] else []) + ([rows] if rows > 1 else []) + [no[m]]))
    D = [shaped(g, [ns[f]], n) for f, g in enumerate(case["D"])]
    E = shaped(case["E"], [len(case["policies"])], n)
    gamma = np.asarray(case["gamma"]["data"]) if case["gamma"]["batched"] else case["gamma"]["data"][0]
    learning = case.get("learning", {})
    pA = [shaped(g, A[m].shape[1:] if g["batched"] else A[m].shape[-(1 + len(a_deps[m])):], n)
          for m, g in enumerate(learning["pA_given"])] if "pA_given" in learning else None
    pB = [shaped(g, B[f].shape[-(2 + len(b_deps[f])):], n) for f, g in enumerate(learning["pB_given"])] \
        if "pB_given" in learning else None
    return uee.BatchedAgent(A, B, C=C, D=D, E=E, pA=pA, pB=pB, A_dependencies=a_deps, B_dependencies=b_deps,
                            policy_len=case["policy_len"], gamma=gamma, alpha=case["alpha"]["data"][0],
                            num_iter=case["num_iter"], use_utility=case["use_utility"],
                            use_states_info_gain=case["use_states_info_gain"], sampling_mode=case["sampling_mode"],
                            categorical_obs=case["categorical"], batch_size=n,
                            learn_A=learning.get("learn_A", False), learn_B=learning.get("learn_B", False), **extra)


def close(what, ours, theirs):
    ours, theirs = np.asarray(ours, dtype=float).ravel(), np.asarray(theirs, dtype=float).ravel()
    assert ours.shape == theirs.shape, f"{what}: {ours.shape} values against pymdp's {theirs.shape}"
    worst = np.max(np.abs(ours - theirs)) if ours.size else 0.0
    assert worst <= TOL, f"{what}: differs from pymdp by {worst:.3e}"


def observations(step, case):
    n = case["batch"]
    if case["categorical"]:
        return [np.asarray(o).reshape(n, -1) for o in step["observations"]]
    return [np.asarray(o, dtype=np.int64) for o in step["observations"]]


def test_every_case_equals_pymdps_jax_agent():
    cases = json.load(open(GOLDEN))["cases"]
    assert len(cases) == 33
    learned = 0
    for case in cases:
        name, n = case["name"], case["batch"]
        agent = agent_from(case)
        assert np.array_equal(agent.policies, np.asarray(case["policies"])), f"{name}: policies"
        prior = agent.D
        history = []
        for t, step in enumerate(case["steps"]):
            what = f"{name}, step {t}"
            for f, p in enumerate(prior):
                close(f"{what}: empirical prior[{f}]", p, step["prior"][f])
            obs = observations(step, case)
            qs = agent.infer_states(obs, prior)
            assert all(q.shape == (n, 1, s) for q, s in zip(qs, agent.num_states)), f"{what}: qs shapes"
            for f, q in enumerate(qs):
                close(f"{what}: qs[{f}]", q, step["qs"][f])
            q_pi, neg_efe = agent.infer_policies(qs)
            close(f"{what}: neg_efe", neg_efe, step["neg_efe"])
            close(f"{what}: q_pi", q_pi, step["q_pi"])
            action = agent.sample_action(q_pi)
            assert action.tolist() == np.asarray(step["action"]).reshape(n, -1).tolist(), f"{what}: action"
            prior = agent.update_empirical_prior(action, qs)
            history.append((qs, obs, action))
        if "learning" in case:
            learned += 1
            l = case["learning"]
            beliefs = [np.concatenate([h[0][f] for h in history], axis=1) for f in range(agent.num_factors)]
            obs = [np.stack([h[1][m] for h in history], axis=1) for m in range(agent.num_modalities)]
            actions = np.stack([h[2] for h in history[:-1]], axis=1)
            after = agent.infer_parameters(beliefs, obs, actions, lr_pA=l["lr_pA"], lr_pB=l["lr_pB"])
            for key in ("pA", "A", "pB", "B"):
                for k, want in enumerate(l.get(key, [])):
                    close(f"{name}: learned {key}[{k}]", getattr(after, key)[k], want)
    assert learned >= 5


ORACLE = r"""
import json, sys
import jax
jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp
import numpy as np
from pymdp.agent import Agent
from pymdp.envs import TMaze
env = TMaze()
run = json.load(sys.stdin)
C = [jnp.asarray(c) for c in run["C"]]
agent = Agent(list(env.A), list(env.B), C=C, D=list(env.D), A_dependencies=env.A_dependencies,
              B_dependencies=env.B_dependencies, batch_size=run["batch"], policy_len=2)
prior, out = agent.D, []
for t in range(run["steps"]):
    obs = [jnp.asarray(np.asarray(o)[:, t]) for o in run["observation"]]
    qs = agent.infer_states(obs, prior)
    q_pi, neg_efe = agent.infer_policies(qs)
    action = agent.sample_action(q_pi)
    out.append(dict(qs=[np.asarray(q[:, -1]).tolist() for q in qs], q_pi=np.asarray(q_pi).tolist(),
                    action=np.asarray(action).tolist()))
    prior = agent.update_empirical_prior(action, qs)
json.dump(out, sys.stdout)
"""


def oracle(given):
    """pymdp's Agent in float64 on the rollout's observations, in a process of its own (this
    one's JAX runs in float32)."""
    done = subprocess.run([sys.executable, "-c", ORACLE], input=json.dumps(given), capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout)


def test_a_rollout_against_pymdps_own_tmaze():
    from pymdp.envs import TMaze
    env = TMaze()
    A, B, D = tmaze()
    C = [np.zeros(a.shape[0]) for a in A]
    C[1][1], C[1][2] = 3.0, -3.0
    n, steps = 6, 5
    agent = uee.BatchedAgent(A, B, C=C, D=D, A_dependencies=env.A_dependencies, B_dependencies=env.B_dependencies,
                             batch_size=n, policy_len=2)
    # pymdp's environment object itself samples the outcomes.
    info = uee.rollout(agent, env, steps, np.random.default_rng(7))
    assert info["action"].shape == (n, steps, 2) and info["qpi"].shape == (n, steps, agent.policies.shape[0])
    # Every outcome the environment emitted is possible in the state it was in.
    for m, a in enumerate(A):
        deps = env.A_dependencies[m]
        for i in range(n):
            for t in range(steps):
                s = tuple(int(info["env_state"][f][i, t]) for f in deps)
                assert a[(int(info["observation"][m][i, t]),) + s] > 0
    run = dict(batch=n, steps=steps, C=[c.tolist() for c in C], observation=[o.tolist() for o in info["observation"]])
    for t, step in enumerate(oracle(run)):
        for f, q in enumerate(step["qs"]):
            close(f"rollout step {t}: qs[{f}]", info["qs"][f][:, t], q)
        close(f"rollout step {t}: q_pi", info["qpi"][:, t], step["q_pi"])
        assert info["action"][:, t].tolist() == step["action"], f"rollout step {t}: action"


THREADS = r"""
import hashlib, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_batch_agent import wide_agent
agent, env = wide_agent(3000, gamma=np.linspace(0.5, 8.0, 3000), policy_len=2)
rng = np.random.default_rng(5)
obs = [rng.integers(0, a.shape[0], size=3000) for a in env.A]
qs = agent.infer_states(obs, agent.D)
q_pi, g = agent.infer_policies(qs)
action = agent.sample_action(q_pi)
h = hashlib.sha256()
for x in list(qs) + [q_pi, g, action] + list(agent.update_empirical_prior(action, qs)):
    h.update(np.ascontiguousarray(x).tobytes())
print(h.hexdigest())
"""


def test_the_numbers_do_not_depend_on_the_thread_count():
    digests = set()
    for threads in ("1", "2", "3"):
        done = subprocess.run([sys.executable, "-c", THREADS, os.path.dirname(os.path.abspath(__file__))],
                              env=dict(os.environ, RAYON_NUM_THREADS=threads), capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        digests.add(done.stdout.strip())
    assert len(digests) == 1


def tmaze():
    """pymdp's T-maze A, B and D in float64, as the golden case holds them (pymdp.envs.TMaze under
    jax_enable_x64)."""
    case = next(c for c in json.load(open(GOLDEN))["cases"] if c["name"] == "T-maze")
    ns, no, nc = case["num_states"], case["num_obs"], case["num_controls"]
    A = [shaped(g, [no[m]] + [ns[f] for f in case["a_dependencies"][m]], 1) for m, g in enumerate(case["A"])]
    B = [shaped(g, [ns[f]] + [ns[h] for h in case["b_dependencies"][f]] + [nc[f]], 1) for f, g in enumerate(case["B"])]
    D = [shaped(g, [ns[f]], 1) for f, g in enumerate(case["D"])]
    return A, B, D


TMAZE_DEPS = dict(A_dependencies=[[0], [0, 1], [0, 1]], B_dependencies=[[0], [1]])


def wide_agent(n, **kw):
    A, B, D = tmaze()
    return uee.BatchedAgent(A, B, D=D, batch_size=n, **TMAZE_DEPS, **kw), uee.BatchEnv(A, B, D, **TMAZE_DEPS)


def test_many_agents_split_across_threads_equal_each_alone():
    agent, env = wide_agent(500, gamma=np.linspace(0.5, 8.0, 500))
    rng = np.random.default_rng(3)
    obs = [rng.integers(0, a.shape[0], size=500) for a in env.A]
    qs = agent.infer_states(obs, agent.D)
    q_pi, g = agent.infer_policies(qs)
    for i in (0, 17, 499):
        one = wide_agent(1, gamma=float(np.linspace(0.5, 8.0, 500)[i]))[0]
        q1 = one.infer_states([o[i:i + 1] for o in obs], one.D)
        p1, g1 = one.infer_policies(q1)
        assert np.array_equal(p1[0], q_pi[i]) and np.array_equal(g1[0], g[i])
    # A shared model is held once, whatever the batch.
    assert agent.nbytes == wide_agent(10)[0].nbytes + 499 * 8


def test_stochastic_selection_draws_as_numpy_does():
    agent, env = wide_agent(50, action_selection="stochastic", alpha=2.0)
    rng = np.random.default_rng(11)
    obs = [rng.integers(0, a.shape[0], size=50) for a in env.A]
    q_pi, _ = agent.infer_policies(agent.infer_states(obs, agent.D))
    actions = agent.sample_action(q_pi, np.random.default_rng(99))
    u = np.random.default_rng(99).random((50, 1))
    logits = 2.0 * np.log(np.maximum(q_pi, np.finfo(float).eps))
    p = np.exp(logits - logits.max(1, keepdims=True))
    p /= p.sum(1, keepdims=True)
    for i in range(50):
        cdf = np.cumsum(p[i])
        k = int(np.searchsorted(cdf / cdf[-1], u[i, 0], side="right"))
        assert actions[i].tolist() == agent.policies[k, 0].tolist()
    assert np.array_equal(actions, agent.sample_action(q_pi, 99))


def test_bad_arguments_name_what_is_wrong():
    agent, env = wide_agent(4)
    A, B, _ = tmaze()
    deps = TMAZE_DEPS
    learner = uee.BatchedAgent(A, B, pA=[a * 4 for a in A], learn_A=True, batch_size=4, **deps)
    bad = [
        (lambda: uee.BatchedAgent([np.stack([A[0]] * 3)] + A[1:], B, batch_size=4, **deps), "A[0]"),
        (lambda: uee.BatchedAgent(A, B, D=[np.ones(4), np.ones(2) / 2], batch_size=4, **deps), "D[0]"),
        (lambda: uee.BatchedAgent(A, B, gamma=np.ones(3), batch_size=4, **deps), "gamma"),
        (lambda: uee.BatchedAgent(A, B, inference_algo="mmp", **deps), "inference_algo"),
        (lambda: uee.BatchedAgent(A, B, use_param_info_gain=True, **deps), "use_param_info_gain"),
        (lambda: uee.BatchedAgent(A, B, sampling_mode="joint", **deps), "sampling_mode"),
        (lambda: uee.BatchedAgent(A, B, batch_size=0, **deps), "batch_size"),
        (lambda: agent.infer_states([np.array([0, 1, 2, 9]), np.zeros(4, int), np.zeros(4, int)], agent.D),
         "observations[0]"),
        (lambda: agent.infer_states([np.zeros(3, int)] * 3, agent.D), "observations[0]"),
        (lambda: agent.infer_states([np.array([0, -1, 0, 0])] + [np.zeros(4, int)] * 2, agent.D), "observations[0]"),
        (lambda: agent.infer_states([np.zeros(4, int)] * 3, [np.full((4, 5), np.nan), agent.D[1]]), "empirical_prior[0]"),
        (lambda: agent.update_empirical_prior(np.full((4, 2), 7), agent.D), "action[0]"),
        (lambda: agent.sample_action(np.ones((4, 3))), "q_pi"),
        (lambda: wide_agent(4, action_selection="stochastic")[0].sample_action(np.ones((4, 25)) / 25), "rng"),
        (lambda: uee.rollout(agent, env, 0, 1), "num_timesteps"),
        (lambda: uee.BatchedAgent(A, B, num_iter=10**30, **deps), "num_iter"),
        (lambda: uee.BatchedAgent(A, B, batch_size=10**12, **deps), "batch_size"),
        (lambda: uee.BatchedAgent(A, B, policies=[[[0, 0]], [[1, 0], [0, 0]]], **deps), "policies"),
        (lambda: agent.update_empirical_prior(np.zeros(5, int), agent.D), "action"),
        (lambda: agent.update_empirical_prior(np.full((4, 2), 0.5), agent.D), "action"),
        (lambda: uee.rollout(agent, uee.BatchEnv(A, B, [np.ones(5), np.ones(2) / 2], **deps), 3, 0), "env D[0]"),
        (lambda: learner.infer_parameters([np.ones((4, 3, 5)) / 5, np.ones((4, 3, 2)) / 2],
                                          [np.zeros((4, 2), int)] * 3, None), "observations[0]"),
        (lambda: learner.infer_parameters([np.ones((4, 3, 5)) / 5, np.ones((4, 3, 2)) / 2],
                                          [np.zeros((4, 3), int)] * 3, np.full((4, 2, 2), 7)), "actions"),
    ]
    for call, name in bad:
        with pytest.raises((ValueError, TypeError)) as e:
            call()
        assert name in str(e.value), f"{name!r} not in {e.value}"
