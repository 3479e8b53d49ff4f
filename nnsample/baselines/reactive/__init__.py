"""CommonRoad's reactive planner (``commonroad-reactive-planner`` 2025.1, a sampling-based Frenet
planner) as a peer on the same CommonRoad scenes, behind the offline contract of
:mod:`nnsample.planning` (optional extra ``commonroad``).

:class:`ReactiveConfig` (:mod:`.config`: the package's own defaults) and :class:`ReactivePlanner`
(:mod:`.planner`: ``plan(scenario, seed) -> SimResult``; why offline, the vehicle mapping and the
fallbacks are in its docstring).  Only :mod:`.config` imports without the package.
"""

from nnsample.baselines.reactive.config import CONSTRAINTS, ReactiveConfig

__all__ = ["CONSTRAINTS", "ReactiveConfig"]
