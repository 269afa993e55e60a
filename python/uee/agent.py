"""`uee.Agent`: a drop-in for pymdp 1.0.4's legacy `Agent` (`pymdp.legacy.agent.Agent`).

The same constructor arguments and defaults, methods and attributes. pymdp's state machine (time,
the MMP window, histories, action selection, learning) is the engine's `StatefulAgent`, in Rust
(`uee._uee.StatefulAgent`); this class keeps only what must be Python:

- the model arrays (`A`, `B`, `C`, `D`, `E`, `pA`, `pB`, `pD`, `H`) and options as plain
  attributes: a script may change `agent.D[0]` or `agent.C[1]` after construction, as pymdp's
  demos do, and the change reaches the engine at the next call (the agent's state stays);
- the draws: near-ties and stochastic selection draw from NumPy's global stream exactly as pymdp
  draws them, so an environment seeded with `np.random.seed` sees the same sequence.

The state (`qs`, `q_pi`, `G`, `F`, `action`, `prev_actions`, `prev_obs`, `curr_timestep`,
`latest_belief`, `qs_hist`, `q_pi_hist`) is read from the engine. Where pymdp 1.0.4 itself fails
(see docs/pymdp.md) this raises a `ValueError` saying why.
"""
import copy

import numpy as np

from . import _uee

__all__ = ["Agent"]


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


def _model_arrays(x, what, min_dims):
    """`x` as pymdp takes it (an array, or an object array or list of them), each member checked
    to be a numeric array of at least `min_dims` axes, none of them empty; a ValueError names the
    member."""
    group = _to_obj_array(x, what)
    if len(group) == 0:
        raise ValueError(f"{what} is empty: give one array per {'modality' if what == 'A' else 'factor'}")
    for k, a in enumerate(group):
        name = f"{what}[{k}]" if len(group) > 1 or group.dtype == object else what
        try:
            arr = np.asarray(a, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be an array of numbers, got {type(a).__name__}") from None
        if arr.ndim < min_dims or 0 in arr.shape:
            raise ValueError(f"{name} must have at least {min_dims} axes, none of them empty; got shape {arr.shape}")
    return group


# The counts and numbers the constructor takes, and what each may be.
_COUNTS = {"policy_len": 1, "inference_horizon": 1, "si_horizon": 1, "ii_depth": 0}
_MOST = 1 << 20


def _check_scalars(**given):
    """Each count an integer from its least to 2^20, each number a real number (the engine checks
    ranges): a TypeError or ValueError naming the argument, before anything is built."""
    for name, value in given.items():
        if name in _COUNTS:
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
            if not _COUNTS[name] <= value <= _MOST:
                raise ValueError(f"{name} must be from {_COUNTS[name]} to {_MOST}, got {value}")
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise TypeError(f"{name} must be a number, got {type(value).__name__}")
            if isinstance(value, (int, np.integer)) and abs(value) > 1e300:
                raise ValueError(f"{name} must be a finite number, got {value:.3e}")


def _index_list(x, what, length, low, high):
    """A list of integers from `low` to `high` (of `length` entries, when given)."""
    try:
        items = list(x)
    except TypeError:
        raise TypeError(f"{what} must be a list of integers, got {type(x).__name__}") from None
    if length is not None and len(items) != length:
        raise ValueError(f"{what} needs {length} entries (one per factor), got {len(items)}")
    out = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not low <= v <= high:
            raise ValueError(f"{what} entries must be integers from {low} to {high}, got {v!r}")
        out.append(int(v))
    return out


def _floats(arrays):
    return [np.ascontiguousarray(a, dtype=float) for a in arrays]


def _members(group):
    """The arrays of a model attribute, as iterating it gives them."""
    if isinstance(group, np.ndarray) and group.dtype == object:
        return group.tolist()
    return list(group)


def _plain(x):
    """An option as a value that compares with `==` (a NumPy array as a list)."""
    return x.tolist() if isinstance(x, np.ndarray) else x


# The draws, from NumPy's global stream as pymdp takes them.

def _sample(p):
    """pymdp's `utils.sample`: one draw from numpy's global multinomial."""
    return int(np.flatnonzero(np.random.multinomial(1, p))[0])


def _choose(n):
    """pymdp's `select_highest` among `n` near-tied: `np.random.choice`."""
    return int(np.random.choice(n))


def _choose_fresh(n):
    """pymdp's `_select_highest_test`: a fresh, unseeded generator."""
    return int(np.random.default_rng().choice(n))


def _outcomes(observation):
    if isinstance(observation, (int, np.integer)):
        return [int(observation)]
    return [int(o) for o in observation]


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
        self.si_horizon = si_horizon
        self.si_policy_prune_threshold = si_policy_prune_threshold
        self.si_state_prune_threshold = si_state_prune_threshold
        self.si_prune_penalty = si_prune_penalty

        _check_scalars(policy_len=policy_len, inference_horizon=inference_horizon, si_horizon=si_horizon,
                       ii_depth=ii_depth, gamma=gamma, alpha=alpha, lr_pA=lr_pA, lr_pB=lr_pB, lr_pD=lr_pD,
                       si_policy_prune_threshold=si_policy_prune_threshold,
                       si_state_prune_threshold=si_state_prune_threshold, si_prune_penalty=si_prune_penalty,
                       ii_threshold=ii_threshold)
        if not isinstance(A, np.ndarray):
            raise TypeError("A matrix must be a numpy array")
        self.A = _model_arrays(A, "A", 2)
        self.num_obs = [a.shape[0] for a in self.A]
        self.num_modalities = len(self.num_obs)
        self.pA = pA
        if not isinstance(B, np.ndarray):
            raise TypeError("B matrix must be a numpy array")
        self.B = _model_arrays(B, "B", 3)
        self.num_states = [b.shape[0] for b in self.B]
        self.num_factors = len(self.num_states)
        self.pB = pB

        given_policies = None
        if policies is not None:
            given_policies = [np.asarray(p).astype(int).tolist() for p in policies]
            if any(v < 0 for p in given_policies for step in p for v in step):
                raise ValueError("policies entries must be non-negative actions")
        if num_controls is not None:
            num_controls = _index_list(num_controls, "num_controls", len(self.num_states), 1, _MOST)
        if control_fac_idx is not None:
            control_fac_idx = _index_list(control_fac_idx, "control_fac_idx", None, 0, self.num_factors - 1)
        # Every default is the engine's (uee_aif::defaults), as pymdp 1.0.4's constructor sets it.
        made = _uee.agent_defaults(
            self.num_obs, self.num_states, [b.shape[-1] for b in self.B], num_controls=num_controls,
            control_fac_idx=control_fac_idx, policies=given_policies, policy_len=policy_len,
            a_factor_list=None if A_factor_list is None else [list(map(int, d)) for d in A_factor_list],
            b_factor_list=None if B_factor_list is None else [list(map(int, d)) for d in B_factor_list],
            pd=None if pD is None or D is not None else [np.asarray(d, dtype=float).ravel().tolist() for d in pD],
            inference_algo=inference_algo, inference_horizon=inference_horizon, use_bma=bool(use_BMA),
            policy_sep_prior=bool(policy_sep_prior))
        self.num_controls = made.num_controls
        self.A_factor_list = A_factor_list if A_factor_list is not None else made.A_factor_list
        self.B_factor_list = B_factor_list if B_factor_list is not None else made.B_factor_list
        self.factorized = made.factorized
        self.mb_dict = {"A_factor_list": self.A_factor_list, "A_modality_list": made.A_modality_list}
        self.control_fac_idx = made.control_fac_idx
        self.policies = policies if policies is not None else [np.array(p, dtype=int) for p in made.policies]
        self.C = _to_obj_array(C, "C") if C is not None else _obj_array([np.array(c) for c in made.C])
        self.D = _to_obj_array(D, "D") if D is not None else _obj_array([np.array(d) for d in made.D])
        self.pD = pD
        self.E = E if E is not None else np.array(made.E)
        self.H = H
        self.ii_depth = ii_depth
        self.ii_threshold = ii_threshold
        self.edge_handling_params = {"use_BMA": made.use_BMA, "policy_sep_prior": made.policy_sep_prior}
        self.inference_algo = inference_algo if inference_algo is not None else "VANILLA"
        # As pymdp 1.0.4: the `inference_params` argument is not used; the attribute is.
        self.inference_params = made.inference_params
        self.inference_horizon = made.inference_horizon
        self.save_belief_hist = bool(save_belief_hist)
        self._core = _uee.StatefulAgent(**self._arguments())
        # As pymdp: given pA or pB, A or B are their expected values from the start.
        self._pull(A=self.pA is not None, B=self.pB is not None)

    # The engine's arguments, and pushing a script's edits to it.

    def _arguments(self):
        def learned(which):
            return None if isinstance(which, str) and which == "all" else [int(x) for x in which]

        def counts(group):
            return None if group is None else _floats(_members(group))

        p = self.inference_params
        mmp = None
        if self.inference_algo == "MMP":
            mmp = (int(self.inference_horizon), int(p.get("num_iter", 10)), bool(p.get("grad_descent", True)),
                   float(p.get("tau", 0.25)), bool(self.edge_handling_params["policy_sep_prior"]))
        si = None
        if self.sophisticated and self.inference_algo == "VANILLA":
            si = (int(self.si_horizon), float(self.si_policy_prune_threshold), float(self.si_state_prune_threshold),
                  float(self.si_prune_penalty))
        return dict(
            a=_floats(_members(self.A)), a_factor_list=[list(map(int, d)) for d in self.A_factor_list],
            b=_floats(_members(self.B)), b_factor_list=[list(map(int, d)) for d in self.B_factor_list],
            c=_floats(_members(self.C)), d=_floats(_members(self.D)),
            policies=[np.asarray(p).astype(int).tolist() for p in self.policies],
            e=np.asarray(self.E, dtype=float), gamma=float(self.gamma), use_utility=bool(self.use_utility),
            use_states_info_gain=bool(self.use_states_info_gain), use_param_info_gain=bool(self.use_param_info_gain),
            pa=counts(self.pA), pb=counts(self.pB), pd=counts(self.pD),
            num_iter=int(p.get("num_iter", 10)), df_tol=float(p.get("dF_tol", 0.001)),
            h=counts(self.H), ii_depth=int(self.ii_depth), ii_threshold=float(self.ii_threshold),
            lr_pa=float(self.lr_pA), lr_pb=float(self.lr_pB), lr_pd=float(self.lr_pD),
            modalities_to_learn=learned(self.modalities_to_learn), factors_to_learn=learned(self.factors_to_learn),
            sampling_mode=self.sampling_mode, action_selection=self.action_selection, alpha=float(self.alpha),
            mmp=mmp, sophisticated=si, save_belief_hist=self.save_belief_hist)

    def _options(self):
        return (self.gamma, self.alpha, self.action_selection, self.sampling_mode, self.use_utility,
                self.use_states_info_gain, self.use_param_info_gain, self.lr_pA, self.lr_pB, self.lr_pD,
                _plain(self.modalities_to_learn), _plain(self.factors_to_learn), self.inference_params,
                self.ii_depth, self.ii_threshold)

    def _changed(self):
        """Whether anything the engine is built from changed since the last push: the options
        (kept as a copy, so that a list or dict changed in place counts), or any array's bytes
        (compared whole in Rust, so that a script may change an array in place between calls)."""
        options = self._options()
        arrays = self._snapshot.changed(self.A, self.B, self.C, self.D, self.E, self.pA, self.pB, self.pD, self.H,
                                        self.policies)
        if options != self.__dict__.get("_synced_options"):
            self._synced_options = copy.deepcopy(options)
            return True
        return arrays

    def _engine(self):
        """The engine, given the arrays and options as they stand now (its state kept)."""
        if self._changed():
            self._core = _uee.StatefulAgent(**self._arguments(), state_from=self._core)
            self.__dict__.pop("_policies_snapshot", None)
        if "_policies_snapshot" not in self.__dict__:
            snapshot = _uee.Snapshot()
            snapshot.changed(self.policies)
            self._policies_snapshot = snapshot
        return self._core

    def _engine_for_actions(self):
        """The engine for `sample_action`, which reads of the model only the policies and the
        options: an edit of another array reaches the engine at the next call that reads it."""
        snapshot = self.__dict__.get("_policies_snapshot")
        if (snapshot is None or self._options() != self.__dict__.get("_synced_options")
                or snapshot.changed(self.policies)):
            self.__dict__.pop("_policies_snapshot", None)
            return self._engine()
        return self._core

    def _pull(self, A=False, B=False, D=False):
        """Takes the engine's A, B or D (learned or from counts) as the attributes."""
        if A:
            self.A = self._core.A
        if B:
            self.B = self._core.B
        if D:
            self.D = self._core.D
        self._snapshot = _uee.Snapshot()
        self._changed()

    # A copy (copy.deepcopy, pickle, multiprocessing) carries the arrays and the engine's state.

    def __getstate__(self):
        state = {k: v for k, v in self.__dict__.items()
                 if k not in ("_core", "_snapshot", "_synced_options", "_policies_snapshot")}
        state["_engine_state"] = self._engine().state()
        return state

    def __setstate__(self, state):
        engine_state = state.pop("_engine_state")
        self.__dict__.update(state)
        self._core = _uee.StatefulAgent(**self._arguments())
        self._core.set_state(engine_state)
        self._snapshot = _uee.Snapshot()
        self._changed()

    # The state, read from the engine (pymdp's attributes; missing until pymdp would set them).

    @property
    def qs(self):
        return self._core.qs

    @qs.setter
    def qs(self, value):
        self._engine().set_qs(_floats(_to_obj_array(value, "qs")))

    def _state(self, name):
        value = getattr(self._core, name)
        if value is None:
            raise AttributeError(f"'Agent' object has no attribute {name!r} (not set yet)")
        return value

    @property
    def q_pi(self):
        return self._state("q_pi")

    @q_pi.setter
    def q_pi(self, value):
        self._engine().set_q_pi(np.asarray(value, dtype=float).ravel().tolist())

    G = property(lambda self: self._state("G"))
    F = property(lambda self: self._state("F"))
    qs_hist = property(lambda self: self._state("qs_hist"))
    q_pi_hist = property(lambda self: self._state("q_pi_hist"))
    action = property(lambda self: self._core.action)
    prev_actions = property(lambda self: self._core.prev_actions)
    prev_obs = property(lambda self: self._core.prev_obs)
    curr_timestep = property(lambda self: self._core.curr_timestep)
    latest_belief = property(lambda self: self._state("latest_belief"))
    I = property(lambda self: self._engine().I)  # noqa: E741 (pymdp's name)

    # pymdp's Agent methods.

    def reset(self, init_qs=None):
        """Uniform beliefs (under MMP: the window's edge back to D), time 0; A and B from pA, pB."""
        self._engine().reset(None if init_qs is None else _floats(_to_obj_array(init_qs, "init_qs")))
        self._pull(A=self.pA is not None, B=self.pB is not None)
        return self.qs

    def step_time(self):
        """Advances time; under MMP, once the window is full, moves the belief about the step before it."""
        return self._engine().step_time()

    def set_latest_beliefs(self, last_belief=None):
        """Sets (and returns) `latest_belief`, the belief about the step before the MMP window."""
        if last_belief is not None:
            last_belief = [_floats(_to_obj_array(b, "last_belief")) for b in last_belief]
        return self._engine().set_latest_beliefs(last_belief)

    def get_future_qs(self):
        """Under MMP: each policy's beliefs about the current step and its `policy_len` future steps."""
        return self._engine().get_future_qs()

    def _observation(self, observation, distr_obs):
        if distr_obs:
            return _floats(_to_obj_array(observation, "observation"))
        return _outcomes(observation)

    def infer_states(self, observation, distr_obs=False):
        """The posterior over hidden states after `observation` (an outcome per modality, or with
        `distr_obs=True` a distribution per modality); under MMP over the window, per policy."""
        return self._engine().infer_states(self._observation(observation, distr_obs), bool(distr_obs))

    def _infer_states_test(self, observation, distr_obs=False):
        """`infer_states` that under MMP also returns `(qs, xn, vn)`: every iteration's beliefs and
        prediction errors, per policy (what pymdp compares with SPM's spm_MDP_VB_X)."""
        return self._engine().infer_states_test(self._observation(observation, distr_obs), bool(distr_obs))

    def infer_policies(self):
        """`(q_pi, G)`: the posterior over policies and their negative expected free energies."""
        return self._engine().infer_policies()

    def sample_action(self):
        """As pymdp: from the action marginals or the most probable policy, deterministic or stochastic."""
        return self._engine_for_actions().sample_action(_sample, _choose)

    def _sample_action_test(self):
        """`sample_action` that also returns what the action was chosen from (pymdp's test
        version: its near-ties drawn from a fresh generator)."""
        return self._engine().sample_action(_sample, _choose_fresh, True)

    def update_A(self, obs):
        """Learns pA from `obs` and the current beliefs; A becomes pA normalized. Returns pA."""
        distributional = isinstance(obs, np.ndarray) and obs.dtype == object
        self.pA = self._engine().update_a(self._observation(obs, distributional), distributional)
        self._pull(A=True)
        return self.pA

    def update_B(self, qs_prev):
        """Learns pB from the move `qs_prev` -> current beliefs under the last action. Returns pB."""
        self.pB = self._engine().update_b(_floats(_to_obj_array(qs_prev, "qs_prev")))
        self._pull(B=True)
        return self.pB

    def update_D(self, qs_t0=None):
        """Learns pD from `qs_t0` (default: the first posterior, or under MMP the edge belief). Returns pD."""
        q = None if qs_t0 is None else _floats(_to_obj_array(qs_t0, "qs_t0"))
        self.pD = self._engine().update_d(q)
        self._pull(D=True)
        return self.pD
