"""The paper's experiments as named scenarios (FACTS.md), and a registry for new ones.

``get(name)`` returns a frozen :class:`~nnsample.world.mission.Scenario` (the world and the problem);
``nn_config(name, config)`` adds the NN sampler settings the experiment prescribes (experiment 2's
networks), ``experiment(name)`` gives both; ``names()`` lists them.
``get("commonroad:FILE[:PROBLEM]")`` reads a CommonRoad file (:func:`from_commonroad`; FILE
absolute or relative to the repository, else to the working directory).
Choices where the paper is silent are stated in each docstring (and in the experiment notebooks):

* waypoint speeds of experiments 4 and 5 are 0 (the natural reading);
* experiment 3: the oncoming vehicle is a 3.8 m x 2 m car centred at x = 40 m, y = 0, heading pi,
  20 km/h.  (a) perceives 4 points on it -- the centre of its front edge and three points 1.9 m
  apart along the side the EV passes (y = +1 m) -- and 8 points on each road bound; (b) perceives
  10 points on each road bound only, and tracks an auxiliary setpoint [25, 3.5, 0, 50 km/h] in
  the left lane (centre y = 3.5 m, lane width 3.5 m), placed just before the two vehicles meet
  (they close at 70 km/h from 40 m apart: t = 2.06 s, x = 28.6 m), before the goal
  [50, 0, 0, 50 km/h], leaving room for the lane change back (why not x = 30 m:
  docs/open-choices.md).  Road-bound points are spaced 1.9 m (< the 2 m chassis width) from 1 m
  behind the vehicle (:class:`~nnsample.world.mission.RoadPerception`).  When no candidate is
  collision-free the closed loop applies the evasive fallback
  (:mod:`nnsample.experiments.closed_loop`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nnsample.common.paths import REPO
from nnsample.common.units import KMH
from nnsample.world.mission import Mission, RoadPerception, Scenario

#: The paper's ten scenarios, in its order (the registry also holds scenarios of our own studies,
#: such as notebook 15's experiment 5 without its auxiliary waypoint)
PAPER = ("exp1", "exp2-nn522", "exp2-nn5102", "exp2-nn510102", "exp2-nn522-25m", "exp3-explicit",
         "exp3-auxiliary", "exp4", "exp5-3wp", "exp5-2wp")
_REGISTRY: dict[str, Callable[[], Scenario]] = {}
#: the NN sampler settings each experiment prescribes (PlannerConfig fields), by name
_NN_SETTINGS: dict[str, dict[str, Any]] = {}
DATA_PAPER = REPO / "data" / "paper"  # the paper's plotted data


def register(name: str, nn: dict[str, Any] | None = None) -> Callable:
    """Register experiment ``name``: its scenario (the decorated factory) and ``nn``, the NN
    sampler settings it prescribes (PlannerConfig fields, e.g. experiment 2's ``layers``)."""
    def deco(fn: Callable[[], Scenario]) -> Callable[[], Scenario]:
        _REGISTRY[name] = fn
        _NN_SETTINGS[name] = dict(nn or {})
        return fn

    return deco


def names() -> list[str]:
    return list(_REGISTRY)


@dataclass(frozen=True)
class Experiment:
    """A named experiment: its scenario (the world and the problem) and the NN sampler settings
    it prescribes on top of a planner config (``nn``: PlannerConfig fields)."""

    name: str
    scenario: Scenario
    nn: dict[str, Any] = field(default_factory=dict)

    def nn_config(self, config: Any) -> Any:
        """``config`` (a PlannerConfig) with this experiment's NN settings."""
        return config.with_(**self.nn) if self.nn else config


def experiment(name: str) -> Experiment:
    """The experiment ``name``: :func:`get`'s scenario and :func:`nn_settings`."""
    return Experiment(name, get(name), nn_settings(name))


def nn_settings(name: str) -> dict[str, Any]:
    """The PlannerConfig fields experiment ``name`` prescribes ({} for a CommonRoad file or an
    experiment that prescribes none)."""
    if isinstance(name, str) and name.startswith(COMMONROAD):
        return {}
    if name not in _REGISTRY:
        get(name)  # the unknown-scenario error
    return dict(_NN_SETTINGS[name])


def nn_config(name: str, config: Any) -> Any:
    """``config`` (a PlannerConfig) with the NN settings experiment ``name`` prescribes: what
    ``run NAME`` runs (``--set`` overrides are applied after them)."""
    settings = nn_settings(name)
    return config.with_(**settings) if settings else config


def from_commonroad(path: str | Path, planning_problem_id: int | None = None, **kw) -> Scenario:
    """A CommonRoad file's scenario and planning problem (:mod:`nnsample.world.commonroad`)."""
    from nnsample.world.commonroad import from_commonroad as _from

    return _from(path, planning_problem_id, **kw)


COMMONROAD = "commonroad:"


def commonroad_spec(name: str) -> tuple[Path, int | None]:
    """``"commonroad:FILE[:PROBLEM]"`` -> (the file, the planning problem id or None)."""
    spec = name[len(COMMONROAD):]
    m = re.fullmatch(r"(.+):(\d+)", spec)
    file, pid = (m.group(1), int(m.group(2))) if m else (spec, None)
    if not file:
        raise ValueError(f"scenario {name!r}: expected commonroad:FILE[:PROBLEM_ID]")
    p = Path(file)
    if not p.is_absolute():
        p = REPO / p if (REPO / p).exists() or not Path(file).exists() else Path(file).resolve()
    return p, pid


def get(name: str) -> Scenario:
    if isinstance(name, str) and name.startswith(COMMONROAD):
        return from_commonroad(*commonroad_spec(name))
    if name not in _REGISTRY:
        raise ValueError(f"unknown scenario {name!r}; known: {', '.join(_REGISTRY)}, or "
                         f"commonroad:FILE[:PROBLEM_ID]")
    return _REGISTRY[name]()


@register("exp1")
def exp1() -> Scenario:
    """Experiment 1: turn in place, [0, 0, 0, 0] -> [0, 0, pi, 0], no obstacles."""
    return Scenario("exp1", Mission([0, 0, 0, 0], [[0, 0, math.pi, 0]]), time_limit_s=60.0,
                    description="turn in place; the paper: 3-point turn in 9 of 10 seeds")


def _exp2(name: str, goal_x: float = 50.0) -> Scenario:
    v = 50 * KMH
    layers = _NN_SETTINGS[name]["layers"]
    return Scenario(name, Mission([0, 0, 0, v], [[goal_x, 0, 0, v]]), time_limit_s=20.0,
                    description=f"straight at 50 km/h to x = {goal_x:g} m, NN-{list(layers)}")


@register("exp2-nn522", nn=dict(layers=(5, 2, 2)))
def exp2_nn522() -> Scenario:
    """Experiment 2, NN-[5,2,2]: [0, 0, 0, 50 km/h] -> [50, 0, 0, 50 km/h]."""
    return _exp2("exp2-nn522")


@register("exp2-nn5102", nn=dict(layers=(5, 10, 2)))
def exp2_nn5102() -> Scenario:
    """Experiment 2, NN-[5,10,2]."""
    return _exp2("exp2-nn5102")


@register("exp2-nn510102", nn=dict(layers=(5, 10, 10, 2)))
def exp2_nn510102() -> Scenario:
    """Experiment 2, NN-[5,10,10,2]."""
    return _exp2("exp2-nn510102")


@register("exp2-nn522-25m", nn=dict(layers=(5, 2, 2)))
def exp2_nn522_25m() -> Scenario:
    """Experiment 2, the dagger row of Table III: NN-[5,2,2] with the goal at x = 25 m."""
    return _exp2("exp2-nn522-25m", goal_x=25.0)


ROAD_BOUNDS = np.array([[-10.0, -1.75, 60.0, -1.75], [-10.0, 5.25, 60.0, 5.25]])


def oncoming_vehicle_points() -> np.ndarray:
    """The 4 perceived points of experiment 3's oncoming car (x, y, heading, speed at t = 0)."""
    v = 20 * KMH
    xy = [(38.1, 0.0), (38.1, 1.0), (40.0, 1.0), (41.9, 1.0)]
    return np.array([[x, y, math.pi, v] for x, y in xy])


@register("exp3-explicit")
def exp3_explicit() -> Scenario:
    """Experiment 3(a): 4 points on the oncoming car + 16 on the road bounds (8 per bound)."""
    v = 50 * KMH
    return Scenario("exp3-explicit", Mission([0, 0, 0, v], [[50, 0, 0, v]]),
                    obstacle_points=oncoming_vehicle_points(), road_bounds=ROAD_BOUNDS,
                    perception=RoadPerception(points_per_bound=8), time_limit_s=20.0,
                    description="oncoming car avoided through its 4 perceived points")


@register("exp3-auxiliary")
def exp3_auxiliary() -> Scenario:
    """Experiment 3(b): 20 road-bound points (10 per bound) and an auxiliary setpoint
    [25, 3.5, 0, 50 km/h] in the left lane; the oncoming car is not perceived (hidden points,
    checked by the verifier)."""
    v = 50 * KMH
    return Scenario("exp3-auxiliary", Mission([0, 0, 0, v], [[25, 3.5, 0, v], [50, 0, 0, v]],
                                              auxiliary=(0,)),
                    hidden_points=oncoming_vehicle_points(), road_bounds=ROAD_BOUNDS,
                    perception=RoadPerception(points_per_bound=10), time_limit_s=20.0,
                    description="oncoming car avoided through an auxiliary setpoint")


@register("exp4")
def exp4() -> Scenario:
    """Experiment 4: four waypoints around a 10 m square, speeds 0 (not given by the paper)."""
    wps = [[10, 0, math.pi / 2, 0], [10, 10, math.pi, 0], [0, 10, -math.pi / 2, 0], [0, 0, 0, 0]]
    return Scenario("exp4", Mission([0, 0, 0, 0], wps), time_limit_s=120.0,
                    description="waypoint tracking with forward and reverse driving")


def exp5_points() -> np.ndarray:
    xy = np.loadtxt(DATA_PAPER / "exp5_obstacle_points.csv", delimiter=",", skiprows=1)
    return np.column_stack([xy, np.zeros(len(xy)), np.zeros(len(xy))])


@register("exp5-3wp")
def exp5_3wp() -> Scenario:
    """Experiment 5, 3 waypoints: (5, 2, 0), auxiliary (0, 0, pi/2), (0, -5, pi/2); speeds 0."""
    wps = [[5, 2, 0, 0], [0, 0, math.pi / 2, 0], [0, -5, math.pi / 2, 0]]
    return Scenario("exp5-3wp", Mission([0, 2, 0, 0], wps, auxiliary=(1,)),
                    obstacle_points=exp5_points(),
                    time_limit_s=60.0, description="reverse parking with 3 waypoints")


@register("exp5-2wp")
def exp5_2wp() -> Scenario:
    """Experiment 5, 2 waypoints: auxiliary (0, 0, pi/2), (0, -5, pi/2); speeds 0."""
    wps = [[0, 0, math.pi / 2, 0], [0, -5, math.pi / 2, 0]]
    return Scenario("exp5-2wp", Mission([0, 2, 0, 0], wps, auxiliary=(0,)),
                    obstacle_points=exp5_points(),
                    time_limit_s=60.0, description="reverse parking with 2 waypoints")


@register("exp5-3wp-noaux")
def exp5_3wp_noaux() -> Scenario:
    """Experiment 5(a) without its hand-set auxiliary pose: (5, 2, 0), (0, -5, pi/2); speeds 0
    (the mission for online waypoint selection, :mod:`nnsample.nn.waypoints`)."""
    wps = [[5, 2, 0, 0], [0, -5, math.pi / 2, 0]]
    return Scenario("exp5-3wp-noaux", Mission([0, 2, 0, 0], wps), obstacle_points=exp5_points(),
                    time_limit_s=60.0,
                    description="reverse parking, experiment 5(a) without the auxiliary pose")


@register("exp5-2wp-noaux")
def exp5_2wp_noaux() -> Scenario:
    """Experiment 5(b) without its hand-set auxiliary pose: the bay's pose (0, -5, pi/2) only."""
    return Scenario("exp5-2wp-noaux", Mission([0, 2, 0, 0], [[0, -5, math.pi / 2, 0]]),
                    obstacle_points=exp5_points(), time_limit_s=60.0,
                    description="reverse parking, experiment 5(b) without the auxiliary pose")
