"""`uee.Agent`: a drop-in for pymdp 1.0.4's legacy `Agent` (`pymdp.legacy.agent.Agent`).

The same constructor arguments and defaults, methods and attributes; the arithmetic runs in the
Rust engine (`uee._uee.Engine`), the bookkeeping here follows pymdp's Agent step for step, and
draws (near-ties, stochastic selection) come from NumPy's global stream exactly as pymdp draws
them, so an environment seeded with `np.random.seed` sees the same sequence.

The model arrays stay plain NumPy attributes: a script may change `agent.D[0]` or `agent.C[1]`
after construction, as pymdp's demos do; the engine is rebuilt when an array has changed.

Where pymdp 1.0.4 itself fails (see docs/pymdp.md), this raises a `ValueError` saying why, or, for
`inference_horizon = 1` under MMP, takes the intended window.
"""
import copy

import numpy as np

from . import _uee

__all__ = ["Agent"]

_EPS = 1e-16


def _obj_array(items):
    out = np.empty(len(items), dtype=object)
    for i, x in enumerate(items):
        out[i] = x
    return out


def _to_obj_array(x, what):
    if isinstance(x, np.ndarray) and x.dtype == object:
        return x
    if isinstance(x, np.ndarray):
        return _obj_array([x])
    if isinstance(x, (list, tuple)):
        return _obj_array([np.asarray(v, dtype=float) for v in x])
    raise TypeError(f"{what} must be a numpy array (or an object array of them), got {type(x).__name__}")


def _norm(arrays):
    return _obj_array([a / a.sum(axis=0) for a in arrays])


def _floats(arrays):
    return [np.ascontiguousarray(a, dtype=float) for a in arrays]


def _softmax(x):
    e = np.exp(x - x.max())
    return e / e.sum()


def _sample(p):
    """pymdp's `utils.sample`: one draw from numpy's global multinomial."""
    p = p.squeeze() if len(p) > 1 else p
    return int(np.where(np.random.multinomial(1, p) == 1)[0][0])


def _select_highest(values):
    """pymdp's `select_highest`: the maximum; near-ties (1e-8) drawn from numpy's global stream.
    The values as Python floats (the same doubles and arithmetic, without NumPy's per-call cost);
    a NaN makes the maximum NaN, as `np.amax`, so that nothing is selected, as in pymdp."""
    values = np.asarray(values, dtype=float).ravel().tolist()
    best = float("nan") if any(v != v for v in values) else max(values)
    same = [i for i, v in enumerate(values) if abs(v - best) <= 1e-8]
    if len(same) > 1:
        return int(same[np.random.choice(len(same))])
    return int(same[0])


def _members(group):
    """The arrays of a model attribute, as iterating it gives them: an object array's elements, a
    numeric array's rows, a list's items."""
    if isinstance(group, np.ndarray) and group.dtype == object:
        return group.tolist()
    return list(group)


class Agent:
    """pymdp's legacy `Agent`, on uee's engine. Arguments as `pymdp.legacy.agent.Agent`."""

    def __init__(self, A, B, C=None, D=None, E=None, H=None, pA=None, pB=None, pD=None, num_controls=None,
                 policy_len=1, inference_horizon=1, control_fac_idx=None, policies=None, gamma=16.0, alpha=16.0,
                 use_utility=True, use_states_info_gain=True, use_param_info_gain=False,
                 action_selection="deterministic", sampling_mode="marginal", inference_algo="VANILLA",
                 inference_params=None, modalities_to_learn="all", lr_pA=1.0, factors_to_learn="all", lr_pB=1.0,
                 lr_pD=1.0, use_BMA=True, policy_sep_prior=False, save_belief_hist=False, A_factor_list=None,
                 B_factor_list=None, sophisticated=False, si_horizon=3, si_policy_prune_threshold=1 / 16,
                 si_state_prune_threshold=1 / 16, si_prune_penalty=512, ii_depth=10, ii_threshold=1 / 16):
        if action_selection not in ("deterministic", "stochastic"):
            raise ValueError(f"action_selection must be 'deterministic' or 'stochastic', got {action_selection!r}")
        if sampling_mode not in ("marginal", "full"):
            raise ValueError(f"sampling_mode must be 'marginal' or 'full', got {sampling_mode!r}")
        self.policy_len = policy_len
        self.gamma = gamma
        self.alpha = alpha
        self.action_selection = action_selection
        self.sampling_mode = sampling_mode
        self.use_utility = use_utility
        self.use_states_info_gain = use_states_info_gain
        self.use_param_info_gain = use_param_info_gain
        self.modalities_to_learn = modalities_to_learn
        self.lr_pA = lr_pA
        self.factors_to_learn = factors_to_learn
        self.lr_pB = lr_pB
        self.lr_pD = lr_pD
        self.sophisticated = sophisticated
        if sophisticated and policy_len != 1:
            raise ValueError("sophisticated inference works with policy_len = 1 only")
        self.si_horizon = si_horizon
        self.si_policy_prune_threshold = si_policy_prune_threshold
        self.si_state_prune_threshold = si_state_prune_threshold
        self.si_prune_penalty = si_prune_penalty

        if not isinstance(A, np.ndarray):
            raise TypeError("A matrix must be a numpy array")
        self.A = _to_obj_array(A, "A")
        self.num_obs = [a.shape[0] for a in self.A]
        self.num_modalities = len(self.num_obs)
        self.pA = pA
        if not isinstance(B, np.ndarray):
            raise TypeError("B matrix must be a numpy array")
        self.B = _to_obj_array(B, "B")
        self.num_states = [b.shape[0] for b in self.B]
        self.num_factors = len(self.num_states)
        self.pB = pB

        if num_controls is None:
            if policies is None:
                num_controls = [b.shape[-1] for b in self.B]
            else:
                num_controls = list(np.max(np.vstack(policies), axis=0).astype(int) + 1)
        self.num_controls = [int(c) for c in num_controls]

        self.A_factor_list = A_factor_list if A_factor_list is not None else [list(range(self.num_factors))] * self.num_modalities
        self.B_factor_list = B_factor_list if B_factor_list is not None else [[f] for f in range(self.num_factors)]
        self.factorized = A_factor_list is not None or B_factor_list is not None
        self.mb_dict = {
            "A_factor_list": self.A_factor_list,
            "A_modality_list": [[m for m in range(self.num_modalities) if f in self.A_factor_list[m]] for f in range(self.num_factors)],
        }
        if control_fac_idx is None:
            control_fac_idx = [f for f in range(self.num_factors) if self.num_controls[f] > 1]
        self.control_fac_idx = control_fac_idx
        if policies is None:
            policies = [np.array(p, dtype=int) for p in _uee.construct_policies(self.num_states, self.num_controls, policy_len, control_fac_idx)]
        self.policies = policies

        self.C = _to_obj_array(C, "C") if C is not None else _obj_array([np.zeros(n) for n in self.num_obs])
        if D is not None:
            self.D = _to_obj_array(D, "D")
        elif pD is not None:
            self.D = _norm(pD)
        else:
            self.D = _obj_array([np.ones(n) / n for n in self.num_states])
        self.pD = pD
        self.E = E if E is not None else np.ones(len(self.policies)) / len(self.policies)
        self.H = H
        self.ii_depth = ii_depth
        self.ii_threshold = ii_threshold
        self.edge_handling_params = {"use_BMA": use_BMA, "policy_sep_prior": policy_sep_prior}
        if policy_sep_prior and use_BMA:
            self.edge_handling_params["use_BMA"] = False
        if inference_algo is None:
            inference_algo = "VANILLA"
        if inference_algo not in ("VANILLA", "MMP"):
            raise ValueError(f"inference_algo must be 'VANILLA' or 'MMP', got {inference_algo!r}")
        self.inference_algo = inference_algo
        # As pymdp 1.0.4: the `inference_params` argument is not used; the attribute is.
        if inference_algo == "VANILLA":
            self.inference_params = {"num_iter": 10, "dF": 1.0, "dF_tol": 0.001, "compute_vfe": True}
            self.inference_horizon = 1
        else:
            self.inference_params = {"num_iter": 10, "grad_descent": True, "tau": 0.25}
            self.inference_horizon = inference_horizon
            if not (use_BMA or policy_sep_prior):
                raise ValueError("MMP needs use_BMA or policy_sep_prior (pymdp 1.0.4 fails with neither)")
        if save_belief_hist:
            self.qs_hist = []
            self.q_pi_hist = []
        self._engine_key = None
        self._engine_cache = None
        self.prev_obs = []
        self.reset()
        self.action = None
        self.prev_actions = None

    # A copy (copy.deepcopy, pickle, multiprocessing) carries the Agent's arrays, not its engine:
    # the copy builds its own from the same arrays at its first call.

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_engine_cache"] = None
        state["_engine_key"] = None
        return state

    # The engine, rebuilt when a model array or option has changed.

    def _key(self):
        """Everything the engine is built from, as bytes (compared whole, so that a script may
        change an array in place between calls)."""
        groups = [self.A, self.B, self.C, self.D, [self.E]]
        if self.use_param_info_gain:
            groups += [self.pA if self.pA is not None else [], self.pB if self.pB is not None else []]
        if self.H is not None:
            groups.append(self.H)
        groups = [_members(g) for g in groups]
        # Each array with its dtype and shape (its bytes are C order whatever its strides); what is
        # not an array is read as the engine reads it.
        arrays = [a if type(a) is np.ndarray else np.asarray(a, dtype=float) for g in groups for a in g]
        arrays += [p if type(p) is np.ndarray else np.asarray(p) for p in self.policies]
        scalars = (self.gamma, self.use_utility, self.use_states_info_gain, self.use_param_info_gain,
                   self.inference_params.get("num_iter", 10), self.inference_params.get("dF_tol", 0.001),
                   self.ii_depth, self.ii_threshold, tuple(len(g) for g in groups))
        return scalars, [(a.shape, a.dtype) for a in arrays], [a.tobytes() for a in arrays]

    def _engine(self):
        key = self._key()
        if key != self._engine_key:
            novelty = self.use_param_info_gain
            self._engine_cache = _uee.Engine(
                _floats(self.A), [list(map(int, d)) for d in self.A_factor_list], _floats(self.B),
                [list(map(int, d)) for d in self.B_factor_list], _floats(self.C), _floats(self.D),
                [np.asarray(p).astype(int).tolist() for p in self.policies],
                e=np.asarray(self.E, dtype=float), gamma=float(self.gamma), use_utility=bool(self.use_utility),
                use_states_info_gain=bool(self.use_states_info_gain), use_param_info_gain=bool(novelty),
                pa=_floats(self.pA) if (novelty and self.pA is not None) else None,
                pb=_floats(self.pB) if (novelty and self.pB is not None) else None,
                num_iter=int(self.inference_params.get("num_iter", 10)),
                df_tol=float(self.inference_params.get("dF_tol", 0.001)),
                h=_floats(self.H) if self.H is not None else None, ii_depth=int(self.ii_depth),
                ii_threshold=float(self.ii_threshold))
            self._engine_key = key
            reach = self._engine_cache.inductive_reach()
            self.I = None if reach is None else _obj_array([np.array(r) for r in reach])
        return self._engine_cache

    # pymdp's Agent methods.

    def reset(self, init_qs=None):
        """Uniform beliefs (under MMP: the window's edge back to D) and time 0; A and B from pA, pB."""
        self.curr_timestep = 0
        if init_qs is not None:
            self.qs = init_qs
        elif self.inference_algo == "VANILLA":
            self.qs = _obj_array([np.ones(n) / n for n in self.num_states])
        else:
            self.qs = _obj_array([_obj_array([_obj_array([np.ones(n) / n for n in self.num_states])]) for _ in self.policies])
            if self.edge_handling_params["policy_sep_prior"]:
                self.set_latest_beliefs(last_belief=_obj_array([copy.deepcopy(self.D) for _ in self.policies]))
            else:
                self.set_latest_beliefs(last_belief=self.D)
        if self.pA is not None:
            self.A = _norm(self.pA)
        if self.pB is not None:
            self.B = _norm(self.pB)
        return self.qs

    def step_time(self):
        """Advances time; under MMP, once the window is full, moves the belief about the step before it."""
        if self.prev_actions is None:
            self.prev_actions = [self.action]
        else:
            self.prev_actions.append(self.action)
        self.curr_timestep += 1
        if self.inference_algo == "MMP" and (self.curr_timestep - self.inference_horizon) >= 0:
            self.set_latest_beliefs()
        return self.curr_timestep

    def set_latest_beliefs(self, last_belief=None):
        """Sets (and returns) `latest_belief`, the belief about the step before the MMP window."""
        if last_belief is None:
            last_belief = _obj_array([copy.deepcopy(self.qs[p][0]) for p in range(len(self.policies))])
        begin = self.curr_timestep - self.inference_horizon
        if self.edge_handling_params["use_BMA"] and begin >= 0:
            # The current q_pi, as pymdp without save_belief_hist (with it, pymdp 1.0.4 raises).
            self.latest_belief = _obj_array([sum(last_belief[p][f] * w for p, w in enumerate(self.q_pi))
                                             for f in range(self.num_factors)])
        else:
            self.latest_belief = last_belief
        return self.latest_belief

    def get_future_qs(self):
        """Under MMP: each policy's beliefs about the current step and its `policy_len` future steps."""
        return _obj_array([self.qs[p][-(self.policy_len + 1):] for p in range(len(self.qs))])

    def infer_states(self, observation, distr_obs=False):
        """The posterior over hidden states after `observation` (an outcome per modality, or with
        `distr_obs=True` a distribution per modality); under MMP over the window, per policy."""
        engine = self._engine()
        if distr_obs:
            obs = _floats(_to_obj_array(observation, "observation"))
        elif isinstance(observation, (int, np.integer)):
            obs = [int(observation)]
        else:
            obs = [int(o) for o in observation]
        if self.inference_algo == "VANILLA":
            if self.action is not None:
                prior = engine.predict(_floats(self.qs), [int(a) for a in self.action])
            else:
                prior = _floats(self.D)
            if distr_obs:
                qs = engine.infer_states_distributional(obs, prior)
            else:
                qs = engine.infer_states(obs, prior)
            qs = _obj_array(qs)
        else:
            self.prev_obs.append(obs)
            h = self.inference_horizon
            window = self.prev_obs[-h:]
            actions = [] if self.prev_actions is None else self.prev_actions[len(self.prev_actions) - (len(window) - 1):]
            per_policy = bool(self.edge_handling_params["policy_sep_prior"])
            if per_policy:
                prior = [_floats(b) for b in self.latest_belief]
            else:
                prior = [_floats(self.latest_belief)]
            p = self.inference_params
            nested, F = engine.infer_states_mmp(window, bool(distr_obs), [[int(a) for a in act] for act in actions],
                                                prior, per_policy, int(p.get("num_iter", 10)),
                                                bool(p.get("grad_descent", True)), float(p.get("tau", 0.25)))
            qs = _obj_array([_obj_array([_obj_array(q) for q in seq]) for seq in nested])
            self.F = F
        if hasattr(self, "qs_hist"):
            self.qs_hist.append(qs)
        self.qs = qs
        return qs

    def infer_policies(self):
        """`(q_pi, G)`: the posterior over policies and their negative expected free energies."""
        engine = self._engine()
        if self.inference_algo == "VANILLA":
            if self.sophisticated:
                q_pi, G = engine.infer_policies_sophisticated(
                    _floats(self.qs), int(self.si_horizon), float(self.si_policy_prune_threshold),
                    float(self.si_state_prune_threshold), float(self.si_prune_penalty))
            else:
                q_pi, G = engine.infer_policies(_floats(self.qs))
        else:
            nested = [[_floats(q) for q in seq] for seq in self.qs]
            q_pi, G = engine.infer_policies_mmp(nested, self.F)
        if hasattr(self, "q_pi_hist"):
            self.q_pi_hist.append(q_pi)
            if len(self.q_pi_hist) > self.inference_horizon:
                self.q_pi_hist = self.q_pi_hist[-(self.inference_horizon - 1):]
        self.q_pi = q_pi
        self.G = G
        return q_pi, G

    def _marginals(self):
        # Each factor's first actions over the policies, q_pi added in the policies' order (as
        # `np.bincount` adds its weights) from 0: pymdp's loop, in one call per factor.
        first = np.array([np.asarray(policy)[0, :] for policy in self.policies]).astype(int)
        q_pi = np.asarray(self.q_pi, dtype=float)
        marginals = [np.bincount(first[:, f], weights=q_pi, minlength=n) for f, n in enumerate(self.num_controls)]
        return [m / m.sum() for m in marginals]

    def sample_action(self):
        """As pymdp: from the action marginals or the most probable policy, deterministic or stochastic."""
        action = np.zeros(len(self.num_controls))
        if self.sampling_mode == "marginal":
            for f, m in enumerate(self._marginals()):
                if self.action_selection == "deterministic":
                    action[f] = _select_highest(m)
                else:
                    action[f] = _sample(_softmax(np.log(m + _EPS) * self.alpha))
        else:
            if self.action_selection == "deterministic":
                k = _select_highest(self.q_pi)
            else:
                k = _sample(_softmax(np.log(self.q_pi + _EPS) * self.alpha))
            action[:] = np.asarray(self.policies[k])[0, :]
        self.action = action
        self.step_time()
        return action

    def _learned(self, which, n):
        return list(range(n)) if which == "all" else [int(x) for x in which]

    def update_A(self, obs):
        """Learns pA from `obs` and the current beliefs; A becomes pA normalized. Returns pA."""
        if self.inference_algo == "MMP":
            raise ValueError("update_A is not available under MMP (pymdp 1.0.4 fails there too)")
        if self.pA is None:
            raise ValueError("update_A needs pA")
        engine = self._engine()
        modalities = None if self.modalities_to_learn == "all" else self._learned(self.modalities_to_learn, self.num_modalities)
        if isinstance(obs, np.ndarray) and obs.dtype == object:
            # A distribution over each modality's outcomes (as after infer_states(obs, distr_obs=True)).
            flat = engine.update_a_distributional(_floats(self.pA), _floats(obs), _floats(self.qs), float(self.lr_pA),
                                                  modalities)
        else:
            obs = [int(obs)] if isinstance(obs, (int, np.integer)) else [int(o) for o in obs]
            flat = engine.update_a(_floats(self.pA), obs, _floats(self.qs), float(self.lr_pA), modalities)
        qA = _obj_array([v.reshape(self.pA[m].shape) for m, v in enumerate(flat)])
        A = _norm(qA)
        # The engine an engine built again from the new A (and pA) would be, made from this one:
        # only A (every modality's, as pymdp replaces all of it) and the counts changed.
        novelty = self.use_param_info_gain
        updated = engine.with_likelihoods(list(range(self.num_modalities)), _floats(A),
                                          _floats(qA) if novelty else None)
        self.pA, self.A = qA, A
        self._engine_cache, self._engine_key = updated, self._key()
        return qA

    def update_B(self, qs_prev):
        """Learns pB from the move `qs_prev` -> current beliefs under the last action. Returns pB."""
        if self.inference_algo == "MMP":
            raise ValueError("update_B is not available under MMP (pymdp 1.0.4 fails there too)")
        if self.pB is None:
            raise ValueError("update_B needs pB")
        if self.action is None:
            raise ValueError("update_B needs an action (call sample_action first)")
        engine = self._engine()
        factors = None if self.factors_to_learn == "all" else self._learned(self.factors_to_learn, self.num_factors)
        flat = engine.update_b(_floats(self.pB), [int(a) for a in self.action], _floats(self.qs), _floats(qs_prev),
                               float(self.lr_pB), factors)
        qB = _obj_array([v.reshape(self.pB[f].shape) for f, v in enumerate(flat)])
        self.pB = qB
        self.B = _norm(qB)
        return qB

    def update_D(self, qs_t0=None):
        """Learns pD from `qs_t0` (default: the first posterior, or under MMP the edge belief). Returns pD."""
        if self.pD is None:
            raise ValueError("update_D needs pD")
        if self.inference_algo == "VANILLA":
            if qs_t0 is None:
                if not getattr(self, "qs_hist", None):
                    raise ValueError("qs_t0 must be passed to update_D, or save_belief_hist set to True")
                qs_t0 = self.qs_hist[0]
        elif self.edge_handling_params["use_BMA"]:
            qs_t0 = self.latest_belief
        else:
            qs_t0 = _obj_array([sum(self.latest_belief[p][f] * w for p, w in enumerate(self.q_pi))
                                for f in range(self.num_factors)])
        factors = self._learned(self.factors_to_learn, self.num_factors)
        qD = copy.deepcopy(self.pD)
        for f in factors:
            known = self.pD[f] > 0
            qD[f][known] += self.lr_pD * qs_t0[f][known]
        self.pD = qD
        self.D = _norm(qD)
        return qD
