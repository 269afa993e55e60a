"""`uee.LiveController`: the controller of `uee control`, driven from a Python acquisition loop.

    with uee.LiveController(log="session.jsonl") as live:
        for sample in acquisition():                 # your loop
            decision = live.step({"t": sample.t, "pupil_diameter": ..., ...})
            device.apply(decision["setting"])
    uee.replay("session.jsonl")                      # every decision reproduced, or ValueError

The same decisions, bad-input handling and session log as `uee control` (docs/live.md): a bad
observation is not an exception, it is a decision that holds the setting, with its reason in
`decision["error"]`, logged like any other line.

With `[signals]` in its configuration the session takes the raw samples instead, one at a time,
and decides on each step (second) they close, through the same pipeline as `uee.features`:

    with uee.LiveController("lab.toml", log="session.jsonl") as live:
        for sample in tracker_and_task():            # {"stream": "gaze", "t": ..., "x": ..., ...}
            for decision in live.push(sample):       # most samples close no step
                device.apply(decision["setting"])
"""
import json
import os

from . import _uee

__all__ = ["LiveController", "replay"]


def config_argument(config):
    """(config, is_path) as the native calls take a configuration: a path (os.PathLike, an
    existing file, or a one-line name ending in .toml, which then must exist) or TOML text."""
    if config is None:
        return None, False
    if isinstance(config, os.PathLike):
        return os.fspath(config), True
    if not isinstance(config, str):
        raise TypeError(f"config must be a TOML file's path or text, got {type(config).__name__}")
    if not config.strip():
        raise ValueError("config: empty; give a TOML file's path or text, or None for the paper's UEE")
    if "\n" not in config and (config.endswith(".toml") or os.path.isfile(config)):
        return config, True
    return config, False


class LiveController:
    """One live session. `config`: a `uee control --config` TOML file's path or its text (None:
    the paper's UEE); `log`: the session log to write (refused if it exists unless `overwrite`);
    `dashboard`: True to serve the session's dashboard on loopback at a free port, or an
    "ADDR:PORT" to serve it there; its URL (with its token) is `dashboard_url` (docs/dashboard.md)."""

    def __init__(self, config=None, log=None, overwrite=False, dashboard=False):
        config, config_is_path = config_argument(config)
        if log is not None and not isinstance(log, (str, os.PathLike)):
            raise TypeError(f"log must be a path, got {type(log).__name__}")
        if dashboard is True:
            dashboard = "127.0.0.1:0"
        elif dashboard is False or dashboard is None:
            dashboard = None
        elif not isinstance(dashboard, str):
            raise TypeError(f"dashboard is True, False or an 'ADDR:PORT' string, got {type(dashboard).__name__}")
        self._live = _uee.Live(config=config, log=None if log is None else os.fspath(log), overwrite=bool(overwrite),
                               config_is_path=config_is_path, dashboard=dashboard)
        self.last_error = None

    @property
    def dashboard_url(self):
        """The dashboard's URL, with its token (None without a dashboard)."""
        return self._live.dashboard_url

    @property
    def takes_samples(self):
        """Whether the session takes raw samples (`push`) rather than per-second observations (`step`)."""
        return self._live.takes_samples

    def _line(self, line, samples):
        if samples != self._live.takes_samples:
            raise ValueError("this session takes raw samples ([signals] in its config): use push()" if not samples
                             else "this session takes per-second observations (no [signals] in its config): use step()")
        decisions, self.last_error = self._live.step(line)
        return [json.loads(d) for d in decisions]

    @staticmethod
    def _json(record, what):
        if not isinstance(record, dict):
            raise TypeError(f"{what} is a dict, got {type(record).__name__}")
        try:
            return json.dumps(record, allow_nan=True)
        except (TypeError, ValueError) as e:
            raise TypeError(f"{what} cannot be written as JSON: {e}") from None

    def step(self, observation):
        """One observation (a dict of the fields `uee control` reads) -> the decision as a dict."""
        return self._line(self._json(observation, "an observation"), samples=False)[0]

    def step_line(self, line):
        """One input line as `uee control` reads it from stdin: the whole string is the line (one
        trailing newline aside), so two objects in one string, or a lone surrogate, are a rejected line."""
        if not isinstance(line, str):
            raise TypeError(f"a line is a str, got {type(line).__name__}")
        return self._line(line, samples=False)[0]

    def push(self, sample):
        """One raw sample (a dict: `stream` gaze, hand or task, `t`, and the stream's fields, as a
        recording's JSON line) -> the decisions on the steps it closes (a list, most often empty;
        one decision holding the setting, with its `error`, when the sample is refused)."""
        return self._line(self._json(sample, "a sample"), samples=True)

    def push_line(self, line):
        """One raw sample as a line of text (a recording's JSON line) -> the decisions it gives."""
        if not isinstance(line, str):
            raise TypeError(f"a line is a str, got {type(line).__name__}")
        return self._line(line, samples=True)

    def close(self):
        """Ends the session (writes the log's summary); returns the summary."""
        return json.loads(self._live.close())

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        try:
            self.close()
        except ValueError:
            pass  # already closed
        return False


def replay(path):
    """Re-runs a session log as `uee replay` does: its summary, or a ValueError naming the line."""
    return json.loads(_uee.replay(os.fspath(path)))
