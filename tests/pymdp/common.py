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


def write(file_name, script, seed, cases):
    """tests/golden/<file_name>, with its origin and seed."""
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "golden", file_name)
    with open(out, "w") as f:
        json.dump({"origin": f"tests/pymdp/{script}, pymdp 1.0.4 legacy Agent", "seed": seed, "cases": cases}, f)
        f.write("\n")
    print(f"wrote {len(cases)} cases to {os.path.normpath(out)}")
