"""`uee.fit`: the controller's operator model fitted to recorded sessions (`uee fit`).

    result = uee.fit("pilot/")                       # session logs, CSV or JSON-lines files, folders
    result = uee.fit(frame)                          # or a pandas DataFrame with the same columns
    result.to_pandas()                               # the estimates with SEs and 95% CIs
    live = uee.LiveController(config=result.config)  # the calibrated controller, live
    result.write("fit")                              # fit.json, fitted.toml, fit.html, figures/

The input columns, the model, the parameters and the intervals: docs/fit.md.
"""
import json
import os

from . import _uee
from .live import config_argument
from .study import _check_threads

__all__ = ["fit", "Fit"]

class Fit:
    """A fitted operator model. `estimates`: one dict per estimated number (`key`, `value`, `se`,
    `ci95`, `note`); `log_likelihood`, `aic`, `bic`, `parameters` (free numbers), `observations`
    (steps), `sessions`; `operators`: each operator's log-likelihood and posterior over types;
    `bins`: observed against predicted bin frequencies per setting; `comparison`: the compared
    models; `own`: each operator's own noise and rates (with `per_operator=True`); `model`: the
    fitted model; `config`: the TOML of `fitted.toml`, which
    `uee.LiveController(config=...)` and `uee control --config` take."""

    def __init__(self, native):
        self._native = native
        data = json.loads(native.json())
        fitted = data["fit"]
        self.label = fitted["label"]
        self.estimates = fitted["estimates"]
        self.log_likelihood = fitted["log_likelihood"]
        self.aic = fitted["aic"]
        self.bic = fitted["bic"]
        self.parameters = fitted["parameters"]
        self.observations = fitted["observations"]
        self.sessions = fitted["sessions"]
        self.operators = fitted["operators"]
        self.bins = fitted["bins"]
        self.starts = fitted["starts"]
        self.model = fitted["model"]
        self.own = fitted.get("own", [])
        self.comparison = data["comparison"]
        self.options = data["options"]
        self.config = native.fitted_toml()
        self.tables = native.tables()
        self.seconds = native.seconds

    def estimate(self, key):
        """The estimate of one key, e.g. `"model.signals.noise"` or `"start_prior[2]"`."""
        for e in self.estimates:
            if e["key"] == key:
                return e
        raise KeyError(f"{key!r}: estimated keys are {', '.join(e['key'] for e in self.estimates)}")

    def to_pandas(self):
        """The estimates as a data frame: key, value, se, ci_low, ci_high, note (needs pandas)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Fit.to_pandas() needs pandas: pip install pandas") from None
        rows = [{"key": e["key"], "value": e["value"], "se": e["se"],
                 "ci_low": e["ci95"][0] if e["ci95"] else None, "ci_high": e["ci95"][1] if e["ci95"] else None,
                 "note": e.get("note")} for e in self.estimates]
        return pd.DataFrame(rows)

    def write(self, directory):
        """Writes the files `uee fit` writes, all or none; returns the folder."""
        return self._native.write(os.fspath(directory))

    def __repr__(self):
        return f"<uee.Fit {self.label}: {self.sessions} sessions, ln L {self.log_likelihood:.2f}>"


def _inputs(data):
    """Each input as the native fit takes it: ("path", path) for files and folders (found and
    read by uee's fit job, as `uee fit` finds and reads them), (origin, "csv", text) for a
    DataFrame."""
    if hasattr(data, "to_csv") and hasattr(data, "columns"):
        return [("DataFrame", "csv", data.to_csv(index=False))]
    items = [data] if isinstance(data, (str, os.PathLike)) else data
    if isinstance(items, (bytes, dict)) or not hasattr(items, "__iter__"):
        raise TypeError(f"data must be a path, a list of paths or a pandas DataFrame, got {type(data).__name__}")
    out = []
    for item in items:
        if not isinstance(item, (str, os.PathLike)):
            raise TypeError(f"data: each input must be a path, got {type(item).__name__}")
        out.append(("path", os.fspath(item)))
    if not out:
        raise ValueError("data: no inputs")
    return out


def fit(data, config=None, free=None, match=None, types=None, compare=False, per_operator=False,
        start_embodiment=(1.0, 0.0, 0.0), starts=3, seed=2026, threads=None):
    """Fits the operator model to recorded sessions, as `uee fit` does.

    `data`: a path (a session log of `uee control --log`, a CSV or JSON-lines file, a folder of
    them), a list of paths, or a pandas DataFrame with the CSV columns (operator, t, setting, the
    five bins or the raw signals). `config`: the controller to calibrate (a `uee control --config`
    file's path or TOML text; None: the paper's UEE). `free`: parameter names (up, down,
    low_gain_penalty, lapse, noise, pupil_slope, ghlt_slope, match_width, drift, type_prior, or
    "all"; None: all but drift). `match`: "gaussian" or "triangular"; `types`: n equally spaced
    types; `compare`: also fit the other match functions and type grids; `per_operator`: also
    fit each operator's own noise and up/down rates (`Fit.own`). `threads` (1-256) changes
    nothing in the result."""
    _check_threads(threads)
    config, config_is_path = config_argument(config)
    if free is not None:
        if isinstance(free, str):
            free = [free]
        if not all(isinstance(x, str) for x in free):
            raise TypeError("free must be a list of parameter names, e.g. ['noise', 'ghlt_slope']")
        free = list(free)
    if match is not None and not isinstance(match, str):
        raise TypeError(f"match must be 'gaussian' or 'triangular', got {type(match).__name__}")
    if types is not None and (not isinstance(types, int) or isinstance(types, bool)):
        raise TypeError(f"types must be an int or None, got {type(types).__name__}")
    for name, value in (("starts", starts), ("seed", seed)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise TypeError(f"{name} must be a non-negative int, got {value!r}")
    try:
        start = tuple(float(x) for x in start_embodiment)
    except (TypeError, ValueError):
        raise TypeError(f"start_embodiment must be three probabilities, got {start_embodiment!r}") from None
    if len(start) != 3:
        raise ValueError(f"start_embodiment must be three probabilities (low, mid, high), got {len(start)}")
    native = _uee.fit(_inputs(data), config=config, config_is_path=config_is_path, free=free, match_family=match, types=types,
                      compare=bool(compare), per_operator=bool(per_operator), start_embodiment=start, starts=starts, seed=seed, threads=threads)
    return Fit(native)
