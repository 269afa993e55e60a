"""uee: the Universal Embodiment Engine.

- `uee.Agent`: a drop-in for pymdp 1.0.4's legacy `pymdp.legacy.agent.Agent` on uee's Rust
  engine: the same arguments, methods, attributes and numbers, many times faster.
- `uee.LiveController`, `uee.replay`: the live controller of `uee control` in a Python
  acquisition loop, with the same decisions, bad-input handling and session log.
- `uee.run`: an experiment file run by the engine (GIL released, Ctrl-C stops it), its outcomes
  as NumPy arrays, `.to_pandas()`, and `.write(dir)` with the files of `uee run`;
  `uee.reproduce` the same for the paper's analyses (`uee reproduce`); `uee.simulate` one
  operator's session step by step (`uee simulate`).
- `uee.BatchedAgent`, `uee.rollout`: N agents of one model shape in one call, after pymdp 1.0's
  current (JAX) Agent and its `rollout`, with its float64 numbers, on the engine across cores.
- `uee.fit`: the controller's operator model fitted to recorded sessions (`uee fit`): estimates
  with 95% CIs, the fitted config for `uee.LiveController`, `.write(dir)` with the CLI's files.
- `uee.signals`: raw eye-tracker samples to the paper's signals: degrees of visual angle,
  velocity, fixations (I-VT, I-DT) and blinks, equal to pymovements' on the same samples;
  `uee.features` the whole pipeline on recordings (`uee features`), a pandas DataFrame.
"""
from . import _uee, signals
from .agent import Agent
from .batch import BatchEnv, BatchedAgent, rollout
from .fit import Fit, fit
from .live import LiveController, replay
from .signals import features
from .study import Reproduction, Results, reproduce, run, simulate

construct_policies = _uee.construct_policies

__all__ = ["Agent", "BatchEnv", "BatchedAgent", "Fit", "LiveController", "Reproduction", "Results", "construct_policies", "features", "fit", "replay", "reproduce", "rollout", "run", "signals", "simulate"]
