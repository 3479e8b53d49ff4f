"""Online waypoint selection: the setpoint TSHC plans towards, chosen by rules at every step.

The paper places auxiliary setpoints by hand (experiment 3(b)'s in the left lane, experiment 5's
pose in front of the bay) and names their online selection "guided by traffic rules and
geometric consideration" as future work.  ``PlannerConfig.waypoint_selection = "rules"`` lets the
NN sampler (:class:`nnsample.nn.planner.NNPlanner`) replace the mission's active waypoint by a
setpoint that :class:`RuleSelector` derives from what the planner knows at that step: the
mission's waypoints, the perceived obstacle points (4-D: x, y, heading, speed, extrapolated at
constant velocity like the planner does) and the road's bound segments
(:attr:`nnsample.planning.Observation.road_bounds`).  Nothing depends on a scenario's name or on
coordinates of the paper's experiments; the mission, its success and the closed loop's waypoint
switching stay the mission's own.  ``"off"`` (the default) leaves the active waypoint as it is.

The rules, checked in this order for the active mission waypoint g = [x, y, phi, v]:

1. **Bay approach** (geometry of the static points).  In g's frame (s along its heading, l to the
   left) the *corridor* is |l| < w/2 + 0.5 m (w the chassis width).  g is in a *bay* when, along
   the axis, the corridor is closed on one side within the chassis' overhang there plus 2 m (a
   back wall) and free for longer on the other (the open side), and static points flank the
   corridor on the open side (|l| between the corridor's half-width and that plus w): the
   *mouth* is the farthest flanking point along the open side, short of the wall across the
   opening.  The setpoint is the pose on g's axis, with g's heading and speed, whose chassis lies
   just outside the bay: its edge towards the bay on the mouth line.  It is tracked until the
   vehicle reaches it within the mission's tolerances (the closed loop's own test), then g.  It
   is skipped when the vehicle is already in the corridor between that pose and g with g's
   heading, or when the pose's chassis would contain a point.
2. **Overtaking** (traffic rules on a road, right-hand traffic).  The road frame is the direction
   of the nearest bound on the vehicle's right (oriented with g's heading); g is taken as the
   centre of its lane, so the lane width is twice g's distance to the right bound, and the left
   lane is one lane width to the left of g's lane when it fits between the bounds (stay on the
   road).  Every perceived point that is not on a road bound is extrapolated at constant
   velocity over the horizon (H T_s); the vehicle is predicted along the road at its current
   speed.  The lane is *blocked* when a point ahead of the vehicle's rear edge enters the
   vehicle's path (|l - l_lane| < w/2 + 0.5 m) while its longitudinal position lies between the
   predicted vehicle's rear and front edges, at some step of the horizon.  Then, if the left lane
   is free of such encounters until the blocking points will have passed (plus 2 s), the
   *lane-change setpoint* is the left lane's centre at the vehicle's predicted position at the
   first encounter (the lane change is done when the vehicle gets there), with the road's
   heading and g's speed; once it is reached, the *hold* setpoint is the left lane's centre at the
   predicted position where the points will have passed.  Both are fixed when the encounter is
   first predicted.  As soon as no point blocks the lane any more (the vehicle has passed), the
   setpoint is g again: back to the lane (use the left lane only while overtaking).
3. Otherwise the setpoint is g.

The rules use the constants of :class:`RuleParams`.  :func:`replay_selection` recomputes the
setpoints of a recorded run from its states (the selector is deterministic), so the figures need
no extra columns in the step records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from nnsample.common import hostmath
from nnsample.planning.contract import Observation
from nnsample.world.collision import collides, halfplanes
from nnsample.world.features import Tolerances, reached
from nnsample.world.mission import Problem
from nnsample.world.model import VehicleParams

SELECTIONS = ("off", "rules")
MISSION, BAY = "mission", "bay_approach"
LANE_CHANGE, HOLD, RETURN = "lane_change", "hold_left", "return"
RULES = (MISSION, BAY, LANE_CHANGE, HOLD, RETURN)
ON_BOUND_M = 1e-6  # a perceived point this close to a road bound is a road-bound point


@dataclass(frozen=True)
class RuleParams:
    """The constants of the rules (metres, seconds): the lateral margin added to the chassis'
    half-width for the corridor a point blocks, the depth beyond the chassis' overhang within
    which a bay's closed end lies, the lateral reach of the points that flank a bay, and the time
    the left lane must stay free after the blocking points will have passed."""

    lateral_margin: float = 0.5
    bay_depth_margin: float = 2.0
    bay_flank_reach: float | None = None  # None: the chassis width
    free_after_s: float = 2.0


@dataclass(frozen=True)
class Setpoint:
    """The goal TSHC plans towards at one step and the rule that chose it (:data:`RULES`)."""

    goal: np.ndarray
    rule: str


def check_selection(value: object) -> str:
    """``value`` if it names a waypoint selection (:data:`SELECTIONS`), else ValueError."""
    if not isinstance(value, str) or value not in SELECTIONS:
        raise ValueError(f"PlannerConfig.waypoint_selection must be one of {SELECTIONS}, got "
                         f"{value!r}")
    return value


# --- geometry -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Chassis:
    """The chassis' extents from the CoG: ``front`` and ``rear`` edges (m, both positive) and its
    ``width``."""

    front: float
    rear: float
    width: float

    @classmethod
    def of(cls, vehicle: VehicleParams) -> Chassis:
        p = np.asarray(vehicle.chassis, dtype=float)
        return cls(float(p[:, 0].max()), float(-p[:, 0].min()), float(2 * np.abs(p[:, 1]).max()))


def _frame(phi: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors along heading ``phi`` and to its left."""
    c, s = float(hostmath.cos(phi)), float(hostmath.sin(phi))
    return np.array([c, s]), np.array([-s, c])


def _segment_distance(xy: np.ndarray, seg: np.ndarray) -> np.ndarray:
    a, b = seg[:2], seg[2:]
    e = b - a
    t = np.clip(((xy - a) @ e) / float(e @ e), 0.0, 1.0)
    return np.hypot(*(xy - (a + t[:, None] * e)).T)


def off_road_points(points: np.ndarray, road_bounds: np.ndarray | None) -> np.ndarray:
    """The perceived points that are not on a road bound (the road itself is known)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 4)
    if road_bounds is None or len(pts) == 0:
        return pts
    on = np.zeros(len(pts), dtype=bool)
    for seg in np.asarray(road_bounds, dtype=float):
        on |= _segment_distance(pts[:, :2], seg) < ON_BOUND_M
    return pts[~on]


def predict(points: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Points ``(M, 4)`` at constant velocity at ``times`` (K,): positions ``(K, M, 2)``."""
    pts = np.asarray(points, dtype=float).reshape(-1, 4)
    vel = np.column_stack([pts[:, 3] * hostmath.cos(pts[:, 2]),
                           pts[:, 3] * hostmath.sin(pts[:, 2])]) if len(pts) else np.zeros((0, 2))
    return pts[None, :, :2] + np.asarray(times, dtype=float)[:, None, None] * vel[None]


def bay_pose(goal: np.ndarray, static_xy: np.ndarray, vehicle: VehicleParams = VehicleParams(),
             params: RuleParams = RuleParams()) -> np.ndarray | None:
    """Rule 1: the pose in front of the bay that ``goal`` lies in, or None when it lies in none
    (module docstring).  ``static_xy``: the static points' positions ``(N, 2)``."""
    g = np.asarray(goal, dtype=float)
    xy = np.asarray(static_xy, dtype=float).reshape(-1, 2)
    if len(xy) == 0:
        return None
    ch = Chassis.of(vehicle)
    u, n = _frame(float(g[2]))
    s, lat = (xy - g[:2]) @ u, (xy - g[:2]) @ n
    half = ch.width / 2 + params.lateral_margin
    reach = ch.width if params.bay_flank_reach is None else params.bay_flank_reach
    corridor = np.abs(lat) < half
    free = {d: float(np.min(d * s[corridor & (d * s > 0)], initial=math.inf)) for d in (1, -1)}
    edge = {1: ch.front, -1: ch.rear}  # the goal pose's overhang towards +s and -s
    for d in (1, -1):  # d: the open side
        closed = free[-d]
        if not (closed <= edge[-d] + params.bay_depth_margin and free[d] > closed):
            continue
        along = d * s
        flank = ((np.abs(lat) >= half) & (np.abs(lat) <= half + reach) & (along >= 0)
                 & (along < free[d] - params.lateral_margin))
        if not flank.any():
            continue
        depth = float(along[flank].max()) + edge[-d]  # the edge towards the bay on the mouth
        if depth + edge[d] >= free[d]:  # no room in front of the mouth
            continue
        pose = np.array([g[0] + d * depth * u[0], g[1] + d * depth * u[1], g[2], g[3]])
        # to the nanometre (+ 0.0: no -0.0): 5 cos(pi/2) = 3e-16 m is a float32 of its own, and
        # the IEEE kernels would plan towards it, not towards the geometry's 0
        pose[:2] = np.round(pose[:2], 9) + 0.0
        if collides(pose[:3], xy, halfplanes(vehicle.chassis)).any():
            return None
        return pose
    return None


@dataclass(frozen=True)
class RoadFrame:
    """A straight piece of road around the vehicle: ``origin`` (the vehicle's position), the
    unit direction ``u`` and its left normal ``n``, the lateral positions of the right and left
    bounds, of the mission lane's centre (``lane``) and the lane ``width``."""

    origin: np.ndarray
    u: np.ndarray
    n: np.ndarray
    right: float
    left: float
    lane: float
    width: float

    @property
    def heading(self) -> float:
        return math.atan2(float(self.u[1]), float(self.u[0]))

    @property
    def left_lane(self) -> float | None:
        """The lateral position of the left lane's centre, None when it does not fit."""
        c = self.lane + self.width
        return c if c + self.width / 2 <= self.left + 1e-9 else None

    def to_road(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = np.asarray(xy, dtype=float) - self.origin
        return d @ self.u, d @ self.n

    def to_world(self, s: float, lat: float) -> np.ndarray:
        return self.origin + s * self.u + lat * self.n


def road_frame(road_bounds: np.ndarray | None, z: np.ndarray, goal: np.ndarray,
               vehicle: VehicleParams = VehicleParams()) -> RoadFrame | None:
    """The road frame at the vehicle (module docstring, rule 2), None without a road, without
    bounds on both sides roughly parallel to the goal's heading, or with a lane narrower than the
    chassis."""
    if road_bounds is None or len(road_bounds) == 0:
        return None
    p = np.asarray(z[:2], dtype=float)
    ug, _ = _frame(float(goal[2]))
    right = left = None
    for seg in np.asarray(road_bounds, dtype=float):
        e = seg[2:] - seg[:2]
        length = float(np.hypot(*e))
        u = e / length
        if u @ ug < 0:
            u = -u
        if u @ ug < math.cos(math.radians(30)):
            continue
        t = float((p - seg[:2]) @ (e / length))
        if not -1e-9 <= t <= length + 1e-9:
            continue
        n = np.array([-u[1], u[0]])
        lat = float((seg[:2] - p) @ n)
        if lat < 0 and (right is None or lat > right[0]):
            right = (lat, u)
        elif lat > 0 and (left is None or lat < left[0]):
            left = (lat, u)
    if right is None or left is None:
        return None
    u = right[1]
    n = np.array([-u[1], u[0]])
    lane = float((np.asarray(goal[:2], dtype=float) - p) @ n)
    width = 2 * (lane - right[0])
    if not (width > Chassis.of(vehicle).width and lane < left[0]):
        return None
    return RoadFrame(p, u, n, right[0], left[0], lane, width)


def encounters(frame: RoadFrame, v: float, points: np.ndarray, lane: float, times: np.ndarray,
               chassis: Chassis, half: float) -> np.ndarray:
    """Per time in ``times``: does a point (ahead of the vehicle's rear edge now) lie in the
    vehicle's path in lane ``lane`` between the rear and front edges of the vehicle predicted
    at speed ``v`` along the road?"""
    pts = np.asarray(points, dtype=float).reshape(-1, 4)
    if len(pts) == 0:
        return np.zeros(len(times), dtype=bool)
    s0, _ = frame.to_road(pts[:, :2])
    ahead = s0 > -chassis.rear
    xy = predict(pts[ahead], times)  # (K, M, 2)
    s, lat = frame.to_road(xy)
    rel = s - v * np.asarray(times)[:, None]
    hit = (np.abs(lat - lane) < half) & (rel > -chassis.rear) & (rel < chassis.front)
    return hit.any(axis=1)


# --- the selector ---------------------------------------------------------------------------------
@dataclass
class _Overtake:
    setpoint: np.ndarray  # on the left lane
    phase: str = "lane_change"  # LANE_CHANGE, HOLD, RETURN


@dataclass
class RuleSelector:
    """The rules of the module docstring for one run: ``select(obs)`` once per control step, in
    order (it keeps the latched setpoints of the active waypoint)."""

    problem: Problem
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    horizon: int = 200
    params: RuleParams = field(default_factory=RuleParams)

    def __post_init__(self) -> None:
        self.chassis = Chassis.of(self.vehicle)
        self.times = np.arange(self.horizon + 1) * self.problem.ts
        self._wp: int | None = None
        self._bay: np.ndarray | None = None
        self._bay_done = False
        self._overtake: _Overtake | None = None

    @property
    def tolerances(self) -> Tolerances:
        return self.problem.tolerances

    def select(self, obs: Observation) -> Setpoint:
        """The setpoint for observation ``obs`` (module docstring)."""
        g = np.asarray(obs.goal, dtype=float)
        z = np.asarray(obs.z, dtype=float)
        if obs.waypoint != self._wp:  # a new active waypoint: its own rules, nothing latched
            self._wp, self._bay, self._bay_done, self._overtake = obs.waypoint, None, False, None
        if self._bay is None and not self._bay_done:  # derived once the bay is perceived
            pts = np.asarray(obs.points, dtype=float).reshape(-1, 4)
            static = off_road_points(pts[pts[:, 3] == 0.0], obs.road_bounds)
            self._bay = bay_pose(g, static[:, :2], self.vehicle, self.params)
            if self._bay is not None and self._in_approach(z, g):
                self._bay_done = True
        if self._bay is not None and not self._bay_done:
            if bool(reached(z, self._bay, self.tolerances)):
                self._bay_done = True
            else:
                return Setpoint(self._bay, BAY)
        return self._overtaking(obs, z, g)

    def _in_approach(self, z: np.ndarray, g: np.ndarray) -> bool:
        """Is the vehicle already between the bay pose and the goal, with the goal's heading?"""
        u, n = _frame(float(g[2]))
        d = self._bay[:2] - g[:2]
        depth = float(np.hypot(*d))
        rel = z[:2] - g[:2]
        along = float(rel @ d) / depth if depth > 0 else 0.0
        half = self.chassis.width / 2 + self.params.lateral_margin
        dphi = abs(math.remainder(float(z[2] - g[2]), 2 * math.pi))
        return (abs(float(rel @ n)) < half and -self.tolerances.xi <= along <= depth
                and dphi <= self.tolerances.phi)

    def _overtaking(self, obs: Observation, z: np.ndarray, g: np.ndarray) -> Setpoint:
        frame = road_frame(obs.road_bounds, z, g, self.vehicle)
        if frame is None:
            self._overtake = None
            return Setpoint(g, MISSION)
        pts = off_road_points(obs.points, obs.road_bounds)
        half = min(self.chassis.width / 2 + self.params.lateral_margin, frame.width / 2)
        v = float(z[3])
        hits = encounters(frame, v, pts, frame.lane, self.times, self.chassis, half)
        if not hits.any():  # nothing blocks the lane (any more): back to the mission's waypoint
            self._overtake = None
            return Setpoint(g, MISSION)
        left = frame.left_lane
        if left is None:
            self._overtake = None
            return Setpoint(g, MISSION)
        k_meet = int(np.argmax(hits))
        if self._overtake is None:
            k_pass = min(int(len(hits) - np.argmax(hits[::-1])), len(hits) - 1)
            free_until = self.times[k_pass] + self.params.free_after_s
            in_left = encounters(frame, v, pts, left, self.times, self.chassis, half)
            if in_left[self.times <= free_until].any():
                return Setpoint(g, MISSION)  # no overtaking into traffic on the left lane
            self._overtake = _Overtake(self._on_left(frame, v, k_meet, left, g))
        ot = self._overtake
        tol = self.tolerances.xi
        if ot.phase == LANE_CHANGE and (bool(reached(z, ot.setpoint, self.tolerances))
                                        or frame.to_road(ot.setpoint[:2])[0] < -tol):
            ot.phase = HOLD  # reached, or driven past: hold the left lane until alongside
        if ot.phase == HOLD:
            if k_meet == 0:
                ot.phase = RETURN  # alongside: back towards the lane, clear of the points
            elif frame.to_road(ot.setpoint[:2])[0] < -tol:
                ot.setpoint = self._on_left(frame, v, k_meet, left, g)
        return Setpoint(g if ot.phase == RETURN else ot.setpoint, ot.phase)

    def _on_left(self, frame: RoadFrame, v: float, k: int, left: float,
                 g: np.ndarray) -> np.ndarray:
        """The setpoint on the left lane's centre where the vehicle is predicted at step ``k``."""
        xy = frame.to_world(v * float(self.times[k]), left)
        return np.array([xy[0], xy[1], frame.heading, g[3]])


def make_selector(selection: str, problem: Problem, vehicle: VehicleParams,
                  horizon: int) -> RuleSelector | None:
    """The selector ``PlannerConfig.waypoint_selection`` names (None for ``"off"``)."""
    if check_selection(selection) == "off":
        return None
    return RuleSelector(problem, vehicle, horizon)


def replay_selection(scenario, steps: pd.DataFrame, horizon: int = 200) -> pd.DataFrame:
    """The setpoints :class:`RuleSelector` chose at every control step of a recorded run of
    ``scenario`` (its step records ``steps``): the observations are rebuilt from the records as
    the closed loop built them.  Columns: step, t, goal_x, goal_y, goal_phi, goal_v, rule."""
    problem = scenario.problem
    vp = scenario.vehicle
    sel = RuleSelector(problem, vp, horizon)
    st = steps.iloc[:-1] if len(steps) and np.isnan(steps["a0"].iloc[-1]) else steps
    z = st[["x", "y", "phi", "v"]].to_numpy(dtype=float)
    a = st[["a0", "a1"]].to_numpy(dtype=float)
    wp = st["waypoint"].to_numpy(dtype=int)
    rows = []
    for k in range(len(st)):
        a_prev = np.array([0.0, vp.a_idle]) if k == 0 else a[k - 1]
        obs = Observation(k, z[k], a_prev, int(wp[k]), problem.waypoints[wp[k]],
                          scenario.perceive(z[k], k * problem.ts), scenario.road_bounds)
        sp = sel.select(obs)
        rows.append(dict(step=k, t=k * problem.ts, goal_x=sp.goal[0], goal_y=sp.goal[1],
                         goal_phi=sp.goal[2], goal_v=sp.goal[3], rule=sp.rule))
    return pd.DataFrame(rows)
