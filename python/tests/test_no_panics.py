"""Malformed input to every entry point raises an ordinary exception (ValueError, TypeError,
...), never a Rust panic (pyo3's PanicException, a BaseException)."""
import numpy as np
import pytest

import uee
from uee import _uee


def mutate(rng, x):
    """A malformed variant of a float array."""
    choice = rng.integers(0, 7)
    if choice == 0:
        return np.full(x.shape, np.nan)
    if choice == 1:
        return -x
    if choice == 2:
        return x.reshape(-1)
    if choice == 3:
        return np.zeros((0,) + x.shape[1:])
    if choice == 4:
        return x[..., :1] if x.ndim > 1 else x[:1]
    if choice == 5:
        return np.zeros(())
    return x * 1e308


def call(f, *args, **kwargs):
    try:
        f(*args, **kwargs)
    except Exception:
        pass  # an ordinary exception is the point; a PanicException is a BaseException and escapes


def test_malformed_models_and_inputs_never_panic():
    rng = np.random.default_rng(3)
    A = [np.full((2, 3), 0.5), np.full((3, 3, 2), 1 / 3)]
    B = [np.eye(3).reshape(3, 3, 1).repeat(2, axis=2), np.eye(2).reshape(2, 2, 1)]
    C = [np.zeros(2), np.zeros(3)]
    D = [np.ones(3) / 3, np.ones(2) / 2]
    af, bf = [[0], [0, 1]], [[0], [1]]
    policies = [[[0, 0]], [[1, 0]]]
    for _ in range(300):
        a, b, c, d = [list(v) for v in (A, B, C, D)]
        target = rng.integers(0, 4)
        group = (a, b, c, d)[target]
        k = int(rng.integers(0, len(group)))
        group[k] = mutate(rng, group[k])
        call(_uee.Engine, a, af, b, bf, c, d, policies)
    engine = _uee.Engine(A, af, B, bf, C, D, policies)
    q = [np.ones(3) / 3, np.ones(2) / 2]
    bad_obs = [[5, 0], [0], [-1, 0], [2**40, 0], [], [0, 0, 0]]
    for obs in bad_obs:
        call(engine.infer_states, obs, q)
        call(engine.update_a, [a.copy() for a in A], obs, q, 1.0, None)
    for bad_q in ([np.ones(4)], [np.ones(3), np.full(2, np.nan)], [], [np.ones((3, 1)), np.ones(2)]):
        call(engine.infer_states, [0, 0], bad_q)
        call(engine.infer_policies, bad_q)
        call(engine.infer_policies_sophisticated, bad_q, 2, 0.1, 0.1, 5.0)
        call(engine.predict, bad_q, [0, 0])
    call(engine.predict, q, [9, 9])
    call(engine.infer_policies_sophisticated, q, 3, float("nan"), 0.1, 1.0)
    call(engine.infer_states_mmp, [[0, 0], [1, 1]], False, [], [q], False, 10, True, 0.25)
    call(engine.infer_states_mmp, [[0, 0]], False, [], [q], True, 10, True, 0.25)
    call(engine.infer_states_mmp, [[0, 0]], True, [], [q], False, 10, True, 0.25)
    call(engine.infer_states_mmp, [[0, 0]], False, [], [], False, 0, True, float("inf"))
    call(engine.infer_policies_mmp, [[q]], np.zeros(5))
    call(engine.update_b, [b.copy() for b in B], [7, 0], q, q, 1.0, None)
    for _ in range(100):
        a = [x.copy() for x in A]
        k = int(rng.integers(0, len(a)))
        a[k] = mutate(rng, a[k])
        call(engine.with_likelihoods, [0, 1], a)
        call(engine.with_likelihoods, [0, 1], a, [x * 2.0 for x in a])
    for which, a in (([2], A), ([0, 0], A), ([0], A[:1]), ([], []), ([1], A + A)):
        call(engine.with_likelihoods, which, a)
    call(engine.update_b, [b.copy() for b in B], [0, 0], q, q, 1.0, [9])
    call(_uee.construct_policies, [2, 3], [0, 0], 0, [5])
    call(_uee.construct_policies, [], None, 3, None)
    for text in ("", "[", "[[scenario]]\noperators = -1\n", "[sweep]\nx = []\n", "\x00" * 10):
        call(uee.run, text + "\n")
    for kw in ({"steps": 0}, {"operator": 10**12}, {"condition": ""}, {"cue_type": -1}, {"position": float("nan")}):
        call(uee.simulate, **kw)
    live = uee.LiveController()
    for line in ("{", "[]", '{"pupil": 1e999}', '{"t": -1}', "\u0000", '{"t": 1e300, "pupil": 1, "gte": 1, "ghlt": 1, "lat": 1, "task": 0}'):
        call(live.step_line, line)
    call(live.step, {"t": float("nan")})


def test_a_numpy_scalar_and_wrong_types_are_type_errors():
    with pytest.raises(TypeError):
        _uee.Engine("A", [[0]], [], [], [], [], [])
    with pytest.raises(TypeError):
        uee.LiveController(config=3)


def test_malformed_agents_never_panic():
    from pymdp.legacy import utils
    rng = np.random.default_rng(8)
    for _ in range(150):
        A = utils.random_A_matrix([2, 3], [3, 2])
        B = utils.random_B_matrix([3, 2], [2, 2])
        which = rng.integers(0, 3)
        if which == 0:
            A[int(rng.integers(0, 2))] = mutate(rng, A[0])
        elif which == 1:
            B[int(rng.integers(0, 2))] = mutate(rng, B[0])
        kw = {}
        if rng.random() < 0.3:
            kw["inference_algo"] = "MMP"
            kw["inference_horizon"] = int(rng.integers(0, 3))
        if rng.random() < 0.3:
            kw["policy_len"] = int(rng.integers(0, 3))
        if rng.random() < 0.2:
            kw["sophisticated"] = True
        try:
            agent = uee.Agent(A=A, B=B, **kw)
        except Exception:
            continue
        for obs in ([0, 0], [1, 2], [9, 9], [0]):
            call(agent.infer_states, obs)
            call(agent.infer_policies)
            call(agent.sample_action)
        call(agent.update_A, [0, 0])
        call(agent.update_D)
