"""Compares regenerated oracle cases with the committed ones: the same structure, every integer,
string and boolean (actions, shapes, names) equal, every float within 1e-12 (absolute, or relative
to the value). OpenBLAS and NumPy pick their kernels by CPU, so pymdp's floats can differ in the last bit from
one machine to the next; the Rust tests compare at 1e-9, three orders of magnitude above this.
    python tests/pymdp/compare.py COMMITTED.json REGENERATED.json"""
import json
import sys


def compare(a, b, path, out):
    if isinstance(a, dict) and isinstance(b, dict):
        if list(a) != list(b):
            out["problems"].append(f"{path}: keys {list(a)[:5]} against {list(b)[:5]}")
            return
        for k in a:
            compare(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out["problems"].append(f"{path}: {len(a)} items against {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            compare(x, y, f"{path}[{i}]", out)
    elif isinstance(a, float) or isinstance(b, float):
        if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
            out["problems"].append(f"{path}: {a!r} against {b!r}")
            return
        d = abs(a - b)
        out["floats"] += 1
        out["differ"] += d != 0
        out["max"] = max(out["max"], d)
        if d > 1e-12 * max(1.0, abs(a)):
            out["problems"].append(f"{path}: {a!r} against {b!r}")
    elif a != b:
        out["problems"].append(f"{path}: {a!r} against {b!r}")


def main():
    committed, regenerated = (json.load(open(p)) for p in sys.argv[1:3])
    out = {"problems": [], "floats": 0, "differ": 0, "max": 0.0}
    compare(committed, regenerated, sys.argv[1], out)
    print(f"{sys.argv[1]}: {out['floats']} floats, {out['differ']} differ in the last bits, largest difference "
          f"{out['max']:.3g}; {len(out['problems'])} beyond 1e-12")
    for p in out["problems"][:20]:
        print("  " + p)
    sys.exit(1 if out["problems"] else 0)


if __name__ == "__main__":
    main()
