#!/usr/bin/env python3
"""Cases for uee-aif's Dirichlet learning, policy construction and action selection, from
pymdp 1.0.4's legacy Agent (the oracle). Writes tests/golden/pymdp_learning.json; the Rust test
crates/aif/tests/pymdp_learning.rs replays every case.

    python3 -m venv venv && venv/bin/pip install numpy inferactively-pymdp==1.0.4
    venv/bin/python tests/pymdp/generate_learning.py

Random models (1-3 factors of 2-4 states, controlled or not; 1-3 modalities over random factor
subsets, A_factor_list; B over the factor and sometimes another, B_factor_list; zeros in A and B
so that the learning masks matter; pA, pB, pD priors, learning rates, subsets to learn, the
parameter information gain on or off, E, gamma, either G term off, num_iter 0-12 and dF_tol
1e-5 to 2; about a third with distributional observations, distr_obs; some C with a time
axis; sampling_mode "marginal" or "full"), policies
from pymdp's construct_policies (lengths 1-2), 6 steps of the Agent loop:
infer_states, update_A, update_B (from the second step), infer_policies, sample_action
(deterministic); update_D at the end. A case is kept only when the choice has no near-tie (pymdp
breaks those with numpy's global stream).
"""

import numpy as np
from common import collect, random_columns, random_policy_prior, random_structure, tolist, write
from pymdp.legacy import utils
from pymdp.legacy.agent import Agent
from pymdp.legacy.control import construct_policies

SEED = 20261212
CASES = 40
STEPS = 6


def case(rng, k):
    M = random_structure(rng, 0.2)
    num_states, num_controls, num_obs = M["num_states"], M["num_controls"], M["num_obs"]
    A_factor_list, B_factor_list, A, B = M["A_factor_list"], M["B_factor_list"], M["A"], M["B"]
    nf, nm = len(num_states), len(num_obs)
    policy_len = int(rng.integers(1, 3))
    C = utils.obj_array(nm)
    C_steps = []
    for m in range(nm):
        # Preferences that vary over the policy horizon for some modalities.
        steps = policy_len + int(rng.integers(0, 2)) if rng.random() < 0.3 else 1
        C[m] = rng.normal(0.0, 1.0, size=num_obs[m]) if steps == 1 else rng.normal(0.0, 1.0, size=(num_obs[m], steps))
        C_steps.append(steps)
    D = utils.obj_array(nf)
    for f in range(nf):
        D[f] = random_columns(rng, [num_states[f]], False, 0.2)
    pA = utils.obj_array(nm)
    for m in range(nm):
        pA[m] = A[m] * float(rng.uniform(0.5, 5.0))
    pB = utils.obj_array(nf)
    for f in range(nf):
        pB[f] = B[f] * float(rng.uniform(0.5, 5.0))
    pD = utils.obj_array(nf)
    for f in range(nf):
        pD[f] = D[f] * float(rng.uniform(0.5, 5.0))
    if rng.random() < 0.3:
        pD[0][0] = 0.0  # a state level with no prior count is not learned
    policies = construct_policies(num_states, num_controls, policy_len)
    modalities_to_learn = "all" if rng.random() < 0.6 else sorted(set(int(m) for m in rng.choice(nm, size=1)))
    factors_to_learn = "all" if rng.random() < 0.6 else sorted(set(int(f) for f in rng.choice(nf, size=1)))
    lr = [float(rng.uniform(0.2, 2.0)) for _ in range(3)]
    use_param_info_gain = bool(rng.random() < 0.5)
    sampling_mode = "full" if rng.random() < 0.3 else "marginal"
    gamma = float(rng.uniform(1.0, 32.0))
    E = random_policy_prior(rng, len(policies))
    use_utility = bool(rng.random() < 0.85)
    use_states_info_gain = bool(rng.random() < 0.85)
    inference_params = {"num_iter": int(rng.integers(0, 13)), "dF": 1.0, "dF_tol": float(10 ** rng.uniform(-5, 0.3)), "compute_vfe": True}
    agent = Agent(
        A=A, B=B, C=C, D=D, pA=pA, pB=pB, pD=pD,
        A_factor_list=A_factor_list, B_factor_list=B_factor_list,
        num_controls=num_controls, policy_len=policy_len, policies=policies,
        lr_pA=lr[0], lr_pB=lr[1], lr_pD=lr[2],
        modalities_to_learn=modalities_to_learn, factors_to_learn=factors_to_learn,
        save_belief_hist=True, action_selection="deterministic",
        use_param_info_gain=use_param_info_gain, sampling_mode=sampling_mode,
        gamma=gamma, E=E, use_utility=use_utility, use_states_info_gain=use_states_info_gain,
    )
    # The legacy Agent ignores its `inference_params` argument (it always takes the defaults);
    # the attribute is what its infer_states uses.
    agent.inference_params = inference_params
    distr_obs = bool(rng.random() < 0.3)
    if distr_obs:
        observations = []
        for _ in range(STEPS):
            o = utils.obj_array(nm)
            for m in range(nm):
                o[m] = rng.dirichlet(np.ones(num_obs[m]))
            observations.append(o)
    else:
        observations = [[int(rng.integers(0, n)) for n in num_obs] for _ in range(STEPS)]
    steps = []
    qs_prev = None
    for t, obs in enumerate(observations):
        qs = agent.infer_states(obs, distr_obs=distr_obs)
        agent.update_A(obs)
        if qs_prev is not None:
            agent.update_B(qs_prev)
        agent.infer_policies()
        if sampling_mode == "full":
            top = np.sort(agent.q_pi)[::-1]
            if len(top) > 1 and top[0] - top[1] <= 1e-6:
                return None  # a near-tie: pymdp would break it at random
        for f in range(nf if sampling_mode == "marginal" else 0):
            m = np.zeros(num_controls[f])
            for p, pol in enumerate(agent.policies):
                m[pol[0, f]] += agent.q_pi[p]
            m = m / m.sum()
            top = np.sort(m)[::-1]
            if len(top) > 1 and top[0] - top[1] <= 1e-6:
                return None  # a near-tie: pymdp would break it at random
        action = agent.sample_action()
        steps.append({
            "obs": [tolist(o) for o in obs] if distr_obs else obs,
            "qs": [tolist(q) for q in qs],
            "pA": [tolist(a) for a in agent.pA],
            "A": [tolist(a) for a in agent.A],
            "pB": [tolist(b) for b in agent.pB],
            "B": [tolist(b) for b in agent.B],
            "G": tolist(agent.G),
            "q_pi": tolist(agent.q_pi),
            "action": [int(a) for a in action],
        })
        qs_prev = qs
    agent.update_D()
    return {
        "name": f"learning-{k}",
        "num_states": num_states,
        "num_controls": num_controls,
        "num_obs": num_obs,
        "A_factor_list": A_factor_list,
        "B_factor_list": B_factor_list,
        "A": [tolist(a) for a in A],
        "B": [tolist(b) for b in B],
        "C": [tolist(c) for c in C],
        "C_steps": C_steps,
        "D": [tolist(d) for d in D],
        "pA": [tolist(a) for a in pA],
        "pB": [tolist(b) for b in pB],
        "pD": [tolist(d) for d in pD],
        "policy_len": policy_len,
        "policies": [np.asarray(p).tolist() for p in policies],
        "lr_pA": lr[0], "lr_pB": lr[1], "lr_pD": lr[2],
        "use_param_info_gain": use_param_info_gain,
        "distr_obs": distr_obs,
        "sampling_mode": sampling_mode,
        "gamma": gamma,
        "E": None if E is None else tolist(E),
        "use_utility": use_utility,
        "use_states_info_gain": use_states_info_gain,
        "num_iter": inference_params["num_iter"],
        "dF_tol": inference_params["dF_tol"],
        "modalities_to_learn": None if modalities_to_learn == "all" else modalities_to_learn,
        "factors_to_learn": None if factors_to_learn == "all" else factors_to_learn,
        "steps": steps,
        "pD_end": [tolist(d) for d in agent.pD],
        "D_end": [tolist(d) for d in agent.D],
    }


def main():
    rng = np.random.default_rng(SEED)
    write("pymdp_learning.json", "generate_learning.py", SEED, collect(rng, case, CASES))


if __name__ == "__main__":
    main()
