"""Missions and scenarios: what a user builds in a notebook cell.

``Mission(start=[x, y, phi, v], waypoints=[[x, y, phi, v], ...])`` is step 1 of Algorithm 1.
``Scenario`` adds the obstacle points (4-D: x, y, heading, speed at t = 0, moving at constant
velocity -- the ground truth that both the planner's perception and the verifier use), optional
road bounds (segments perceived as points near the vehicle, see :class:`RoadPerception`), the
vehicle and a time limit after which a run ends with ``success = False``.

A scenario with a ``world`` (a CommonRoad scene, :mod:`nnsample.world.commonroad`) takes its
perception from it instead: ``world.perceive(z, t)`` gives the obstacle points at their recorded
state at time ``t`` and the road points near ``z``; ``world.goal_reached(z, t)`` is its success
test (:func:`nnsample.experiments.closed_loop.mission_step`).  Without a world nothing changes.

``scenario.problem`` is what a planner is asked (:class:`nnsample.world.mission.Problem`): the mission,
the tolerances (the scenario's, else the paper's), ``T_s`` and the time limit.  A scenario holds
no planner setting: what an experiment prescribes for the NN sampler (experiment 2's networks) is
part of the experiment (:func:`nnsample.world.scenarios.nn_config`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnsample.common import hostmath
from nnsample.common.validation import check_array, check_positive, check_positive_int
from nnsample.world.collision import collides, halfplanes
from nnsample.world.features import Tolerances
from nnsample.world.model import VehicleParams


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def _points(name: str, value) -> np.ndarray:
    if value is None:
        return np.zeros((0, 4))
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric (N, 4): x, y, heading, speed") from None
    if arr.size == 0:
        return np.zeros((0, 4))
    return check_array(name, arr, (None, 4))


@dataclass(frozen=True, eq=False)
class Problem:
    """Start ``[x, y, phi, v]``, waypoints ``(W, 4)`` tracked in order, their tolerances, the
    control period ``ts`` (s) and the time limit (s).  ``standstill``: the mission ends at rest
    inside the world's goal region (``Scenario.standstill``; the closed loop brakes there,
    whatever the planner)."""

    start: np.ndarray
    waypoints: np.ndarray
    tolerances: Tolerances
    ts: float
    time_limit_s: float
    standstill: bool = False

    @property
    def max_steps(self) -> int:
        """Control steps before the time limit ends a run."""
        import math

        return int(math.ceil(self.time_limit_s / self.ts - 1e-9))


@dataclass(frozen=True, eq=False)
class Mission:
    """Start state and the waypoints ``zeta = [x, y, phi, v]`` tracked in order.

    ``auxiliary`` lists the indices of waypoints that are auxiliary setpoints (experiment 3(b)'s
    setpoint in the left lane, experiment 5's (0, 0, pi/2)): the planner tracks them like any
    other; only the figures tell them apart (drawn unnumbered, as the paper hides them)."""

    start: np.ndarray
    waypoints: np.ndarray
    auxiliary: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        start = check_array("Mission.start", self.start, (4,))
        try:
            wps = np.asarray(self.waypoints, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"Mission.waypoints must be numeric, got {self.waypoints!r}") from None
        if wps.size == 0:
            raise ValueError(f"Mission.waypoints must hold at least one waypoint, got {self.waypoints!r}")
        if wps.ndim == 1:
            wps = wps[None]
        wps = check_array("Mission.waypoints", wps, (None, 4))
        object.__setattr__(self, "start", _frozen(start))
        object.__setattr__(self, "waypoints", _frozen(wps))
        try:
            aux = tuple(self.auxiliary)
        except TypeError:
            aux = None
        if aux is None or not all(isinstance(i, (int, np.integer)) and not isinstance(i, bool)
                                  and 0 <= i < len(wps) for i in aux):
            raise ValueError(f"Mission.auxiliary must be indices into the {len(wps)} waypoints, "
                             f"got {self.auxiliary!r}")
        aux = tuple(sorted({int(i) for i in aux}))
        object.__setattr__(self, "auxiliary", aux)


@dataclass(frozen=True)
class RoadPerception:
    """How road bounds are perceived as obstacle points (the paper does not say).

    For each bound segment the vehicle perceives ``points_per_bound`` static points spaced
    ``spacing`` metres apart, starting ``behind`` metres behind the vehicle's projection on the
    segment (clipped to the segment).  ``spacing < 2 m`` (the chassis width) so the car cannot slip
    between two points.
    """

    points_per_bound: int = 8
    spacing: float = 1.9
    behind: float = 1.0

    def __post_init__(self) -> None:
        check_positive_int("RoadPerception.points_per_bound", self.points_per_bound)
        check_positive("RoadPerception.spacing", self.spacing)
        if not math.isfinite(self.behind):
            raise ValueError(f"RoadPerception.behind must be finite, got {self.behind!r}")


@dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    mission: Mission
    obstacle_points: np.ndarray | None = None
    road_bounds: np.ndarray | None = None  # (K, 4): x0, y0, x1, y1 per segment
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    time_limit_s: float = 60.0
    perception: RoadPerception = field(default_factory=RoadPerception)
    hidden_points: np.ndarray | None = None  # real points the planner is not given (verifier only)
    description: str = ""
    world: Any = None  # time-varying obstacles, road and goal test (a CommonRoadWorld), or None
    tolerances: Tolerances | None = None  # goal tolerances this scenario prescribes (None: paper's)
    ts: float = 0.1  # the control period T_s (s)
    # the goal is a standstill (a CommonRoad goal velocity [lo, 0]; needs the world): once the
    # state where braking at the vehicle's limit ends lies in the world's goal position and
    # orientation set (its goal_misses), the closed loop brakes to v = 0 and its goal test
    # decides at rest (nnsample.experiments.closed_loop)
    standstill: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Scenario.name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.mission, Mission):
            raise ValueError(f"Scenario.mission must be a Mission, got {self.mission!r}")
        pts = _points("Scenario.obstacle_points", self.obstacle_points)
        object.__setattr__(self, "obstacle_points", _frozen(pts))
        hid = _points("Scenario.hidden_points", self.hidden_points)
        object.__setattr__(self, "hidden_points", _frozen(hid))
        rb = None
        if self.road_bounds is not None:
            rb = check_array("Scenario.road_bounds", self.road_bounds, (None, 4))
            lengths = np.hypot(rb[:, 2] - rb[:, 0], rb[:, 3] - rb[:, 1])
            if np.any(lengths <= 0):
                raise ValueError(f"Scenario.road_bounds has a zero-length segment: {rb.tolist()}")
            rb = _frozen(rb)
        object.__setattr__(self, "road_bounds", rb)
        check_positive("Scenario.time_limit_s", self.time_limit_s)
        check_positive("Scenario.ts", self.ts)
        if not isinstance(self.standstill, (bool, np.bool_)):
            raise ValueError(f"Scenario.standstill must be a bool, got {self.standstill!r}")
        if self.standstill and self.world is None:
            raise ValueError("Scenario.standstill=True needs a world whose goal test it stops in "
                             "(a CommonRoad scene); this scenario has none")
        if self.tolerances is not None and not isinstance(self.tolerances, Tolerances):
            raise ValueError(f"Scenario.tolerances must be a Tolerances, got {self.tolerances!r}")
        if self.world is not None and not all(callable(getattr(self.world, m, None)) for m in
                                              ("perceive", "points", "goal_reached")):
            raise ValueError(f"Scenario.world must have perceive, points and goal_reached, got "
                             f"{self.world!r}")
        if not isinstance(self.vehicle, VehicleParams):
            raise ValueError(f"Scenario.vehicle must be a VehicleParams, got {self.vehicle!r}")
        hp = halfplanes(self.vehicle.chassis)
        static = pts[pts[:, 3] == 0.0][:, :2]
        poses = np.vstack([self.mission.start[None], self.mission.waypoints])
        for k, pose in enumerate(poses):
            where = "Mission.start" if k == 0 else f"Mission.waypoints[{k - 1}]"
            if len(static) and collides(pose, static, hp).any():
                j = int(np.argmax(collides(pose, static, hp)))
                raise ValueError(
                    f"{where} = {pose.tolist()} puts the chassis on obstacle point "
                    f"{static[j].tolist()}"
                )

    @property
    def problem(self) -> Problem:
        """What is asked of a planner (:class:`nnsample.world.mission.Problem`); tolerances default to
        the paper's."""
        return Problem(self.mission.start, self.mission.waypoints,
                       self.tolerances if self.tolerances is not None else Tolerances(), self.ts,
                       self.time_limit_s, bool(self.standstill))

    @property
    def n_obstacle_points(self) -> int:
        """Points the planner perceives per step (moving/static points plus road-bound points)."""
        if self.world is not None:
            return len(self.world.perceive(self.mission.start, 0.0))
        nb = 0 if self.road_bounds is None else len(self.road_bounds)
        return len(self.obstacle_points) + nb * self.perception.points_per_bound

    def points_at(self, t: float, hidden: bool = False) -> np.ndarray:
        """The scenario's 4-D points at time ``t`` (constant-velocity ground truth); with
        ``hidden=True`` also the points the planner is not given.  With a world: its obstacle
        points at their recorded state at ``t``."""
        if self.world is not None:
            return self.world.points(t)
        p = np.array(self.obstacle_points)
        if hidden:
            p = np.vstack([p, self.hidden_points]).reshape(-1, 4)
        if len(p):
            p[:, 0] += t * p[:, 3] * hostmath.cos(p[:, 2])
            p[:, 1] += t * p[:, 3] * hostmath.sin(p[:, 2])
        return p

    def road_points(self, z: np.ndarray) -> np.ndarray:
        """Road-bound points perceived from state ``z`` (static, 4-D)."""
        if self.road_bounds is None:
            return np.zeros((0, 4))
        rp = self.perception
        out = []
        for x0, y0, x1, y1 in self.road_bounds:
            e = np.array([x1 - x0, y1 - y0])
            length = float(np.hypot(*e))
            u = e / length
            s0 = float((np.asarray(z[:2]) - [x0, y0]) @ u) - rp.behind
            s0 = min(max(s0, 0.0), max(length - rp.spacing * (rp.points_per_bound - 1), 0.0))
            s = np.minimum(s0 + rp.spacing * np.arange(rp.points_per_bound), length)
            heading = math.atan2(u[1], u[0])
            for si in s:
                out.append([x0 + si * u[0], y0 + si * u[1], heading, 0.0])
        return np.asarray(out)

    def perceive(self, z: np.ndarray, t: float) -> np.ndarray:
        """``m_t^ext``: every obstacle point the planner gets at time ``t`` in state ``z``."""
        if self.world is not None:
            return self.world.perceive(z, t)
        return np.vstack([self.points_at(t), self.road_points(z)]).reshape(-1, 4)

    def with_(self, **kw) -> Scenario:
        from dataclasses import replace

        return replace(self, **kw)
