"""The online planners by name, for the store, the CLI and replay: ``"nn"`` (the NN sampler) and
``"mppi"`` (the peer, with the optional ``mppi`` extra)."""

from __future__ import annotations

from typing import Any

from .nn_planner import NNPlanner
from .planning import OnlinePlanner

PLANNERS = ("nn", "mppi")


def make(name: str, config: Any = None) -> OnlinePlanner:
    """The online planner ``name`` with ``config`` (None: its defaults)."""
    if name == "nn":
        return NNPlanner(config)
    if name == "mppi":
        from .baselines.mppi import MPPIPlanner

        return MPPIPlanner(config)
    raise ValueError(f"planner must be one of {PLANNERS}, got {name!r}")
