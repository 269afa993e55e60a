"""uee: the Universal Embodiment Engine.

- `uee.Agent`: a drop-in for pymdp 1.0.4's legacy `pymdp.legacy.agent.Agent` on uee's Rust
  engine: the same arguments, methods, attributes and numbers, many times faster.
"""
from . import _uee
from .agent import Agent

construct_policies = _uee.construct_policies

__all__ = ["Agent", "construct_policies"]
