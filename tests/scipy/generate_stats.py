"""Writes tests/golden/scipy_stats.json: NumPy's sum, nanmean and nanstd(ddof=1) and SciPy's
wilcoxon p-value (its defaults) on fixed-seed samples of varied sizes, with ties, zeros and NaN.
The reference computes summary.json with these; crates/study/tests/reference_stats.rs compares.
Run by tests/scipy/regenerate.sh (numpy 2.4.6, scipy 1.17.1)."""
import json
import math
import pathlib

import numpy as np
import scipy
from scipy.stats import wilcoxon


def number(v):
    v = float(v)
    return None if math.isnan(v) else v


def sample(rng, n, kind):
    x = rng.normal(1.0, 0.7, n)
    if kind == "rounded":  # ties in |x - y|, and zero differences
        x = np.round(x, 1)
    if kind == "nan" and n > 3:
        x[n // 3] = np.nan
    return x


def main():
    rng = np.random.default_rng(20261212)
    sums = []
    for n in [0, 1, 2, 7, 8, 9, 15, 16, 17, 100, 127, 128, 129, 255, 256, 257, 300, 1000, 4099]:
        x = rng.normal(0.3, 2.0, n) * 10.0 ** rng.integers(-3, 4)
        sums.append({"x": x.tolist(), "sum": float(np.sum(x)),
                     "nanmean": number(np.nanmean(x)) if n else None,
                     "nanstd": number(np.nanstd(x, ddof=1)) if n > 1 else None})
    for n in [5, 40, 300]:
        x = sample(rng, n, "nan")
        sums.append({"x": [number(v) for v in x], "sum": None,
                     "nanmean": number(np.nanmean(x)), "nanstd": number(np.nanstd(x, ddof=1))})
    tests = []
    for n in [6, 10, 13, 14, 20, 30, 50, 51, 80, 300]:
        for kind in ["plain", "rounded", "shifted", "equal", "nan"]:
            x = sample(rng, n, kind)
            if kind == "equal":
                y = x.copy()
            else:
                y = sample(rng, n, "rounded" if kind == "rounded" else "plain")
                if kind == "shifted":
                    y = y - 0.8
            with np.errstate(all="ignore"):
                p = wilcoxon(x, y).pvalue
            tests.append({"kind": kind, "x": [number(v) for v in x], "y": [number(v) for v in y],
                          "p": number(p)})
    out = {
        "origin": f"tests/scipy/generate_stats.py with numpy {np.__version__}, scipy {scipy.__version__}",
        "sums": sums,
        "wilcoxon": tests,
    }
    path = pathlib.Path(__file__).resolve().parents[1] / "golden" / "scipy_stats.json"
    path.write_text(json.dumps(out) + "\n")


if __name__ == "__main__":
    main()
