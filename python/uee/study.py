"""`uee.run`: an experiment file (the TOML `uee run` reads) run by the engine, with its results
as NumPy arrays, a pandas frame, and the same files as the CLI."""
import json
import os

import numpy as np

from . import _uee

__all__ = ["run", "reproduce", "simulate", "Results", "Reproduction"]


class Results:
    """What a run produced. `outcomes[(label, condition)]` maps each outcome metric (`e_last60`,
    `success`, ...) to its values over operators; `files` are the analysis's JSON files (e.g.
    `summary.json`) as Python objects; `tables` the tables `uee run` prints."""

    def __init__(self, native):
        self._run = native
        self.name = native.name
        self.report = native.report
        self.labels = native.labels()
        self.outcomes = {}
        self.operators = {}
        for k, label in enumerate(self.labels):
            self.operators[label] = np.asarray(native.operators(k))
            for condition in native.conditions(k):
                self.outcomes[(label, condition)] = dict(native.outcomes(k, condition))
        self.files = {name: json.loads(text) for name, text in native.files()}
        # The analysis's summary: summary.json of the main report, else the report's one file
        # (ablation.json, robustness.json, ..., results.json of a comparison report).
        if "summary.json" in self.files:
            self.summary = self.files["summary.json"]
        else:
            self.summary = next(iter(self.files.values())) if len(self.files) == 1 else None
        self.tables = native.tables()
        self.seconds = native.seconds

    def conditions(self, label):
        return [c for (l, c) in self.outcomes if l == label]

    def to_pandas(self):
        """A long data frame: scenario, condition, operator, metric, value (needs pandas)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Results.to_pandas() needs pandas: pip install pandas") from None
        frames = []
        for (label, condition), metrics in self.outcomes.items():
            ops = self.operators[label]
            for metric, values in metrics.items():
                frames.append(pd.DataFrame({"scenario": label, "condition": condition, "operator": ops,
                                            "metric": metric, "value": values}))
        return pd.concat(frames, ignore_index=True)

    def write(self, directory):
        """Writes the files `uee run` writes (a shard's run: its shard file), all or none."""
        return self._run.write(os.fspath(directory))

    def __repr__(self):
        return f"<uee.Results {self.name!r}: {len(self.labels)} scenarios, {len(self.outcomes)} conditions>"


def _check_threads(threads):
    """`threads`: None or an int from 1 to 256 (a larger one named, not an OverflowError)."""
    if threads is None:
        return
    if not isinstance(threads, int) or isinstance(threads, bool):
        raise TypeError(f"threads must be an int or None, got {type(threads).__name__}")
    if not 1 <= threads <= 256:
        raise ValueError(f"threads: {threads}; allowed: 1 to 256, or None for one per core")


def run(experiment, threads=None, shard=None, allow_large=False):
    """Runs an experiment: a TOML file's path, or its text. `threads` (1-256, None: one per
    core) changes nothing in the results; `shard=(K, N)` runs the K-th of N slices of the
    operators (merge the written shard files with `uee merge`)."""
    _check_threads(threads)
    if isinstance(experiment, os.PathLike) or (isinstance(experiment, str) and "\n" not in experiment):
        path = os.fspath(experiment)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"{path}: no such experiment file (pass a path, or the TOML text itself)")
        with open(path, encoding="utf-8") as f:
            text, origin = f.read(), path
    elif isinstance(experiment, str):
        text, origin = experiment, "<text>"
    else:
        raise TypeError(f"experiment must be a path or TOML text, got {type(experiment).__name__}")
    if shard is not None:
        if not (isinstance(shard, tuple) and len(shard) == 2 and all(isinstance(x, int) for x in shard)):
            raise TypeError(f"shard must be a (K, N) tuple of ints, got {shard!r}")
    return Results(_uee.run(text, origin, threads=threads, shard=shard, allow_large=bool(allow_large)))


class Reproduction:
    """The paper's analyses, run: `results[name]` for each analysis that runs an experiment,
    `files[name]` and `tables[name]` for every one (`claims` included)."""

    def __init__(self, native):
        self._native = native
        self.names = native.names()
        self.results, self.files, self.tables = {}, {}, {}
        for name in self.names:
            self.files[name] = {f: json.loads(text) for f, text in native.files(name)}
            self.tables[name] = native.tables(name)
            if name != "claims":
                self.results[name] = Results(native.run(name))
        self.seconds = native.seconds

    def write(self, directory):
        """Writes the files `uee reproduce` writes, all or none."""
        return self._native.write(os.fspath(directory))

    def __repr__(self):
        return f"<uee.Reproduction: {', '.join(self.names)}>"


def reproduce(only=None, threads=None):
    """Runs the paper's analyses (`only`: a list of names such as ["main", "claims"]; None: all),
    as `uee reproduce` does."""
    _check_threads(threads)
    if only is not None:
        if isinstance(only, str) or not all(isinstance(x, str) for x in only):
            raise TypeError("only must be a list of analysis names, e.g. ['main', 'claims']")
        only = list(only)
    return Reproduction(_uee.reproduce(only=only, threads=threads))


def simulate(condition="UEE", cue_type=None, position=None, seed=2026, operator=0, steps=120):
    """One operator of the main experiment in one condition, step by step (`uee simulate`): a
    dict of per-step arrays (setting, gain, mapping, E, the five bins, success, true_type,
    choice_step, and the controller's beliefs q_E (steps x 3) and q_W (steps x 5), NaN where the
    condition holds none). `cue_type` 0-4 or a continuous `position` in [-1, 1] overrides the
    operator's drawn cue weighting."""
    for name, value in (("seed", seed), ("operator", operator), ("steps", steps)):
        if not isinstance(value, int) or value < 0:
            raise TypeError(f"{name} must be a non-negative int, got {value!r}")
    if not isinstance(condition, str):
        raise TypeError(f"condition must be a str, got {type(condition).__name__}")
    return dict(_uee.simulate(condition, cue_type=cue_type, position=position, seed=seed, operator=operator,
                              steps=steps))
