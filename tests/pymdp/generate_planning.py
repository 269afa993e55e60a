#!/usr/bin/env python3
"""Cases for uee-aif's marginal message passing (MMP), sophisticated and inductive inference, and
pymdp's own legacy demos, from pymdp 1.0.4's legacy Agent (the oracle). Writes
tests/golden/pymdp_planning.json; crates/aif/tests/pymdp_planning.rs replays every case.

    python3 -m venv venv && venv/bin/pip install numpy inferactively-pymdp==1.0.4
    venv/bin/python tests/pymdp/generate_planning.py

- "mmp-*": random models (1-3 factors of 2-4 states, controlled or not, A_factor_list subsets,
  B_factor_list interactions), policies of 1-2 steps, inference_horizon 2-4, use_BMA or
  policy_sep_prior, num_iter 1-12, tau, grad_descent on or off, E, gamma, either G term off,
  distributional observations, C with a time axis, inductive inference (H) for some; 7 steps of
  infer_states, infer_policies, sample_action, then update_D. Each step also carries the novelty
  of a random pA under every policy as pymdp's calc_pA_info_gain_factorized computes it on the
  Agent's future beliefs (the Agent itself raises on use_param_info_gain under MMP).
- "si-*": random small models with sophisticated=True (si_horizon 1-3, the prune thresholds and
  penalty varied, inductive inference for some), 4 steps.
- "ii-*": VANILLA inference with inductive inference (H, ii_depth, ii_threshold), 5 steps.
- "demo-*": pymdp.legacy.envs: the T-maze (VANILLA and MMP), the T-maze with learning of the
  reward likelihood (TMazeEnvNullOutcome, update_A, parameter information gain) and the grid
  world (GridWorldEnv, policies of 3 steps), as pymdp's legacy demo notebooks set them up.
  The environments draw from numpy's global stream; the observations they gave are recorded.

Where pymdp breaks a near-tie between actions at random, the case records which of the tied
actions it took ("ties"), and the replay takes the same.
"""
import contextlib
import copy
import io
import warnings

import numpy as np
from common import collect, random_columns, random_policy_prior, random_structure, tolist, write
from pymdp.legacy import control, inference, utils
from pymdp.legacy.agent import Agent
from pymdp.legacy.envs import GridWorldEnv, TMazeEnv, TMazeEnvNullOutcome

SEED = 20261213
warnings.filterwarnings("ignore")

# With grad_descent=False, pymdp 1.0.4's run_mmp_factorized returns F as a 1-element array, which
# numpy 2 refuses to store into the Agent's F vector. Only the type is changed here: the same
# number, as a float.
_run_mmp_factorized = inference.run_mmp_factorized


def _run_mmp_factorized_float(*args, **kwargs):
    qs, F = _run_mmp_factorized(*args, **kwargs)
    return qs, float(np.asarray(F).item())


inference.run_mmp_factorized = _run_mmp_factorized_float


def beliefs(q):
    return [tolist(f) for f in q]


def random_model(rng, **limits):
    """A random model (tests/pymdp/common.py) and its D."""
    M = random_structure(rng, 0.15, **limits)
    D = utils.obj_array(len(M["num_states"]))
    for f, n in enumerate(M["num_states"]):
        D[f] = random_columns(rng, [n], False, 0.15)
    return dict(M, D=D)


def preferences(rng, num_obs, steps_for):
    C = utils.obj_array(len(num_obs))
    C_steps = []
    for m, n in enumerate(num_obs):
        steps = steps_for(m)
        C[m] = rng.normal(0.0, 1.0, size=n) if steps == 1 else rng.normal(0.0, 1.0, size=(n, steps))
        C_steps.append(steps)
    return C, C_steps


def goal(rng, num_states):
    """H: a goal state per factor (sometimes two)."""
    H = []
    for n in num_states:
        h = np.zeros(n)
        h[int(rng.integers(0, n))] = 1.0
        if n > 2 and rng.random() < 0.3:
            h[int(rng.integers(0, n))] = 1.0
        H.append(h)
    return H


def marginal_ties(agent):
    """For each factor whose action marginals have a near-tie (pymdp's select_highest): the
    candidates; None when there is none."""
    ties = []
    for f, n in enumerate(agent.num_controls):
        m = np.zeros(n)
        for p, pol in enumerate(agent.policies):
            m[int(pol[0, f])] += agent.q_pi[p]
        m = m / m.sum()
        cands = [a for a in range(n) if abs(m[a] - m.max()) <= 1e-8]
        ties.append(cands if len(cands) > 1 else None)
    return ties


def model_fields(M, C, C_steps):
    return {
        "num_states": M["num_states"], "num_controls": M["num_controls"], "num_obs": M["num_obs"],
        "A_factor_list": M["A_factor_list"], "B_factor_list": M["B_factor_list"],
        "A": [tolist(a) for a in M["A"]], "B": [tolist(b) for b in M["B"]],
        "C": [tolist(c) for c in C], "C_steps": C_steps, "D": [tolist(d) for d in M["D"]],
    }


def run(agent, observe, steps, distr_obs=False, learn_A=False, pA_probe=None, near_tie_fails=True):
    """The Agent loop; `observe(t, last_action)` gives the next observation."""
    out = []
    action = None
    for t in range(steps):
        obs = observe(t, action)
        with contextlib.redirect_stdout(io.StringIO()):  # pymdp 1.0.4's MMP prints its lnA
            qs = agent.infer_states(obs, distr_obs=distr_obs)
        if learn_A:
            agent.update_A(obs)
        agent.infer_policies()
        record = {"obs": [tolist(o) for o in obs] if distr_obs else [int(o) for o in obs]}
        if agent.inference_algo == "MMP":
            record["qs"] = [[beliefs(q) for q in seq] for seq in qs]
            record["F"] = tolist(agent.F)
            if pA_probe is not None:
                future = agent.get_future_qs()
                novelty = []
                for p in range(len(agent.policies)):
                    qo = control.get_expected_obs_factorized(future[p], agent.A, agent.A_factor_list)
                    novelty.append(float(np.asarray(control.calc_pA_info_gain_factorized(pA_probe, qo, future[p], agent.A_factor_list)).item()))
                record["pA_novelty"] = novelty
        else:
            record["qs"] = beliefs(qs)
        record["G"] = tolist(agent.G)
        record["q_pi"] = tolist(agent.q_pi)
        ties = marginal_ties(agent)
        if near_tie_fails and any(t is not None for t in ties):
            return None
        action = agent.sample_action()
        record["ties"] = [None if c is None else c.index(int(action[f])) for f, c in enumerate(ties)]
        record["action"] = [int(a) for a in action]
        if learn_A:
            record["pA"] = [tolist(a) for a in agent.pA]
        if agent.inference_algo == "MMP":
            lb = agent.latest_belief
            if agent.edge_handling_params["policy_sep_prior"]:
                record["latest"] = [beliefs(b) for b in lb]
            else:
                record["latest"] = beliefs(lb)
        out.append(record)
    return out


def random_observer(rng, num_obs, distr_obs):
    def observe(t, action):
        if distr_obs:
            o = utils.obj_array(len(num_obs))
            for m, n in enumerate(num_obs):
                o[m] = rng.dirichlet(np.ones(n))
            return o
        return [int(rng.integers(0, n)) for n in num_obs]
    return observe


def mmp_case(rng, k):
    M = random_model(rng)
    policy_len = int(rng.integers(1, 3))
    C, C_steps = preferences(rng, M["num_obs"], lambda m: policy_len + 1 + int(rng.integers(0, 2)) if rng.random() < 0.3 else 1)
    policies = control.construct_policies(M["num_states"], M["num_controls"], policy_len)
    if len(policies) > 36:
        return None  # keeps the committed beliefs (policy x time x factor) small
    horizon = int(rng.integers(2, 5))
    edge = "sep" if rng.random() < 0.35 else "bma"
    gamma = float(rng.uniform(1.0, 32.0))
    E = random_policy_prior(rng, len(policies))
    use_utility = bool(rng.random() < 0.85)
    use_states_info_gain = bool(rng.random() < 0.85)
    H = goal(rng, M["num_states"]) if (rng.random() < 0.25 and all(len(d) == 1 for d in M["B_factor_list"])) else None
    ii_depth, ii_threshold = int(rng.integers(1, 8)), float(rng.uniform(0.01, 0.4))
    params = {"num_iter": int(rng.integers(1, 13)), "grad_descent": bool(rng.random() < 0.8), "tau": float(rng.uniform(0.05, 0.6))}
    distr_obs = bool(rng.random() < 0.25)
    pD = utils.obj_array(len(M["num_states"]))
    for f in range(len(M["num_states"])):
        pD[f] = M["D"][f] * float(rng.uniform(0.5, 5.0))
    agent = Agent(A=M["A"], B=M["B"], C=C, D=M["D"], E=E, pD=pD, H=H, ii_depth=ii_depth, ii_threshold=ii_threshold,
                  A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"], num_controls=M["num_controls"],
                  policy_len=policy_len, policies=policies, gamma=gamma, use_utility=use_utility,
                  use_states_info_gain=use_states_info_gain, inference_algo="MMP", inference_horizon=horizon,
                  use_BMA=(edge == "bma"), policy_sep_prior=(edge == "sep"))
    agent.inference_params = params
    pA_probe = utils.obj_array(len(M["num_obs"]))
    for m in range(len(M["num_obs"])):
        pA_probe[m] = M["A"][m] * float(rng.uniform(0.5, 5.0)) + (rng.random(M["A"][m].shape) < 0.5) * rng.uniform(0.0, 2.0, M["A"][m].shape)
    steps = run(agent, random_observer(rng, M["num_obs"], distr_obs), 7, distr_obs=distr_obs, pA_probe=pA_probe)
    if steps is None:
        return None
    agent.update_D()
    case = {"name": f"mmp-{k}", "kind": "mmp", **model_fields(M, C, C_steps)}
    case.update({
        "policies": [np.asarray(p).tolist() for p in policies], "gamma": gamma, "E": None if E is None else tolist(E),
        "use_utility": use_utility, "use_states_info_gain": use_states_info_gain,
        "H": None if H is None else [tolist(h) for h in H], "ii_depth": ii_depth, "ii_threshold": ii_threshold,
        "horizon": horizon, "edge": edge, "mmp": params, "distr_obs": distr_obs,
        "pD": [tolist(d) for d in pD], "pA_probe": [tolist(a) for a in pA_probe],
        "steps": steps, "pD_end": [tolist(d) for d in agent.pD], "D_end": [tolist(d) for d in agent.D],
    })
    return case


def si_case(rng, k):
    M = random_model(rng, max_factors=2, max_states=3, max_modalities=2, max_outcomes=3, interactions=False)
    C, C_steps = preferences(rng, M["num_obs"], lambda m: 1)
    policies = control.construct_policies(M["num_states"], M["num_controls"], 1)
    H = goal(rng, M["num_states"]) if rng.random() < 0.3 else None
    si = {"si_horizon": int(rng.integers(1, 4)), "si_policy_prune_threshold": float(rng.uniform(0.0, 0.3)),
          "si_state_prune_threshold": float(rng.uniform(0.0, 0.3)), "si_prune_penalty": float(rng.choice([512.0, 16.0, 2.0]))}
    agent = Agent(A=M["A"], B=M["B"], C=C, D=M["D"], H=H, A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"],
                  num_controls=M["num_controls"], policies=policies, sophisticated=True, **si)
    steps = run(agent, random_observer(rng, M["num_obs"], False), 4)
    if steps is None:
        return None
    case = {"name": f"si-{k}", "kind": "si", **model_fields(M, C, C_steps)}
    case.update({"policies": [np.asarray(p).tolist() for p in policies], "gamma": 16.0, "E": None,
                 "use_utility": True, "use_states_info_gain": True, "H": None if H is None else [tolist(h) for h in H],
                 "ii_depth": 10, "ii_threshold": 1 / 16, "si": si, "steps": steps})
    return case


def ii_case(rng, k):
    M = random_model(rng, interactions=False)
    policy_len = int(rng.integers(1, 3))
    C, C_steps = preferences(rng, M["num_obs"], lambda m: 1)
    policies = control.construct_policies(M["num_states"], M["num_controls"], policy_len)
    H = goal(rng, M["num_states"])
    ii_depth, ii_threshold = int(rng.integers(1, 10)), float(rng.uniform(0.01, 0.4))
    agent = Agent(A=M["A"], B=M["B"], C=C, D=M["D"], H=H, ii_depth=ii_depth, ii_threshold=ii_threshold,
                  A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"], num_controls=M["num_controls"],
                  policy_len=policy_len, policies=policies)
    steps = run(agent, random_observer(rng, M["num_obs"], False), 5)
    if steps is None:
        return None
    case = {"name": f"ii-{k}", "kind": "vanilla", **model_fields(M, C, C_steps)}
    case.update({"policies": [np.asarray(p).tolist() for p in policies], "gamma": 16.0, "E": None,
                 "use_utility": True, "use_states_info_gain": True, "H": [tolist(h) for h in H],
                 "ii_depth": ii_depth, "ii_threshold": ii_threshold, "I": [tolist(i) for i in agent.I], "steps": steps})
    return case


def env_model(A, B, A_factor_list=None):
    num_states = [b.shape[0] for b in B]
    return dict(num_states=num_states, num_controls=[b.shape[-1] for b in B], num_obs=[a.shape[0] for a in A],
                A_factor_list=A_factor_list or [list(range(len(B))) for _ in A],
                B_factor_list=[[f] for f in range(len(B))], A=A, B=B, D=None)


def env_observer(env):
    def observe(t, action):
        return env.reset() if t == 0 else env.step(action)
    return observe


def demo_tmaze(mmp):
    """pymdp's legacy tmaze_demo: reward probabilities 0.98/0.02, location controllable, the agent
    starts at the centre, prefers reward (+3) to loss (-3); 5 steps (optionally under MMP)."""
    np.random.seed(1 if not mmp else 2)
    env = TMazeEnv(reward_probs=[0.98, 0.02])
    A, B = env.get_likelihood_dist(), env.get_transition_dist()
    kw = {"inference_algo": "MMP", "inference_horizon": 2} if mmp else {}
    agent = Agent(A=copy.deepcopy(A), B=copy.deepcopy(B), control_fac_idx=[0], **kw)
    agent.D[0] = utils.onehot(0, agent.num_states[0])
    agent.C[1][1], agent.C[1][2] = 3.0, -3.0
    if mmp:
        agent.reset()  # the edge belief takes the new D
    steps = run(agent, env_observer(env), 5, near_tie_fails=False)
    M = env_model(A, B)
    M["D"] = agent.D
    case = {"name": "demo-tmaze" + ("-mmp" if mmp else ""), "kind": "mmp" if mmp else "vanilla", **model_fields(M, agent.C, [1] * len(A))}
    case.update({"policies": [np.asarray(p).tolist() for p in agent.policies], "gamma": 16.0, "E": None,
                 "use_utility": True, "use_states_info_gain": True, "H": None, "steps": steps})
    if mmp:
        case.update({"horizon": 2, "edge": "bma", "mmp": {"num_iter": 10, "grad_descent": True, "tau": 0.25}, "distr_obs": False})
    return case


def demo_tmaze_learning():
    """pymdp's legacy tmaze_learning_demo: the null-outcome T-maze, the reward likelihood learned
    from a flat prior (lr_pA 0.25, modality 1 only) with the parameter information gain; 40 steps."""
    np.random.seed(3)
    env = TMazeEnvNullOutcome(reward_probs=[0.85, 0.15])
    A_gp, B_gp = env.get_likelihood_dist(), env.get_transition_dist()
    pA = utils.dirichlet_like(A_gp, scale=1e16)
    pA[1][1:, 1:3, :] = 1.0
    A_gm = utils.norm_dist_obj_arr(pA)
    agent = Agent(A=A_gm, pA=pA, B=copy.deepcopy(B_gp), control_fac_idx=[0], modalities_to_learn=[1], lr_pA=0.25,
                  use_param_info_gain=True)
    agent.D[0] = utils.onehot(0, agent.num_states[0])
    agent.C[1][1], agent.C[1][2] = 2.0, -2.0
    steps = run(agent, env_observer(env), 40, learn_A=True, near_tie_fails=False)
    M = env_model(A_gm, B_gp)
    M["D"] = agent.D
    case = {"name": "demo-tmaze-learning", "kind": "vanilla", **model_fields(M, agent.C, [1] * len(A_gm))}
    case.update({"policies": [np.asarray(p).tolist() for p in agent.policies], "gamma": 16.0, "E": None,
                 "use_utility": True, "use_states_info_gain": True, "H": None, "learn_A": True,
                 "pA": [tolist(a) for a in pA], "modalities_to_learn": [1], "lr_pA": 0.25, "steps": steps})
    return case


def demo_grid_world():
    """A 3x3 GridWorldEnv (position observed exactly), the agent prefers the far corner and plans
    3 steps ahead (125 policies); 8 steps from the opposite corner."""
    np.random.seed(4)
    env = GridWorldEnv(shape=[3, 3], init_state=0)
    A = utils.to_obj_array(env.get_likelihood_dist())
    B = utils.to_obj_array(env.get_transition_dist())
    C = utils.obj_array_zeros([9])
    C[0][8] = 4.0
    agent = Agent(A=A, B=B, C=C, policy_len=3)
    agent.D[0] = utils.onehot(0, 9)

    def observe(t, action):
        return [int(env.reset(init_state=0))] if t == 0 else [int(env.step(int(action[0])))]
    steps = run(agent, observe, 8, near_tie_fails=False)
    M = env_model(A, B)
    M["D"] = agent.D
    case = {"name": "demo-grid-world", "kind": "vanilla", **model_fields(M, C, [1])}
    case.update({"policies": [np.asarray(p).tolist() for p in agent.policies], "gamma": 16.0, "E": None,
                 "use_utility": True, "use_states_info_gain": True, "H": None, "steps": steps})
    return case


def main():
    rng = np.random.default_rng(SEED)
    cases = collect(rng, mmp_case, 30) + collect(rng, si_case, 16) + collect(rng, ii_case, 10)
    cases += [demo_tmaze(False), demo_tmaze(True), demo_tmaze_learning(), demo_grid_world()]
    write("pymdp_planning.json", "generate_planning.py", SEED, cases)


if __name__ == "__main__":
    main()
