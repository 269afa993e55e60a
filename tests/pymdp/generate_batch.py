#!/usr/bin/env python3
"""Cases for uee-aif's batched agent (crates/aif/src/batch), from pymdp 1.0.4's current JAX
`Agent` run in float64 (`jax_enable_x64`), the oracle. Writes tests/golden/pymdp_batch.json; the
Rust test crates/aif/tests/pymdp_batch.rs replays every case.

    target/py-venv/bin/python tests/pymdp/generate_batch.py

Random models: 1-3 factors of 2-4 states, controlled or not; 1-3 modalities over random factor
subsets (A_dependencies); B over the factor and sometimes another (B_dependencies); zeros in A
and B; a batch of 2-4 agents in which A, B, C, D, E, gamma and alpha each either differ per agent
(a leading batch axis) or are shared (broadcast), as pymdp's constructor decides from their
shapes; C over time for some modalities; policies of 1-2 steps; num_iter 0-16; either G term off;
sampling_mode "full" or "marginal". Each case runs 4 steps of infer_states, infer_policies,
sample_action (deterministic) and update_empirical_prior on random observations (one-hot or
distributional), then, where the case learns, infer_parameters (A and B) on the whole history.
Then pymdp's T-maze, simplified T-maze and grid world (`pymdp.envs`): the agent holds the
environment's own A, B and D and meets the environment's samples (pymdp's `rollout` itself fails
under jax_enable_x64 in 1.0.4, so the loop is written out). A case is kept only when no choice
has a near-tie.
"""
import os
import sys

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import jax.random as jr  # noqa: E402
import numpy as np  # noqa: E402
from pymdp.agent import Agent  # noqa: E402
from pymdp.envs import GridWorld, SimplifiedTMaze, TMaze  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from common import collect, random_columns, random_structure, tolist, write  # noqa: E402

SEED = 20261222
CASES = 30
STEPS = 4


def given(x, batched):
    return {"batched": bool(batched), "data": tolist(x)}


def model_case(rng, k):
    M = random_structure(rng, 0.2)
    ns, nc, no = M["num_states"], M["num_controls"], M["num_obs"]
    nf, nm = len(ns), len(no)
    n = int(rng.integers(2, 5))
    policy_len = int(rng.integers(1, 3))
    A, B, C, D = [], [], [], []
    a_batched = [bool(rng.random() < 0.5) for _ in range(nm)]
    b_batched = [bool(rng.random() < 0.5) for _ in range(nf)]
    c_steps = []
    for m in range(nm):
        shape = [no[m]] + [ns[f] for f in M["A_factor_list"][m]]
        A.append(np.stack([random_columns(rng, shape, True, 0.2) for _ in range(n)]) if a_batched[m] else M["A"][m])
        steps = policy_len + int(rng.integers(0, 2)) if rng.random() < 0.3 else 1
        c_shape = [no[m]] if steps == 1 else [steps, no[m]]
        C.append(rng.normal(0.0, 1.0, size=([n] if a_batched[m] else []) + c_shape))
        c_steps.append(steps)
    for f in range(nf):
        shape = [ns[f]] + [ns[g] for g in M["B_factor_list"][f]] + [nc[f]]
        B.append(np.stack([random_columns(rng, shape, True, 0.2) for _ in range(n)]) if b_batched[f] else M["B"][f])
        D.append(np.stack([random_columns(rng, [ns[f]], False, 0.2) for _ in range(n)]) if b_batched[f]
                 else random_columns(rng, [ns[f]], False, 0.2))
    num_policies = int(np.prod(nc) ** policy_len)
    e_batched = bool(rng.random() < 0.5)
    E = rng.gamma(1.0, 1.0, size=([n] if e_batched else []) + [num_policies])
    E = E / E.sum(axis=-1, keepdims=True)
    gamma = rng.uniform(0.5, 8.0, size=n) if rng.random() < 0.5 else float(rng.uniform(0.5, 8.0))
    alpha = float(rng.uniform(0.5, 16.0))
    learn_A, learn_B = bool(rng.random() < 0.4), bool(rng.random() < 0.4)
    pA = [np.asarray(a) * float(rng.uniform(0.5, 5.0)) for a in A] if learn_A else None
    pB = [np.asarray(b) * float(rng.uniform(0.5, 5.0)) for b in B] if learn_B else None
    options = dict(num_iter=int(rng.choice([0, 1, 3, 8, 16, 16])), use_utility=bool(rng.random() < 0.85),
                   use_states_info_gain=bool(rng.random() < 0.85),
                   sampling_mode=str(rng.choice(["full", "marginal"])), policy_len=policy_len)
    if not (options["use_utility"] or options["use_states_info_gain"]):
        options["use_utility"] = True
    categorical = bool(rng.random() < 0.3)
    agent = Agent([jnp.asarray(a) for a in A], [jnp.asarray(b) for b in B], C=[jnp.asarray(c) for c in C],
                  D=[jnp.asarray(d) for d in D], E=jnp.asarray(E), pA=pA, pB=pB,
                  A_dependencies=M["A_factor_list"], B_dependencies=M["B_factor_list"], gamma=gamma, alpha=alpha,
                  batch_size=n, learn_A=learn_A, learn_B=learn_B, categorical_obs=categorical,
                  action_selection="deterministic", **options)
    obs_seq = []
    for _ in range(STEPS):
        if categorical:
            obs_seq.append([random_columns(rng, [no[m], n], False, 0.0).T for m in range(nm)])
        else:
            obs_seq.append([rng.integers(0, no[m], size=n) for m in range(nm)])
    steps, ok = run_steps(agent, obs_seq, categorical)
    if not ok:
        return None
    case = dict(
        name=f"random {k}", batch=n, num_states=ns, num_obs=no, num_controls=nc,
        a_dependencies=M["A_factor_list"], b_dependencies=M["B_factor_list"],
        policies=np.asarray(agent.policies.policy_arr).tolist(), categorical=categorical, alpha_value=alpha,
        A=[given(a, a_batched[m]) for m, a in enumerate(A)], B=[given(b, b_batched[f]) for f, b in enumerate(B)],
        C=[given(c, a_batched[m]) for m, c in enumerate(C)], D=[given(d, b_batched[f]) for f, d in enumerate(D)],
        E=given(E, e_batched), gamma=given(gamma, np.ndim(gamma) > 0), alpha=given(alpha, False), steps=steps,
        **options)
    if learn_A or learn_B:
        case["learning"] = learn(agent, steps, pA, pB, a_batched, b_batched, learn_A, learn_B, categorical)
    return case


def run_steps(agent, obs_seq, categorical):
    """STEPS of the agent loop; the observations, beliefs, policy posteriors and actions."""
    prior = agent.D
    steps = []
    for obs in obs_seq:
        qs = agent.infer_states([jnp.asarray(o) for o in obs], prior)
        q_pi, neg_efe = agent.infer_policies(qs)
        action = agent.sample_action(q_pi)
        if not clear_choice(agent, q_pi):
            return steps, False
        steps.append(dict(observations=[tolist(o) for o in obs], prior=[tolist(p) for p in prior],
                          qs=[tolist(q[:, -1]) for q in qs], q_pi=tolist(q_pi), neg_efe=tolist(neg_efe),
                          action=np.asarray(action).ravel().tolist()))
        prior = agent.update_empirical_prior(action, qs)
    return steps, True


def clear_choice(agent, q_pi):
    """No near-tie in what the deterministic selection compares."""
    if agent.sampling_mode == "full":
        values = [np.asarray(q_pi)]
    else:
        policies = np.asarray(agent.policies.policy_arr)[:, 0, :]
        values = [np.stack([np.asarray(q_pi)[:, policies[:, f] == a].sum(-1) for a in range(nu)], -1)
                  for f, nu in enumerate(agent.num_controls)]
    for v in values:
        if v.shape[-1] > 1:
            top = np.sort(v, axis=-1)[:, -2:]
            if np.any(top[:, 1] - top[:, 0] < 1e-8):
                return False
    return True


def learn(agent, steps, pA, pB, a_batched, b_batched, learn_A, learn_B, categorical):
    n = agent.batch_size
    beliefs = [jnp.asarray(np.stack([np.asarray(s["qs"][f]).reshape(n, -1) for s in steps], 1))
               for f in range(agent.num_factors)]
    obs = []
    for m in range(agent.num_modalities):
        if categorical:
            obs.append(jnp.asarray(np.stack([np.asarray(s["observations"][m]).reshape(n, -1) for s in steps], 1)))
        else:
            obs.append(jnp.asarray(np.stack([np.asarray(s["observations"][m], dtype=int) for s in steps], 1)))
    actions = jnp.asarray(np.stack([np.asarray(s["action"], dtype=int).reshape(n, -1) for s in steps[:-1]], 1))
    lr_pA, lr_pB = 0.7, 1.3
    learned = agent.infer_parameters(beliefs, obs, actions, lr_pA=lr_pA, lr_pB=lr_pB)
    out = dict(lr_pA=lr_pA, lr_pB=lr_pB, learn_A=learn_A, learn_B=learn_B)
    if learn_A:
        out["pA_given"] = [given(p, a_batched[m]) for m, p in enumerate(pA)]
        out["pA"] = [tolist(p) for p in learned.pA]
        out["A"] = [tolist(a) for a in learned.A]
    if learn_B:
        out["pB_given"] = [given(p, b_batched[f]) for f, p in enumerate(pB)]
        out["pB"] = [tolist(p) for p in learned.pB]
        out["B"] = [tolist(b) for b in learned.B]
    return out


def env_case(name, env, C, policy_len, n, key):
    """The agent with the environment's own A, B, D against the environment's samples."""
    agent = Agent(list(env.A), list(env.B), C=C, D=list(env.D), A_dependencies=env.A_dependencies,
                  B_dependencies=env.B_dependencies, batch_size=n, policy_len=policy_len,
                  action_selection="deterministic")
    keys = jr.split(key, n)
    obs, state = jax.vmap(lambda k: env.reset(k))(keys)
    prior = agent.D
    steps = []
    for t in range(STEPS + 2):
        qs = agent.infer_states(obs, prior)
        q_pi, neg_efe = agent.infer_policies(qs)
        action = agent.sample_action(q_pi)
        steps.append(dict(observations=[np.asarray(o).ravel().tolist() for o in obs], prior=[tolist(p) for p in prior],
                          qs=[tolist(q[:, -1]) for q in qs], q_pi=tolist(q_pi), neg_efe=tolist(neg_efe),
                          action=np.asarray(action).ravel().tolist()))
        prior = agent.update_empirical_prior(action, qs)
        keys = jr.split(jr.fold_in(key, t + 1), n)
        obs, state = jax.vmap(lambda k, s, a: env.step(k, s, a))(keys, state, action)
    return dict(name=name, batch=n, num_states=agent.num_states, num_obs=agent.num_obs,
                num_controls=agent.num_controls, a_dependencies=agent.A_dependencies,
                b_dependencies=agent.B_dependencies, policies=np.asarray(agent.policies.policy_arr).tolist(),
                categorical=False, num_iter=16, use_utility=True, use_states_info_gain=True, sampling_mode="full",
                policy_len=policy_len, A=[given(a, False) for a in env.A], B=[given(b, False) for b in env.B],
                C=[given(c, False) for c in C], D=[given(d, False) for d in env.D],
                E=given(np.ones(agent.policies.num_policies) / agent.policies.num_policies, False),
                gamma=given(1.0, False), alpha=given(1.0, False), steps=steps)


def env_cases():
    tmaze = TMaze()
    c_tmaze = [jnp.zeros(a.shape[0]) for a in tmaze.A]
    c_tmaze[1] = c_tmaze[1].at[1].set(3.0).at[2].set(-3.0)
    simple = SimplifiedTMaze()
    c_simple = [jnp.zeros(a.shape[0]) for a in simple.A]
    c_simple[1] = c_simple[1].at[1].set(3.0).at[2].set(-3.0)
    grid = GridWorld(shape=(3, 3))
    c_grid = [jnp.zeros(9).at[8].set(4.0)]
    return [env_case("T-maze", tmaze, c_tmaze, 2, 3, jr.PRNGKey(1)),
            env_case("simplified T-maze", simple, c_simple, 1, 3, jr.PRNGKey(2)),
            env_case("grid world 3x3", grid, c_grid, 2, 2, jr.PRNGKey(3))]


if __name__ == "__main__":
    rng = np.random.default_rng(SEED)
    cases = collect(rng, model_case, CASES) + env_cases()
    write("pymdp_batch.json", "generate_batch.py", SEED, cases, oracle="pymdp 1.0.4 JAX Agent, float64")
