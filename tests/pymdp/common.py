"""What the pymdp case generators share: flat lists, collecting accepted cases, writing the file."""
import json
import os


def tolist(a):
    import numpy as np
    return np.asarray(a, dtype=float).ravel().tolist()


def collect(rng, make, count):
    """`count` cases from `make(rng, k)`, skipping those it refuses (None)."""
    cases = []
    while len(cases) < count:
        c = make(rng, len(cases))
        if c is not None:
            cases.append(c)
    return cases


def write(file_name, script, seed, cases, oracle="pymdp 1.0.4 legacy Agent"):
    """tests/golden/<file_name>, with its origin and seed."""
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "golden", file_name)
    with open(out, "w") as f:
        json.dump({"origin": f"tests/pymdp/{script}, {oracle}", "seed": seed, "cases": cases}, f)
        f.write("\n")
    print(f"wrote {len(cases)} cases to {os.path.normpath(out)}")


def random_columns(rng, shape, zeros, zero_fraction):
    """A tensor whose leading axis is a distribution; with `zeros`, some entries are 0 (every
    column keeps its first entry)."""
    x = rng.gamma(1.0, 1.0, size=shape)
    if zeros:
        mask = rng.random(shape) < zero_fraction
        mask[0] = False
        x[mask] = 0.0
    return x / x.sum(axis=0, keepdims=True)


def random_structure(rng, zero_fraction, max_factors=3, max_states=4, max_modalities=3, max_outcomes=4,
                     interactions=True):
    """A random model's sizes, A_factor_list, B_factor_list, A and B (each generator's stream
    draws them in this order): 1-3 factors of 2-4 states, controlled or not; 1-3 modalities over
    random factor subsets; B over the factor and, with `interactions`, sometimes another."""
    from pymdp.legacy import utils
    nf = int(rng.integers(1, max_factors + 1))
    num_states = [int(rng.integers(2, max_states + 1)) for _ in range(nf)]
    num_controls = [int(rng.integers(2, 4)) if rng.random() < 0.7 else 1 for _ in range(nf)]
    if all(c == 1 for c in num_controls):
        num_controls[0] = 2
    nm = int(rng.integers(1, max_modalities + 1))
    num_obs = [int(rng.integers(2, max_outcomes + 1)) for _ in range(nm)]
    A_factor_list = [sorted(set(int(f) for f in rng.choice(nf, size=int(rng.integers(1, nf + 1)), replace=False)))
                     for _ in range(nm)]
    B_factor_list = []
    for f in range(nf):
        deps = {f}
        if interactions and nf > 1 and rng.random() < 0.4:
            deps.add(int(rng.integers(0, nf)))
        B_factor_list.append(sorted(deps))
    A = utils.obj_array(nm)
    for m in range(nm):
        A[m] = random_columns(rng, [num_obs[m]] + [num_states[f] for f in A_factor_list[m]], True, zero_fraction)
    B = utils.obj_array(nf)
    for f in range(nf):
        shape = [num_states[f]] + [num_states[g] for g in B_factor_list[f]] + [num_controls[f]]
        B[f] = random_columns(rng, shape, True, zero_fraction)
    return dict(num_states=num_states, num_controls=num_controls, num_obs=num_obs,
                A_factor_list=A_factor_list, B_factor_list=B_factor_list, A=A, B=B)


def random_policy_prior(rng, n):
    """E for some cases (None for the others): a random distribution over the n policies."""
    if rng.random() < 0.4:
        E = rng.gamma(1.0, 1.0, size=n)
        return E / E.sum()
    return None
