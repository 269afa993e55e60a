"""`uee.BatchedAgent`: N agents of one model shape in one call, after pymdp 1.0's current (JAX)
`pymdp.agent.Agent`; `uee.BatchEnv` and `uee.rollout`, after its `PymdpEnv` and `envs.rollout`.

The same constructor arguments and batch rules (every array may take a leading batch axis; one
without it, or with a batch axis of 1, is shared by every agent and held once), the same methods
(`infer_states(observations, empirical_prior)`, `infer_policies(qs)`, `sample_action(q_pi,
rng_key)`, `update_empirical_prior(action, qs)`, `infer_parameters(...)` for A and B) returning
beliefs rather than storing them, and the numbers of pymdp's JAX Agent run in float64, computed by
uee's engine across cores. Differences, and what is not covered: docs/pymdp.md.
"""
import numpy as np

from . import _uee

__all__ = ["BatchEnv", "BatchedAgent", "rollout"]

# pymdp arguments with no counterpart here, and the value that means "not used".
_NOT_COVERED = {"H": None, "I": None, "B_action_dependencies": None, "use_param_info_gain": False,
                "use_inductive": False, "preprocess_fn": None, "inference_horizon": None,
                "learning_mode": "online"}
# The most agents a batch may hold (its beliefs alone take 8 bytes per state per agent).
_MOST_AGENTS = 1 << 24
_IGNORED = ("inductive_depth", "inductive_threshold", "inductive_epsilon", "learn_C", "learn_D", "learn_E")


def _arrays(x, what):
    if isinstance(x, np.ndarray) and x.dtype != object:
        x = [x]
    try:
        return [np.asarray(v, dtype=float) for v in x]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a list of numeric arrays") from None


def _split(x, base_ndim, batch, what, base_shape=None):
    """`x` without its batch axis and whether it has one per agent: an array of `base_ndim` axes
    is shared; one more axis is the batch (of `batch` agents, or 1: shared)."""
    x = np.asarray(x, dtype=float)
    if x.ndim == base_ndim + 1:
        if x.shape[0] == 1:
            x = x[0]
        elif x.shape[0] == batch:
            return np.ascontiguousarray(x), True
        else:
            raise ValueError(f"{what} has shape {x.shape}: its batch axis has {x.shape[0]} agents; batch_size is {batch}")
    elif x.ndim != base_ndim:
        raise ValueError(f"{what} has shape {x.shape}; it needs {base_ndim} axes, or {base_ndim + 1} with a batch axis first")
    if base_shape is not None and tuple(x.shape) != tuple(base_shape):
        raise ValueError(f"{what} has shape {x.shape}; the model needs {tuple(base_shape)}")
    return np.ascontiguousarray(x), False


def _base(given):
    arr, per_agent = given
    return arr.shape[1:] if per_agent else arr.shape


def _batch_form(x, base_ndim):
    return np.ndim(x) == base_ndim + 1


def _uniforms(rng, shape, what="rng_key"):
    if isinstance(rng, np.random.Generator):
        return rng.random(shape)
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        return np.random.default_rng(int(rng)).random(shape)
    raise ValueError(f"{what} must be a numpy.random.Generator or an integer seed for stochastic selection "
                     f"(JAX keys are not taken: uee draws with NumPy's streams), got {type(rng).__name__}")


class BatchedAgent:
    """`batch_size` active-inference agents of one model shape; see the module's doc."""

    def __init__(self, A, B, C=None, D=None, E=None, pA=None, pB=None, A_dependencies=None, B_dependencies=None,
                 num_controls=None, control_fac_idx=None, policy_len=1, policies=None, gamma=1.0, alpha=1.0,
                 use_utility=True, use_states_info_gain=True, categorical_obs=False,
                 action_selection="deterministic", sampling_mode="full", inference_algo="fpi", num_iter=16,
                 batch_size=1, learn_A=False, learn_B=False, **others):
        for name, value in others.items():
            if name in _NOT_COVERED:
                if value is not _NOT_COVERED[name] and value != _NOT_COVERED[name]:
                    raise ValueError(f"{name}={value!r} is not covered by uee.BatchedAgent (docs/pymdp.md)")
            elif name not in _IGNORED:
                raise TypeError(f"BatchedAgent() got an unexpected keyword argument {name!r}")
        if str(inference_algo).lower() != "fpi":
            raise ValueError(f"inference_algo must be 'fpi' (the others are not covered), got {inference_algo!r}")
        for name, value, least, most in (("batch_size", batch_size, 1, _MOST_AGENTS), ("num_iter", num_iter, 0, 1 << 20),
                                         ("policy_len", policy_len, 1, 1 << 10)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not least <= value <= most:
                raise ValueError(f"{name} must be an integer from {least} to {most}, got {value!r}")
        if learn_A and pA is None:
            raise ValueError("pA is required for A learning (learn_A=True)")
        if learn_B and pB is None:
            raise ValueError("pB is required for B learning (learn_B=True)")
        n = int(batch_size)
        A, B = _arrays(A, "A"), _arrays(B, "B")
        nm, nf = len(A), len(B)
        a_deps = [list(map(int, d)) for d in A_dependencies] if A_dependencies is not None else [list(range(nf))] * nm
        b_deps = [list(map(int, d)) for d in B_dependencies] if B_dependencies is not None else [[f] for f in range(nf)]
        if len(a_deps) != nm or len(b_deps) != nf:
            raise ValueError(f"A_dependencies needs {nm} lists (one per modality) and B_dependencies {nf} (one per factor)")
        num_states = []
        for f, deps in enumerate(b_deps):
            if f not in deps:
                raise ValueError(f"B_dependencies[{f}] must include factor {f} itself")
            num_states.append(int(B[f].shape[-(len(deps) + 1 - deps.index(f))]))
        a = [_split(A[m], 1 + len(a_deps[m]), n, f"A[{m}]") for m in range(nm)]
        b = [_split(B[f], 2 + len(b_deps[f]), n, f"B[{f}]") for f in range(nf)]
        num_obs = [int(_base(x)[0]) for x in a]
        num_controls = [int(_base(x)[-1]) for x in b]
        for m in range(nm):
            want = tuple([num_obs[m]] + [num_states[g] for g in a_deps[m] if g < nf])
            if len(want) != 1 + len(a_deps[m]) or tuple(_base(a[m])) != want:
                raise ValueError(f"A[{m}] has shape {A[m].shape}; A_dependencies[{m}] = {a_deps[m]} needs {want} (after any batch axis)")
        for f in range(nf):
            want = tuple([num_states[f]] + [num_states[g] for g in b_deps[f]] + [num_controls[f]])
            if tuple(_base(b[f])) != want:
                raise ValueError(f"B[{f}] has shape {B[f].shape}; B_dependencies[{f}] = {b_deps[f]} needs {want} (after any batch axis)")
        c = self._preferences(C, A, a_deps, num_obs, n)
        d = self._initial(D, B, b_deps, num_states, n)
        if policies is None:
            if control_fac_idx is None:
                control_fac_idx = [f for f in range(nf) if num_controls[f] > 1]
            policies = _uee.construct_policies(num_states, num_controls, int(policy_len), list(control_fac_idx))
        try:
            policies = np.asarray(policies, dtype=np.int64)
        except (TypeError, ValueError):
            raise ValueError("policies must be integers of shape (num_policies, policy_len, num_factors)") from None
        if policies.ndim != 3 or policies.shape[-1] != nf:
            raise ValueError(f"policies must have shape (num_policies, policy_len, {nf}), got {policies.shape}")
        num_policies = policies.shape[0]
        e = (np.full(num_policies, 1.0 / num_policies), False) if E is None else _split(E, 1, n, "E", None)
        pa = None if pA is None else [None if p is None else _split(p, 1 + len(a_deps[m]), n, f"pA[{m}]", _base(a[m]))
                                      for m, p in enumerate(pA)]
        pb = None if pB is None else [_split(p, 2 + len(b_deps[f]), n, f"pB[{f}]", _base(b[f])) for f, p in enumerate(pB)]
        self._native = _uee.BatchAgent(
            n, num_obs, num_states, num_controls, a_deps, b_deps, policies.tolist(), a, b, c, d, e,
            _split(gamma, 0, n, "gamma"), _split(alpha, 0, n, "alpha"), pa=pa, pb=pb, num_iter=int(num_iter),
            use_utility=bool(use_utility), use_states_info_gain=bool(use_states_info_gain),
            action_selection=action_selection, sampling_mode=sampling_mode)
        self.batch_size, self.num_obs, self.num_states, self.num_controls = n, num_obs, num_states, num_controls
        self.num_modalities, self.num_factors = nm, nf
        self.A_dependencies, self.B_dependencies = a_deps, b_deps
        self.policies, self.policy_len = policies, int(policies.shape[1])
        self.num_iter, self.categorical_obs = int(num_iter), bool(categorical_obs)
        self.action_selection, self.sampling_mode, self.inference_algo = action_selection, sampling_mode, "fpi"
        self.use_utility, self.use_states_info_gain = bool(use_utility), bool(use_states_info_gain)
        self.learn_A, self.learn_B = bool(learn_A), bool(learn_B)
        self._shapes = {"A": [_base(x) for x in a], "B": [_base(x) for x in b], "C": [_base(x) for x in c],
                        "D": [(s,) for s in num_states]}

    @staticmethod
    def _preferences(C, A, a_deps, num_obs, n):
        if C is None:
            return [(np.full(no, 1.0 / no), False) for no in num_obs]
        C = _arrays(C, "C")
        if len(C) != len(A):
            raise ValueError(f"C has {len(C)} arrays; A has {len(A)} modalities")
        out = []
        for m, c in enumerate(C):
            if _batch_form(A[m], 1 + len(a_deps[m])):
                # pymdp's rule: a batched A takes a batched C.
                base = c.ndim - 1
            else:
                base = c.ndim if c.ndim <= 2 else 2
            if base not in (1, 2):
                raise ValueError(f"C[{m}] has shape {c.shape}; it needs (num_obs,) or (steps, num_obs), after any batch axis")
            out.append(_split(c, base, n, f"C[{m}]"))
            if _base(out[-1])[-1] != num_obs[m]:
                raise ValueError(f"C[{m}] has shape {c.shape}; modality {m} has {num_obs[m]} outcomes")
        return out

    @staticmethod
    def _initial(D, B, b_deps, num_states, n):
        if D is None:
            return [(np.full(s, 1.0 / s), False) for s in num_states]
        D = _arrays(D, "D")
        if len(D) != len(B):
            raise ValueError(f"D has {len(D)} arrays; B has {len(B)} factors")
        return [_split(d, 1, n, f"D[{f}]", (num_states[f],)) for f, d in enumerate(D)]

    def _parameter(self, name):
        values = self._native.parameter(name)
        if values is None:
            return None
        n = self.batch_size
        if name in ("E", "gamma", "alpha"):
            return values.reshape(n, -1) if name == "E" else values
        shapes = self._shapes["A" if name == "pA" else "B" if name == "pB" else name]
        return [None if v is None else v.reshape((n,) + tuple(s)) for v, s in zip(values, shapes)]

    A = property(lambda self: self._parameter("A"), doc="A of every agent, each with the batch axis first")
    B = property(lambda self: self._parameter("B"))
    C = property(lambda self: self._parameter("C"))
    D = property(lambda self: self._parameter("D"))
    E = property(lambda self: self._parameter("E"))
    pA = property(lambda self: self._parameter("pA"))
    pB = property(lambda self: self._parameter("pB"))
    gamma = property(lambda self: self._parameter("gamma"))
    alpha = property(lambda self: self._parameter("alpha"))
    nbytes = property(lambda self: self._native.nbytes, doc="bytes the parameters and derived tables hold")

    def _observations(self, observations, categorical):
        """The current step of each modality, `(batch,)` indices or `(batch, num_obs)`."""
        if isinstance(observations, np.ndarray) and observations.dtype != object:
            observations = [observations[..., m] for m in range(observations.shape[-1])] if not categorical else [observations]
        out = []
        for m, o in enumerate(observations):
            o = np.asarray(o)
            last = 2 if categorical else 1
            if o.ndim == last + 1:
                o = o[:, -1]
            if o.ndim != last:
                raise ValueError(f"observations[{m}] has shape {o.shape}; it needs (batch_size{', num_obs' if categorical else ''}), "
                                 "or a time axis second")
            if categorical:
                out.append(np.ascontiguousarray(o, dtype=float))
            else:
                if not np.issubdtype(o.dtype, np.integer):
                    if not np.all(np.mod(o, 1) == 0):
                        raise ValueError(f"observations[{m}] must hold outcome indices (integers)")
                out.append(np.ascontiguousarray(o, dtype=np.int64))
        return out

    def _latest(self, qs, what):
        out = []
        for f, q in enumerate(qs):
            q = np.asarray(q, dtype=float)
            if q.ndim == 3:
                q = q[:, -1]
            elif q.ndim == 1:
                q = np.broadcast_to(q, (self.batch_size, q.shape[0]))
            if q.ndim != 2:
                raise ValueError(f"{what}[{f}] has shape {q.shape}; it needs (batch_size, num_states) or a time axis second")
            out.append(np.ascontiguousarray(q))
        return out

    def infer_states(self, observations, empirical_prior, *, qs_hist=None, **unsupported):
        """The posterior of every agent: one `(batch_size, 1, num_states[f])` array per factor
        (with `qs_hist`, appended to it along the time axis)."""
        for name, value in unsupported.items():
            if name not in ("past_actions", "valid_steps", "mask", "preprocess_fn", "return_info"):
                raise TypeError(f"infer_states() got an unexpected keyword argument {name!r}")
            if value is not None and value is not False:
                raise ValueError(f"infer_states({name}=...) is not covered by uee.BatchedAgent (docs/pymdp.md)")
        obs = self._observations(observations, self.categorical_obs)
        qs = self._native.infer_states(obs, self._latest(empirical_prior, "empirical_prior"), self.categorical_obs)
        qs = [q[:, None, :] for q in qs]
        if qs_hist is not None:
            qs = [np.concatenate([np.asarray(h), q], axis=1) for h, q in zip(qs_hist, qs)]
        return qs

    def infer_policies(self, qs):
        """`(q_pi, neg_efe)`, each `(batch_size, num_policies)`, from the latest beliefs."""
        return self._native.infer_policies(self._latest(qs, "qs"))

    def sample_action(self, q_pi, rng_key=None):
        """The first-step actions, `(batch_size, num_factors)`; stochastic selection draws with
        `rng_key`, a `numpy.random.Generator` or an integer seed."""
        q_pi = np.ascontiguousarray(q_pi, dtype=float)
        uniforms = None
        if self.action_selection == "stochastic":
            if rng_key is None:
                raise ValueError("Please provide a random number generator (rng_key) to sample actions stochastically")
            uniforms = _uniforms(rng_key, (self.batch_size, self._native.uniforms_per_agent))
        return self._native.sample_action(q_pi, uniforms)

    def _actions(self, action, what="action"):
        action = np.asarray(action)
        if action.size != self.batch_size * self.num_factors:
            raise ValueError(f"{what} has shape {action.shape}; it needs (batch_size, num_factors) = "
                             f"({self.batch_size}, {self.num_factors})")
        if not np.issubdtype(action.dtype, np.integer) and not np.all(np.mod(action, 1) == 0):
            raise ValueError(f"{what} must hold action indices (integers)")
        return np.ascontiguousarray(action.reshape(self.batch_size, -1), dtype=np.int64)

    def update_empirical_prior(self, action, qs):
        """The next step's prior: the latest beliefs through B under `action`."""
        action = self._actions(action)
        return self._native.update_empirical_prior(action, self._latest(qs, "qs"))

    def infer_parameters(self, beliefs_A, observations, actions, beliefs_B=None, lr_pA=1.0, lr_pB=1.0, **kwargs):
        """A new agent after Dirichlet learning of A (`learn_A`) and B (`learn_B`) from histories:
        beliefs `(batch, T, num_states[f])` per factor, observations `(batch, T)` per modality (or
        `(batch, T, num_obs)` categorical), actions `(batch, T-1, num_factors)`."""
        n = self.batch_size

        def steps(qs, what):
            qs = [np.asarray(q, dtype=float) for q in qs]
            for f, q in enumerate(qs):
                if q.ndim != 3 or q.shape[0] != n:
                    raise ValueError(f"{what}[{f}] has shape {q.shape}; it needs (batch_size, T, num_states)")
            return [[np.ascontiguousarray(q[:, t]) for q in qs] for t in range(qs[0].shape[1])]

        beliefs = steps(beliefs_A, "beliefs_A")
        for m, o in enumerate(observations):
            o = np.asarray(o)
            if o.ndim < 2 or o.shape[0] != n or o.shape[1] != len(beliefs):
                raise ValueError(f"observations[{m}] has shape {o.shape}; it needs (batch_size, T) with the T = "
                                 f"{len(beliefs)} steps of beliefs_A (and num_obs last if categorical)")
        obs = []
        for t in range(len(beliefs)):
            obs.append(self._observations([np.asarray(o)[:, t] for o in observations], self.categorical_obs))
        if actions is not None:
            actions = np.asarray(actions)
            if actions.ndim == 2:
                actions = actions[:, None, :]
            if actions.ndim != 3 or actions.shape[0] != n or actions.shape[2] != self.num_factors:
                raise ValueError(f"actions has shape {actions.shape}; it needs (batch_size, T-1, num_factors)")
            if not np.issubdtype(actions.dtype, np.integer) and not np.all(np.mod(actions, 1) == 0):
                raise ValueError("actions must hold action indices (integers; negative for none)")
            actions = [np.ascontiguousarray(actions[:, t], dtype=np.int64) for t in range(actions.shape[1])]
        native = self._native.infer_parameters(
            beliefs, obs, actions, None if beliefs_B is None else steps(beliefs_B, "beliefs_B"),
            _split(lr_pA, 0, n, "lr_pA"), _split(lr_pB, 0, n, "lr_pB"), self.learn_A, self.learn_B, self.categorical_obs)
        out = object.__new__(BatchedAgent)
        out.__dict__.update(self.__dict__)
        out._native = native
        return out


class BatchEnv:
    """A generative process for every agent (pymdp's `PymdpEnv`): A, B and D, each shared or with a
    batch axis, and their dependencies. `uee.rollout` also takes a pymdp environment itself."""

    def __init__(self, A, B, D, A_dependencies=None, B_dependencies=None):
        self.A, self.B, self.D = _arrays(A, "A"), _arrays(B, "B"), _arrays(D, "D")
        nf = len(self.B)
        self.A_dependencies = A_dependencies if A_dependencies is not None else [list(range(nf))] * len(self.A)
        self.B_dependencies = B_dependencies if B_dependencies is not None else [[f] for f in range(nf)]


def _native_env(env, n):
    A, B, D = _arrays(env.A, "env A"), _arrays(env.B, "env B"), _arrays(env.D, "env D")
    a_deps = [list(map(int, d)) for d in env.A_dependencies]
    b_deps = [list(map(int, d)) for d in env.B_dependencies]
    a = [_split(A[m], 1 + len(a_deps[m]), n, f"env A[{m}]") for m in range(len(A))]
    b = [_split(B[f], 2 + len(b_deps[f]), n, f"env B[{f}]") for f in range(len(B))]
    d = [_split(x, 1, n, f"env D[{f}]") for f, x in enumerate(D)]
    num_states = [int(_base(x)[0]) for x in b]
    return _uee.BatchEnv(n, [int(_base(x)[0]) for x in a], num_states, [int(_base(x)[-1]) for x in b],
                         a_deps, b_deps, a, b, d)


def rollout(agent, env, num_timesteps, rng):
    """`agent` against `env` (a `uee.BatchEnv` or a pymdp `PymdpEnv` such as `pymdp.envs.TMaze()`)
    for `num_timesteps` steps, drawing with `rng` (a `numpy.random.Generator` or an integer seed).
    A dict of arrays with the batch first and the step second, pymdp's `info` keys: `observation`
    and `env_state` (lists), `action`, `qpi`, `neg_efe`, `qs` and `empirical_prior` (lists)."""
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        rng = np.random.default_rng(int(rng))
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator or an integer seed, got {type(rng).__name__}")
    if isinstance(num_timesteps, bool) or not isinstance(num_timesteps, (int, np.integer)) or num_timesteps < 1:
        raise ValueError(f"num_timesteps must be a positive integer, got {num_timesteps!r}")
    native = _native_env(env, agent.batch_size)
    return agent._native.rollout(native, int(num_timesteps), lambda k: rng.random(k))
