"""Helpers shared by the tests."""
import os


def files(d):
    """Every file under `d`, by its path relative to `d`, as bytes."""
    out = {}
    for root, _, names in os.walk(d):
        for n in names:
            p = os.path.join(root, n)
            with open(p, "rb") as f:
                out[os.path.relpath(p, d)] = f.read()
    return out
