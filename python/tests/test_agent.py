"""`uee.Agent` against pymdp 1.0.4's legacy Agent: pymdp's own legacy demos (pymdp.legacy.envs)
and random models, run through the same script with each class; every belief, q_pi, G and
action equal (1e-9), with the environments and near-ties drawing from numpy's global stream."""
import contextlib
import copy
import io
import warnings

import numpy as np
import pytest
from pymdp.legacy import utils
from pymdp.legacy.agent import Agent as PymdpAgent
from pymdp.legacy.algos import mmp as pymdp_mmp
from pymdp.legacy.envs import GridWorldEnv, TMazeEnv, TMazeEnvNullOutcome

import uee

warnings.filterwarnings("ignore")
pymdp_mmp.print = lambda *a, **k: None  # pymdp 1.0.4's MMP prints its lnA
TOL = 1e-9


def flat(x):
    if isinstance(x, np.ndarray) and x.dtype != object:
        return [float(v) for v in x.ravel()]
    out = []
    for v in x:
        out += flat(v)
    return out


def same(what, ours, theirs):
    a, b = np.array(flat(ours)), np.array(flat(theirs))
    assert a.shape == b.shape, f"{what}: shapes {a.shape} and {b.shape}"
    assert np.max(np.abs(a - b), initial=0.0) <= TOL, f"{what}: largest difference {np.max(np.abs(a - b))}"


def episode(cls, setup, observe, steps, seed, learn_A=False):
    """The demo loop of pymdp's notebooks with agent class `cls`: a record per step."""
    np.random.seed(seed)
    agent, env = setup(cls)
    records, action = [], None
    for t in range(steps):
        obs = observe(env, t, action)
        qs = agent.infer_states(obs)
        if learn_A:
            agent.update_A(obs)
        q_pi, G = agent.infer_policies()
        action = agent.sample_action()
        records.append({"obs": list(obs), "qs": copy.deepcopy(qs), "q_pi": q_pi.copy(), "G": G.copy(),
                        "action": action.copy(), "pA": copy.deepcopy(agent.pA) if learn_A else None})
    return records


def compare(setup, observe, steps, seed, learn_A=False):
    theirs = episode(PymdpAgent, setup, observe, steps, seed, learn_A)
    ours = episode(uee.Agent, setup, observe, steps, seed, learn_A)
    for t, (a, b) in enumerate(zip(ours, theirs)):
        assert a["obs"] == b["obs"], f"step {t}: the environment diverged"
        for key in ("qs", "q_pi", "G", "action") + (("pA",) if learn_A else ()):
            same(f"step {t}: {key}", a[key], b[key])
    return theirs


def env_observer(env, t, action):
    return env.reset() if t == 0 else env.step(action)


def tmaze(mmp):
    def setup(cls):
        env = TMazeEnv(reward_probs=[0.98, 0.02])
        A, B = env.get_likelihood_dist(), env.get_transition_dist()
        kw = {"inference_algo": "MMP", "inference_horizon": 2} if mmp else {}
        agent = cls(A=copy.deepcopy(A), B=copy.deepcopy(B), control_fac_idx=[0], **kw)
        agent.D[0] = utils.onehot(0, agent.num_states[0])
        agent.C[1][1], agent.C[1][2] = 3.0, -3.0
        if mmp:
            agent.reset()
        return agent, env
    return setup


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_tmaze_demo(seed):
    records = compare(tmaze(False), env_observer, 5, seed)
    assert int(records[0]["action"][0]) == 3  # it goes to the cue first


def test_the_tmaze_demo_under_mmp():
    compare(tmaze(True), env_observer, 6, 2)


def test_the_tmaze_learning_demo():
    def setup(cls):
        env = TMazeEnvNullOutcome(reward_probs=[0.85, 0.15])
        A_gp, B_gp = env.get_likelihood_dist(), env.get_transition_dist()
        pA = utils.dirichlet_like(A_gp, scale=1e16)
        pA[1][1:, 1:3, :] = 1.0
        agent = cls(A=utils.norm_dist_obj_arr(pA), pA=pA, B=copy.deepcopy(B_gp), control_fac_idx=[0],
                    modalities_to_learn=[1], lr_pA=0.25, use_param_info_gain=True)
        agent.D[0] = utils.onehot(0, agent.num_states[0])
        agent.C[1][1], agent.C[1][2] = 2.0, -2.0
        return agent, env
    compare(setup, env_observer, 60, 3, learn_A=True)


def test_the_grid_world():
    def setup(cls):
        env = GridWorldEnv(shape=[3, 3], init_state=0)
        C = utils.obj_array_zeros([9])
        C[0][8] = 4.0
        agent = cls(A=utils.to_obj_array(env.get_likelihood_dist()), B=utils.to_obj_array(env.get_transition_dist()),
                    C=C, policy_len=3)
        agent.D[0] = utils.onehot(0, 9)
        return agent, env

    def observe(env, t, action):
        return [int(env.reset(init_state=0))] if t == 0 else [int(env.step(int(action[0])))]
    compare(setup, observe, 8, 4)


def random_model(rng):
    nf = int(rng.integers(1, 4))
    num_states = [int(rng.integers(2, 5)) for _ in range(nf)]
    num_controls = [int(rng.integers(1, 4)) for _ in range(nf)]
    num_controls[0] = max(num_controls[0], 2)
    num_obs = [int(rng.integers(2, 5)) for _ in range(int(rng.integers(1, 4)))]
    A_factor_list = [sorted(set(rng.choice(nf, size=int(rng.integers(1, nf + 1)), replace=False).tolist())) for _ in num_obs]
    B_factor_list = [sorted({f, int(rng.integers(0, nf))}) if rng.random() < 0.3 else [f] for f in range(nf)]
    A = utils.random_A_matrix(num_obs, num_states, A_factor_list=A_factor_list)
    B = utils.random_B_matrix(num_states, num_controls, B_factor_list=B_factor_list)
    C = utils.obj_array_from_list([rng.normal(size=n) for n in num_obs])
    return dict(A=A, B=B, C=C, A_factor_list=A_factor_list, B_factor_list=B_factor_list, num_controls=num_controls), num_obs


CONFIGS = [
    {},
    {"policy_len": 2, "gamma": 4.0},
    {"learn": True, "use_param_info_gain": True},
    {"inference_algo": "MMP", "inference_horizon": 3},
    {"inference_algo": "MMP", "inference_horizon": 2, "policy_sep_prior": True, "policy_len": 2},
    {"sophisticated": True, "si_horizon": 2},
    {"action_selection": "stochastic", "alpha": 3.0},
    {"sampling_mode": "full", "action_selection": "stochastic", "alpha": 8.0, "policy_len": 2},
    {"sampling_mode": "full", "use_utility": False},
    {"goal": True, "ii_depth": 4, "ii_threshold": 0.2},
    {"prior": True, "use_states_info_gain": False},
    {"distr_obs": True, "learn": True},
]


@pytest.mark.parametrize("k", range(36))
def test_random_models(k):
    rng = np.random.default_rng(1000 + k)
    config = dict(CONFIGS[k % len(CONFIGS)])
    learn = config.pop("learn", False)
    distr_obs = config.pop("distr_obs", False)
    M, num_obs = random_model(rng)
    num_states = [b.shape[0] for b in M["B"]]
    if config.pop("goal", False):
        M["B_factor_list"] = [[f] for f in range(len(num_states))]
        M["B"] = utils.random_B_matrix(num_states, M["num_controls"])
        M["H"] = [np.eye(n)[int(rng.integers(0, n))] for n in num_states]
    if config.pop("prior", False):
        n_policies = int(np.prod([c for c in M["num_controls"]]))
        E = rng.random(n_policies)
        M["E"] = E / E.sum()
        M["pD"] = utils.obj_array_from_list([rng.random(n) + 0.1 for n in num_states])
    if learn:
        M["pA"] = utils.dirichlet_like(M["A"], scale=2.0)
        M["pB"] = utils.dirichlet_like(M["B"], scale=2.0)
    if distr_obs:
        observations = [utils.obj_array_from_list([rng.dirichlet(np.ones(n)) for n in num_obs]) for _ in range(6)]
    else:
        observations = [[int(rng.integers(0, n)) for n in num_obs] for _ in range(6)]

    def setup(cls):
        return cls(**copy.deepcopy(M), **config), None

    def run(cls):
        np.random.seed(k)
        agent, _ = setup(cls)
        out, qs_prev = [], None
        for obs in observations:
            qs = agent.infer_states(obs, distr_obs=distr_obs)
            if learn:
                agent.update_A(obs)
                if qs_prev is not None:
                    agent.update_B(qs_prev)
            q_pi, G = agent.infer_policies()
            action = agent.sample_action()
            out.append((copy.deepcopy(qs), q_pi.copy(), G.copy(), action.copy(),
                        copy.deepcopy(agent.pB) if learn else None))
            qs_prev = qs
        if "pD" in M:
            out.append((agent.update_D(agent.qs), agent.D, agent.E, agent.qs, None))
        return out
    with contextlib.redirect_stdout(io.StringIO()):
        theirs = run(PymdpAgent)
    ours = run(uee.Agent)
    for t, (a, b) in enumerate(zip(ours, theirs)):
        names = ("qs", "q_pi", "G", "action", "pB") if t < len(observations) else ("pD", "D", "E", "qs", "-")
        for name, x, y in zip(names, a, b):
            if y is not None:
                same(f"{config} step {t}: {name}", x, y)


def test_bad_arguments_are_python_exceptions():
    M, _ = random_model(np.random.default_rng(5))
    with pytest.raises(TypeError, match="A matrix"):
        uee.Agent(A=[1, 2], B=M["B"])
    with pytest.raises(ValueError, match="sampling_mode"):
        uee.Agent(A=M["A"], B=M["B"], A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"], sampling_mode="best")
    agent = uee.Agent(A=M["A"], B=M["B"], A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"])
    with pytest.raises(ValueError, match="observation of modality"):
        agent.infer_states([99] * len(M["A"]))
    bad = copy.deepcopy(M["A"])
    bad[0] = bad[0][:, :1] if bad[0].ndim == 2 else bad[0][..., :1]
    with pytest.raises(ValueError, match="A\\[0\\] has shape"):
        uee.Agent(A=bad, B=M["B"], A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"]).infer_states([0] * len(M["A"]))
    with pytest.raises(ValueError, match="update_A needs pA"):
        agent.update_A([0] * len(M["A"]))


def test_the_agent_demo():
    """pymdp's "generative model from the ground up" agent demo: a context (2 states) and a choice
    (3 states, controlled); a hint, a reward and the choice observed; the world sampled with
    numpy's global stream."""
    def setup(cls):
        num_states, num_obs = [2, 3], [3, 3, 3]
        A = utils.obj_array_zeros([[o] + num_states for o in num_obs])
        A[0][:, :, 0] = A[0][:, :, 1] = 1.0 / 3.0
        A[0][:, :, 2] = np.array([[0.8, 0.2], [0.0, 0.0], [0.2, 0.8]])
        A[1][2, :, 0] = A[1][2, :, 2] = 1.0
        A[1][0:2, :, 1] = np.array([[0.73105858, 0.26894142], [0.26894142, 0.73105858]])
        for k in range(3):
            A[2][k, :, k] = 1.0
        B = utils.obj_array(2)
        B[0] = np.eye(2).reshape(2, 2, 1)
        B[1] = np.zeros((3, 3, 3))
        for a in range(3):
            B[1][a, :, a] = 1.0
        C = utils.obj_array_zeros(num_obs)
        C[1][0], C[1][1] = 1.0, -2.0
        agent = cls(A=A, B=B, C=C, control_fac_idx=[1])
        world = {"A": A, "B": B, "state": [1, 0]}
        return agent, world

    def observe(world, t, action):
        s = world["state"]
        if action is not None:
            s[1] = int(action[1])
        return [int(utils.sample(world["A"][m][:, s[0], s[1]])) for m in range(3)]
    compare(setup, observe, 6, 11)


def test_action_selection_is_pymdps_to_the_draw():
    """`sample_action` against pymdp's `control.sample_action` (marginal, deterministic and
    stochastic) and `select_highest` on the same q_pi and policies from the same global stream:
    exact ties, near-ties within 1e-8, ties just outside, several factors, a factor of one action."""
    from pymdp.legacy import control

    rng = np.random.default_rng(3)
    num_controls = [4, 1, 3]
    policies = [np.array([[a, 0, b]]) for a in range(4) for b in range(3)]
    cases = []
    for k in range(60):
        q_pi = rng.dirichlet(np.ones(len(policies)))
        if k % 3 == 0:
            q_pi = np.round(q_pi * 4) / max(np.round(q_pi * 4).sum(), 1.0)  # exact ties
        if k % 3 == 1:
            q_pi[1] = q_pi[0] + (0.5e-8 if k % 2 else 2e-8)  # within and outside 1e-8
        cases.append(q_pi)
    # An agent whose factors have those controls (policies in the same order).
    A = utils.random_A_matrix([2], [4, 1, 3])
    B = utils.construct_controllable_B([4, 1, 3], num_controls)
    for selection in ("deterministic", "stochastic"):
        agent = uee.Agent(A=A, B=B, action_selection=selection)
        assert [p.tolist() for p in agent.policies] == [p.tolist() for p in policies]
        for q_pi in cases:
            np.random.seed(17)
            theirs = control.sample_action(q_pi, policies, num_controls, action_selection=selection, alpha=16.0)
            after_theirs = np.random.random()
            np.random.seed(17)
            agent.q_pi = q_pi
            ours = agent.sample_action()
            assert list(ours) == list(theirs), f"{selection}: {q_pi}"
            assert np.random.random() == after_theirs, "a different number of draws"

    def full(values):
        """An agent that picks a policy by `select_highest(q_pi)` (sampling_mode "full"); policy k is action k."""
        n = len(values)
        agent = uee.Agent(A=utils.random_A_matrix([2], [n]), B=utils.construct_controllable_B([n], [n]),
                          sampling_mode="full")
        agent.q_pi = values
        return agent

    for values in cases + [np.array([0.3, 0.3, 0.4 - 1e-9]), np.array([1.0]), np.array([-2.0, -2.0 + 1e-9])]:
        np.random.seed(4)
        theirs = control.select_highest(values)
        np.random.seed(4)
        assert int(full(values).sample_action()[0]) == theirs
    # Nothing is within 1e-8 of a NaN or infinite maximum: pymdp fails to index; this says why.
    for values in (np.array([0.5, np.nan]), np.array([0.2, np.inf]), np.array([np.nan, 1.0, 1.0])):
        with pytest.raises(IndexError):
            control.select_highest(values)
        with pytest.raises(ValueError, match="NaN|infinite"):
            full(values).sample_action()


def test_learning_keeps_the_engine_and_an_edit_reaches_it():
    """After update_A the engine goes on as it is (nothing is rebuilt at the next call), and a
    rebuild from the same arrays with the state carried over gives the same bytes; an A edited in
    place into something that is not a distribution is a ValueError naming it at the next call."""
    M, _ = random_model(np.random.default_rng(5))
    for novelty in (False, True):
        pA = utils.dirichlet_like(M["A"], scale=2.0)
        agent = uee.Agent(A=M["A"], B=M["B"], pA=pA, A_factor_list=M["A_factor_list"],
                          B_factor_list=M["B_factor_list"], use_param_info_gain=novelty)
        obs = [0] * len(M["A"])
        agent.infer_states(obs)
        agent.update_A(obs)
        in_place = agent._core
        agent.infer_policies()
        assert agent._core is in_place, "the engine was built again"
        q_pi, G = agent.q_pi.copy(), agent.G.copy()
        agent._snapshot = uee._uee.Snapshot()  # forgets what was pushed: a rebuild from the same arrays
        q_pi2, G2 = agent.infer_policies()
        assert agent._core is not in_place
        assert q_pi.tobytes() == q_pi2.tobytes() and G.tobytes() == G2.tobytes()
        agent.A[0] *= 2.0
        with pytest.raises(ValueError, match="A\\[m0\\]: summed over its outcome axis.*not 1"):
            agent.infer_policies()


ATTRIBUTES = ["num_controls", "control_fac_idx", "A_factor_list", "B_factor_list", "mb_dict", "factorized",
              "policies", "C", "D", "E", "edge_handling_params", "inference_params", "inference_horizon",
              "inference_algo", "num_obs", "num_states"]


@pytest.mark.parametrize("k", range(12))
def test_the_constructors_defaults_are_pymdps(k):
    """What each constructor makes of what a script leaves out (num_controls from each B's last
    axis, control_fac_idx, factor lists, mb_dict, policies, C, D from pD, E, the edge
    handling, inference_params): the same attributes as pymdp's."""
    rng = np.random.default_rng(100 + k)
    model, num_obs = random_model(rng)
    given = dict(A=model["A"], B=model["B"])
    if k % 2:
        given.update(A_factor_list=model["A_factor_list"], B_factor_list=model["B_factor_list"])
    else:
        given["A"] = utils.random_A_matrix(num_obs, [b.shape[0] for b in model["B"]])
        given["B"] = utils.random_B_matrix([b.shape[0] for b in model["B"]], [b.shape[-1] for b in model["B"]])
    if k % 3 == 1:
        given["pD"] = utils.obj_array_from_list([rng.uniform(0.5, 3.0, size=b.shape[0]) for b in given["B"]])
    if k % 4 == 2:
        given["policies"] = [np.array([[int(rng.integers(0, b.shape[-1])) for b in given["B"]]]) for _ in range(3)]
    if k % 4 == 3:
        given.update(inference_algo="MMP", inference_horizon=2, policy_sep_prior=bool(k % 8 == 7))
    if k % 5 == 4:
        given["policy_len"] = 2
    ours, theirs = uee.Agent(**given), PymdpAgent(**given)
    for name in ATTRIBUTES:
        a, b = getattr(ours, name), getattr(theirs, name)
        if name in ("C", "D", "E", "policies"):
            same(name, a, b)
            assert len(a) == len(b), name
        else:
            assert a == b or (np.asarray(a) == np.asarray(b)).all(), f"{name}: {a!r} and {b!r}"


def test_an_edit_in_place_is_seen_and_nothing_else_rebuilds():
    """uee.Agent pushes its arrays to the engine only when their bytes change: the snapshot sees
    an edit in place at any depth, a member replaced, a dtype or shape changed, None given or
    taken, and nothing when nothing changed."""
    s = uee._uee.Snapshot()
    a = utils.obj_array_from_list([np.zeros(3), np.ones((2, 2))])
    b = np.arange(6.0).reshape(2, 3)
    assert s.changed(a, b, None) and not s.changed(a, b, None)
    a[1][0, 1] = 0.5
    assert s.changed(a, b, None) and not s.changed(a, b, None)
    a[0] = np.zeros(3)  # the same bytes in a new array: nothing to push
    assert not s.changed(a, b, None)
    a[0] = np.zeros(4)
    assert s.changed(a, b, None)
    assert s.changed(a, b.T, None) and not s.changed(a, b.T, None)  # not contiguous
    assert s.changed(a, b.astype(np.int64), None)
    assert s.changed(a, b, [np.array([0, 1])]) and not s.changed(a, b, [np.array([0, 1])])
    assert s.changed(a, b, [np.array([0, 1]), np.array([1, 0])])
    assert s.changed(a, b)
    M, _ = random_model(np.random.default_rng(9))
    agent = uee.Agent(A=M["A"], B=M["B"], C=M["C"], A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"])
    theirs = PymdpAgent(A=M["A"], B=M["B"], C=M["C"], A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"])
    for k in range(4):
        obs = [k % n for n in [a.shape[0] for a in M["A"]]]
        core = agent._core
        same("qs", agent.infer_states(obs), theirs.infer_states(obs))
        same("q_pi", agent.infer_policies()[0], theirs.infer_policies()[0])
        assert (agent._core is core) == (k != 2), k
        if k == 1:  # in place, as pymdp's demos edit preferences
            agent.C[0][0] += 3.0
            theirs.C[0][0] += 3.0
    # Options edited in place count too (a dict, a list), and equal ones do not.
    core = agent._core
    agent.infer_policies()
    assert agent._core is core
    agent.inference_params["num_iter"] = 3
    agent.infer_policies()
    assert agent._core is not core
    core = agent._core
    agent.gamma = float(agent.gamma)
    agent.infer_policies()
    assert agent._core is core


def test_sample_action_sees_the_policies_and_options_it_reads():
    """sample_action checks only what it reads of the model (the policies and the options): a
    policy edited in place, or the action selection changed, reaches it, as in pymdp; an edit of
    C before it reaches the engine at the next infer_policies, which reads C."""
    M, _ = random_model(np.random.default_rng(21))
    kw = dict(A=M["A"], B=M["B"], C=M["C"], A_factor_list=M["A_factor_list"], B_factor_list=M["B_factor_list"],
              action_selection="deterministic", sampling_mode="full")
    agent, theirs = uee.Agent(**kw), PymdpAgent(**kw)
    obs = [0 for _ in M["A"]]
    same("qs", agent.infer_states(obs), theirs.infer_states(obs))
    same("q_pi", agent.infer_policies()[0], theirs.infer_policies()[0])
    best = int(np.argmax(theirs.q_pi))
    core = agent._core
    np.testing.assert_array_equal(agent.sample_action(), theirs.sample_action())
    assert agent._core is core, "nothing changed: no push"
    # The most probable policy's first actions edited in place (each to another control where
    # the factor has more than one): the next action follows them.
    edited = [(int(a) + 1) % n for a, n in zip(theirs.policies[best][0], theirs.num_controls)]
    assert edited != [int(a) for a in theirs.policies[best][0]]
    for p in (agent.policies, theirs.policies):
        p[best][0, :] = edited
    np.testing.assert_array_equal(agent.sample_action(), theirs.sample_action())
    np.testing.assert_array_equal(agent.sample_action(), edited)
    assert agent._core is not core
    # C edited before sample_action: pushed at the next call that reads it.
    core = agent._core
    agent.C[0][0] += 2.0
    theirs.C[0][0] += 2.0
    agent.sample_action()
    assert agent._core is core
    same("q_pi", agent.infer_policies()[0], theirs.infer_policies()[0])
    assert agent._core is not core
