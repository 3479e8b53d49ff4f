"""CommonRoad scenarios (format 2020a and later) as nnsample scenarios, read with ``commonroad-io``.

``from_commonroad(path, planning_problem_id=None)`` returns a :class:`~nnsample.world.mission.Scenario`
whose ``world`` is a :class:`CommonRoadWorld`; ``scenarios.get("commonroad:FILE[:PROBLEM]")``
calls it.  The file is read by ``commonroad-io`` (the format's own library, optional extra
``commonroad``); nothing here parses the scenario's XML (only an unreadable file is looked at
with ElementTree, to name the element that broke it).

**The world.**  Each obstacle's shape (rectangle, polygon, circle, or a shape group of them) is
sampled along its boundary, every vertex kept and each edge split so that neighbouring points are
at most ``CommonRoadPerception.spacing`` apart (1.9 m, under the 2 m chassis width, as the road
bounds of experiment 3; a circle gets chords of at most that length).  At simulation time ``t``
the points sit on the obstacle's recorded state (static obstacles: their initial state); each
point carries the obstacle's heading and speed at ``t`` (``(x, y, heading, speed)``, as the
paper's perception), and the planner extrapolates them at constant velocity.  A dynamic obstacle
exists from its initial time step to the last step of its trajectory (CommonRoad's occupancy).
The road is the union of the lanelet polygons (closed by 5 cm, so that lanelets that nearly meet
leave no slivers); its outer boundary and its holes are sampled at the same spacing, and the
vehicle perceives the boundary points within ``road_range`` (30 m) of its centre of gravity.

**The problem.**  The planning problem's initial state is the start; its time step is ``t = 0``.
The first goal state becomes the one waypoint ``[x, y, phi, v]``, its tolerances and, for a
goal velocity ``[lo, 0]``, the standstill rule (``Scenario.standstill``), as
:mod:`nnsample.world.commonroad_goal` maps them: the waypoint on the route planner's reference
path at the nearest point where the planner's tolerance box lies inside the goal region, the
orientation and velocity intervals whole (middle, half-width), the lanes followed where the
goal has no position.

Success is CommonRoad's own test: the run ends successfully at the first state (its centre of
gravity, heading, speed and time step) for which ``GoalRegion.is_reached`` holds -- that test
includes the goal's time interval -- and fails when the interval's last step passes (the
scenario's ``time_limit_s``).  Reaching the waypoint itself ends nothing: the planner keeps
tracking it.

**Time.**  ``dt`` comes from the scenario; the planner runs at ``T_s = 0.1 s``.  Where ``dt``
differs, obstacles are resampled at the control times by linear interpolation between their
recorded steps (position, unwrapped heading, speed), and the goal test gets the fractional time
step ``t / dt`` (an integer, hence exactly CommonRoad's, where ``dt = T_s``).

**Verification** (:meth:`CommonRoadWorld.verify`) uses ``commonroad-drivability-checker``
against the real shapes, not the points: its collision checker of the scenario (every obstacle's
occupancy at every time step) against the chassis at the recorded steps; between the steps the
chassis and every obstacle (at interpolated states) at sub-steps so dense that no point of
either moves more than 5 cm; and whether the chassis stays on the road (the drivability checker's
road polygon, enclosure of the chassis at every step and sub-step).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nnsample.common.validation import check_positive
from nnsample.world.commonroad_goal import goal_mapping, shapely_of
from nnsample.world.features import Tolerances, wrap_angle
from nnsample.world.mission import Mission, Scenario
from nnsample.world.model import VehicleParams, chassis_world

CLOSING_M = 0.05  # lanelet polygons are closed by this much before their union is taken
SHAPE_TAGS = ("rectangle", "circle", "polygon")  # a <shape> of several of them is a shape group


@dataclass(frozen=True)
class CommonRoadPerception:
    """How a CommonRoad world is perceived as 4-D points (see the module docstring).

    ``spacing``: the largest distance between neighbouring points on a shape's or the road's
    boundary (under the 2 m chassis width, so the car cannot slip between two points);
    ``road_range``: road-boundary points within this distance of the vehicle are perceived."""

    spacing: float = 1.9
    road_range: float = 30.0

    def __post_init__(self) -> None:
        check_positive("CommonRoadPerception.spacing", self.spacing)
        check_positive("CommonRoadPerception.road_range", self.road_range)
        if self.spacing >= 2.0:
            raise ValueError(f"CommonRoadPerception.spacing must be < 2 m (the chassis width), got "
                             f"{self.spacing!r}")


# ----------------------------------------------------------------------------- reading
def _import():
    try:
        from commonroad.common.file_reader import CommonRoadFileReader
    except ImportError:
        raise RuntimeError("CommonRoad scenarios need commonroad-io: pip install -e '.[commonroad]'"
                           ) from None
    return CommonRoadFileReader


def _diagnose(path: Path, exc: Exception) -> str:
    """A one-line reason why commonroad-io could not read ``path``, naming the element."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        return f"{path}: not a well-formed CommonRoad XML file ({err})"
    if root.tag != "commonRoad":
        return f"{path}: the root element is <{root.tag}>, not <commonRoad>"
    for obs in root:
        shape = obs.find("shape")
        for child in [] if shape is None else list(shape):
            if child.tag not in SHAPE_TAGS:
                return (f"{path}: <{obs.tag} id=\"{obs.get('id')}\"> has an unknown shape type "
                        f"<{child.tag}> (known: {', '.join(SHAPE_TAGS)}, several of them: a group)")
    return f"{path}: commonroad-io cannot read it ({type(exc).__name__}: {exc})"


def read(path: str | Path) -> tuple[Any, Any]:
    """``(scenario, planning_problem_set)`` of a CommonRoad file; a ValueError naming the file
    (and the element) when it cannot be read."""
    reader = _import()
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"CommonRoad file {str(path)!r} does not exist")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return reader(str(path)).open()
    except Exception as exc:  # the reader raises anything from ParseError to AttributeError
        raise ValueError(_diagnose(path, exc)) from None


def pick_problem(path: Path, problems: Any, planning_problem_id: int | None) -> Any:
    """The planning problem ``planning_problem_id`` (or the file's only one)."""
    pd_ = problems.planning_problem_dict
    if not pd_:
        raise ValueError(f"{path}: the file has no planning problem (element <planningProblem>)")
    if planning_problem_id is None:
        if len(pd_) > 1:
            raise ValueError(f"{path}: the file has {len(pd_)} planning problems "
                             f"{sorted(pd_)}; name one (commonroad:FILE:ID)")
        return next(iter(pd_.values()))
    if isinstance(planning_problem_id, bool) or not isinstance(planning_problem_id,
                                                               (int, np.integer)):
        raise ValueError(f"planning_problem_id must be an integer, got {planning_problem_id!r}")
    if int(planning_problem_id) not in pd_:
        raise ValueError(f"{path}: no <planningProblem id=\"{planning_problem_id}\"> in the file "
                         f"(it has {sorted(pd_)})")
    return pd_[int(planning_problem_id)]


# ----------------------------------------------------------------------------- geometry
def _ring_points(ring: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along a closed ring (every vertex, edges split to at most ``spacing``) and the
    direction of the edge each lies on."""
    ring = np.asarray(ring, dtype=float)
    if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    pts, heads = [], []
    for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        e = b - a
        length = math.hypot(e[0], e[1])
        if length == 0.0:
            continue
        n = max(1, math.ceil(length / spacing - 1e-9))
        h = math.atan2(e[1], e[0])
        for j in range(n):
            pts.append(a + e * (j / n))
            heads.append(h)
    return np.array(pts).reshape(-1, 2), np.array(heads)


def _circle_points(center: np.ndarray, radius: float, spacing: float) -> np.ndarray:
    """Points on a circle, chords at most ``spacing`` (at least 4; its centre for radius 0)."""
    if radius <= 0.0:
        return np.asarray(center, float).reshape(1, 2)
    n = max(4, math.ceil(math.pi / math.asin(min(1.0, spacing / (2.0 * radius)))))
    ang = [2.0 * math.pi * j / n for j in range(n)]
    return np.array([[center[0] + radius * math.cos(a), center[1] + radius * math.sin(a)]
                     for a in ang])


def shape_points(shape: Any, spacing: float, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Boundary points (M, 2) of a commonroad-io shape in its own coordinates, and whether each
    turns with the obstacle (M,): commonroad-io places a circle by translating its centre only
    (``Circle.rotate_translate_local``), and so do the points on it."""
    from commonroad.geometry.shape import Circle, Polygon, Rectangle, ShapeGroup

    if isinstance(shape, ShapeGroup):
        parts = [shape_points(s, spacing, where) for s in shape.shapes]
        if not parts:
            return np.zeros((0, 2)), np.zeros(0, dtype=bool)
        return np.vstack([p for p, _ in parts]), np.concatenate([r for _, r in parts])
    if isinstance(shape, (Rectangle, Polygon)):
        p = _ring_points(shape.vertices, spacing)[0]
        return p, np.ones(len(p), dtype=bool)
    if isinstance(shape, Circle):
        p = _circle_points(np.asarray(shape.center, float), float(shape.radius), spacing)
        return p, np.zeros(len(p), dtype=bool)
    raise ValueError(f"{where}: unknown shape type {type(shape).__name__} (known: Rectangle, "
                     "Circle, Polygon, ShapeGroup)")


# ----------------------------------------------------------------------------- obstacles
@dataclass
class _Obstacle:
    """One obstacle: its local boundary points and its states at the recorded time steps."""

    obstacle_id: int
    dynamic: bool
    local: np.ndarray  # (M, 2) boundary points in the obstacle's frame
    turns: np.ndarray  # (M,) whether each point turns with the obstacle (not on circles)
    steps: np.ndarray  # (K,) time steps of the states
    xy: np.ndarray  # (K, 2)
    phi: np.ndarray  # (K,) unwrapped
    v: np.ndarray  # (K,)
    cr: Any  # the commonroad-io obstacle

    def state_at(self, step: float) -> tuple[np.ndarray, float, float] | None:
        """(position, heading, speed) at a (fractional) time step; None where it does not exist."""
        if not self.dynamic:
            return self.xy[0], float(self.phi[0]), 0.0
        if step < self.steps[0] - 1e-9 or step > self.steps[-1] + 1e-9:
            return None
        k = int(np.clip(np.searchsorted(self.steps, step, side="right") - 1, 0, len(self.steps) - 1))
        if k == len(self.steps) - 1 or step == self.steps[k]:
            return self.xy[k], float(self.phi[k]), float(self.v[k])
        f = (step - self.steps[k]) / (self.steps[k + 1] - self.steps[k])
        return ((1 - f) * self.xy[k] + f * self.xy[k + 1], float((1 - f) * self.phi[k] + f * self.phi[k + 1]),
                float((1 - f) * self.v[k] + f * self.v[k + 1]))

    def points_at(self, step: float) -> np.ndarray:
        st = self.state_at(step)
        if st is None:
            return np.zeros((0, 4))
        p, h, v = st
        c, s = math.cos(h), math.sin(h)
        lx, ly = self.local[:, 0], self.local[:, 1]
        x = p[0] + np.where(self.turns, c * lx - s * ly, lx)
        y = p[1] + np.where(self.turns, s * lx + c * ly, ly)
        return np.column_stack([x, y, np.full(len(x), h), np.full(len(x), v)])

    def shape_at(self, step: float) -> Any:
        """The commonroad-io shape at a time step: CommonRoad's own occupancy at integer steps,
        the shape placed at the interpolated state between them; None where it does not exist."""
        r = round(step)
        if abs(step - r) < 1e-9:
            occ = self.cr.occupancy_at_time(int(r)) if self.dynamic else self.cr.occupancy_at_time(
                self.cr.initial_state.time_step)
            return None if occ is None else occ.shape
        st = self.state_at(step)
        if st is None:
            return None
        return self.cr.obstacle_shape.rotate_translate_local(np.asarray(st[0], float), st[1])


def _obstacle(path: Path, obs: Any, spacing: float, dt: float) -> _Obstacle:
    from commonroad.prediction.prediction import TrajectoryPrediction
    from commonroad.scenario.obstacle import DynamicObstacle, StaticObstacle

    kind = "dynamicObstacle" if isinstance(obs, DynamicObstacle) else "staticObstacle"
    where = f"{path}: <{kind} id=\"{obs.obstacle_id}\">"
    if not isinstance(obs, (DynamicObstacle, StaticObstacle)):
        raise ValueError(f"{where}: obstacles of type {type(obs).__name__} are not supported")
    local, turns = shape_points(obs.obstacle_shape, spacing, where)
    states = [obs.initial_state]
    if isinstance(obs, DynamicObstacle):
        if obs.prediction is not None and not isinstance(obs.prediction, TrajectoryPrediction):
            raise ValueError(f"{where}: a {type(obs.prediction).__name__} has no states to place "
                             "the points on (only trajectory predictions are supported)")
        if obs.prediction is not None:
            states += list(obs.prediction.trajectory.state_list)
    for s in states:  # an uncertain state (a set of positions or angles) has no one place to
        # put the points: refused, naming it, as set-based predictions are
        for name in ("position", "orientation", "velocity"):
            val = getattr(s, name, None)
            if val is not None and not isinstance(val, (int, float, np.ndarray, np.number)):
                raise ValueError(f"{where}: the state at time step {s.time_step} has an uncertain "
                                 f"{name} (a {type(val).__name__}); only exact states are supported")
    steps = np.array([float(s.time_step) for s in states])
    xy = np.array([np.asarray(s.position, float) for s in states]).reshape(-1, 2)
    phi = np.unwrap([float(getattr(s, "orientation", 0.0) or 0.0) for s in states])
    if isinstance(obs, DynamicObstacle):
        v = np.array([getattr(s, "velocity", None) for s in states], dtype=object)
        if any(x is None for x in v):  # no recorded speed: from the positions
            d = np.hypot(*np.gradient(xy, axis=0).T) / dt if len(xy) > 1 else np.zeros(1)
            v = np.where([x is None for x in v], d, v)
        v = v.astype(float)
    else:
        v = np.zeros(1)
    return _Obstacle(int(obs.obstacle_id), isinstance(obs, DynamicObstacle), local, turns, steps, xy,
                     phi, v, obs)


# ----------------------------------------------------------------------------- the world
class CommonRoadWorld:
    """A CommonRoad scenario as the planner perceives it and as the verifier checks it."""

    success_reason = "goal region reached (GoalRegion.is_reached)"

    def __init__(self, path: Path, cr_scenario: Any, problem: Any,
                 perception: CommonRoadPerception) -> None:
        from shapely.ops import unary_union

        self.path = Path(path)
        self.cr = cr_scenario
        self.problem = problem
        self.perception = perception
        self.dt = float(cr_scenario.dt)
        self.t0_step = int(problem.initial_state.time_step)
        self.obstacles = [_obstacle(self.path, o, perception.spacing, self.dt)
                          for o in (*cr_scenario.static_obstacles, *cr_scenario.dynamic_obstacles)]
        lanelets = cr_scenario.lanelet_network.lanelets
        if not lanelets:
            raise ValueError(f"{self.path}: the lanelet network has no <lanelet>: no road")
        polys = [lan.polygon.shapely_object for lan in lanelets]
        self.road = unary_union([p.buffer(CLOSING_M) for p in polys]).buffer(-CLOSING_M)
        pts, heads = [], []
        for g in getattr(self.road, "geoms", [self.road]):
            for ring in (g.exterior, *g.interiors):
                p, h = _ring_points(np.asarray(ring.coords), perception.spacing)
                pts.append(p)
                heads.append(h)
        p, h = np.vstack(pts), np.concatenate(heads)
        self.road_pts = np.column_stack([p, h, np.zeros(len(p))])

    # -- time
    def step_of(self, t: float) -> float:
        """The scenario's (fractional) time step at simulation time ``t`` (integer where it is
        one up to 1e-9, as CommonRoad's steps are when ``dt = T_s``)."""
        s = self.t0_step + t / self.dt
        r = round(s)
        return float(r) if abs(s - r) < 1e-9 else s

    # -- perception
    def points(self, t: float) -> np.ndarray:
        """Every obstacle's boundary points at time ``t`` (N, 4): x, y, heading, speed."""
        s = self.step_of(t)
        parts = [o.points_at(s) for o in self.obstacles]
        return np.vstack(parts).reshape(-1, 4) if parts else np.zeros((0, 4))

    def road_points(self, z: np.ndarray) -> np.ndarray:
        """Road-boundary points within ``road_range`` of the vehicle at ``z`` (static)."""
        d = np.hypot(self.road_pts[:, 0] - z[0], self.road_pts[:, 1] - z[1])
        return self.road_pts[d <= self.perception.road_range]

    def perceive(self, z: np.ndarray, t: float) -> np.ndarray:
        return np.vstack([self.points(t), self.road_points(z)]).reshape(-1, 4)

    # -- the goal
    def cr_state(self, z: np.ndarray, t: float) -> Any:
        from commonroad.scenario.state import CustomState

        s = self.step_of(t)
        return CustomState(position=np.array([float(z[0]), float(z[1])]),
                           orientation=float(wrap_angle(float(z[2]))), velocity=float(z[3]),
                           time_step=int(s) if s == int(s) else s)

    def goal_reached(self, z: np.ndarray, t: float) -> bool:
        """CommonRoad's own test, ``GoalRegion.is_reached`` (time interval included)."""
        return bool(self.problem.goal.is_reached(self.cr_state(z, t)))

    def goal_misses(self, z: np.ndarray, t: float) -> list[str]:
        """What of the first goal state the state at ``t`` misses: some of ``time_step``,
        ``position``, ``orientation``, ``velocity`` (empty where it is reached) -- to say why a
        run failed."""
        st, goal = self.cr_state(z, t), self.problem.goal.state_list[0]
        miss = []
        if not goal.time_step.contains(st.time_step):
            miss.append("time_step")
        if getattr(goal, "position", None) is not None and not goal.position.contains_point(
                st.position):
            miss.append("position")
        for name in ("orientation", "velocity"):
            iv = getattr(goal, name, None)
            if iv is not None and not iv.contains(float(getattr(st, name))):
                miss.append(name)
        return miss

    # -- real shapes
    def shapes_at(self, t: float) -> list[tuple[int, Any]]:
        """(obstacle id, commonroad-io shape) of every obstacle that exists at time ``t``."""
        s = self.step_of(t)
        out = []
        for o in self.obstacles:
            sh = o.shape_at(s)
            if sh is not None:
                out.append((o.obstacle_id, sh))
        return out

    def contact(self, pose: np.ndarray, t: float, vehicle: VehicleParams
                ) -> tuple[float, bool, bool]:
        """The chassis at ``pose`` and time ``t`` against the real shapes (shapely): (clearance to
        the nearest obstacle or the road's edge, overlaps an obstacle, leaves the road)."""
        from shapely.geometry import Polygon as SPolygon

        poly = SPolygon(chassis_world(np.asarray(pose, float), vehicle))
        clear, hit = math.inf, False
        for _oid, sh in self.shapes_at(t):
            g = shapely_of(sh)
            clear = min(clear, poly.distance(g))
            hit |= poly.intersects(g) and not poly.touches(g)
        off = not self.road.contains(poly)
        clear = min(clear, 0.0 if off else poly.distance(self.road.boundary))
        return clear, hit, off

    # -- verification with the drivability checker
    def verify(self, z: np.ndarray, vehicle: VehicleParams, ts: float = 0.1, max_gap: float = 0.05,
               margin_m: float = 0.0) -> tuple[bool, float, list[str]]:
        """(success by ``GoalRegion.is_reached``, min clearance, problems) for the recorded states
        ``z`` (K, 4) at ``t = k ts``; see the module docstring.  The min clearance (the chassis to
        the nearest real shape or the road's edge, at every step and sub-step) is what a run's
        safety margin is judged against (:func:`nnsample.world.verify.kept_margin`); the planner
        keeps its margin to the perceived boundary points, which lie up to
        ``CommonRoadPerception.spacing`` apart, so a run can keep it to the points and not to
        the shapes between them.  With ``margin_m > 0`` the clearance is refined to 1 mm where
        the sub-steps come within ``max_gap`` of the margin
        (:func:`nnsample.world.verify.refine_near_margin`)."""
        try:
            from commonroad_dc import pycrcc
            from commonroad_dc.boundary import boundary
            from commonroad_dc.collision.collision_detection.pycrcc_collision_dispatch import (
                create_collision_checker,
                create_collision_object,
            )
            from commonroad_dc.collision.trajectory_queries import trajectory_queries as tq
        except ImportError:
            raise RuntimeError("verifying a CommonRoad run needs commonroad-drivability-checker: "
                               "pip install -e '.[commonroad]'") from None
        problems: list[str] = []
        success = any(self.goal_reached(z[k], k * ts) for k in range(1, len(z)))
        ch = np.asarray(vehicle.chassis, float)
        lo, hi = ch.min(axis=0), ch.max(axis=0)
        rx, ry = 0.5 * (hi - lo)
        off_c = 0.5 * (hi + lo)

        def obb(pose):
            c, s = math.cos(pose[2]), math.sin(pose[2])
            cx = pose[0] + c * off_c[0] - s * off_c[1]
            cy = pose[1] + s * off_c[0] + c * off_c[1]
            return pycrcc.RectOBB(rx, ry, float(pose[2]), cx, cy), np.array([cx, cy, pose[2]])

        # 1. the drivability checker's own collision checker at the scenario's time steps
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cc = create_collision_checker(self.cr)
            road_sg = boundary.create_road_polygons(self.cr, method="whole_polygon",
                                                    triangulate=False)
        t_end = (len(z) - 1) * ts
        n_steps = int(math.floor(t_end / self.dt + 1e-9))
        hit_steps = [self.t0_step + j for j in range(n_steps + 1)
                     if cc.time_slice(self.t0_step + j).collide(obb(_interp_pose(z, j * self.dt / ts))[0])]
        if hit_steps:
            problems.append(f"collision with an obstacle's occupancy at {len(hit_steps)} time "
                            f"step(s), first {hit_steps[0]} (drivability checker)")
        # 2. between the steps: chassis and obstacles at sub-steps, and the road at all of them
        reach_ev = float(np.max(np.hypot(ch[:, 0], ch[:, 1])))
        min_clear = math.inf
        road_traj, road_t = [], []
        hits: dict[int, list[float]] = {}
        at = np.full(len(z), math.inf)  # each interval's least sampled clearance (with its start)
        moves = np.zeros(len(z))
        for k in range(len(z)):
            nsub = 1
            if k + 1 < len(z):
                move = (math.hypot(*(z[k + 1, :2] - z[k, :2])) + abs(z[k + 1, 2] - z[k, 2]) * reach_ev)
                omove = self._obstacle_move(k * ts, (k + 1) * ts)
                moves[k] = move + omove  # the chassis' and the obstacles' motions add up
                move = max(move, omove)
                nsub = max(1, math.ceil(move / max_gap))
            for j in range(nsub):
                f = j / nsub
                pose = z[k, :3] if f == 0 else (1 - f) * z[k, :3] + f * z[k + 1, :3]
                t = (k + f) * ts
                box, centre = obb(pose)
                road_traj.append(centre)
                road_t.append(t)
                for oid, sh in self.shapes_at(t):
                    co = create_collision_object(sh)
                    if co.collide(box):
                        hits.setdefault(oid, []).append(t)
                clear, _hit, _off = self.contact(pose, t, vehicle)
                min_clear = min(min_clear, clear)
                at[k] = min(at[k], clear)
        if margin_m > 0 and len(z) > 1:
            from nnsample.world.verify import refine_near_margin

            min_clear = min(min_clear, refine_near_margin(
                lambda pose, t: self.contact(pose, t, vehicle)[0], z, ts,
                np.minimum(at[:-1], at[1:]), moves[:-1], margin_m, max_gap))
        for oid, ts_hit in hits.items():
            problems.append(f"collision with obstacle {oid} from t = {ts_hit[0]:.2f} s to "
                            f"{ts_hit[-1]:.2f} s (its shape at sub-steps, drivability checker)")
        first = tq.trajectory_enclosure_polygons_static(road_sg, rx, ry, road_traj)
        if first != -1:
            problems.append(f"leaves the road (drivability checker's road polygon) at "
                            f"t = {road_t[first]:.2f} s")
        uniq = list(dict.fromkeys(problems))
        return success, min_clear, uniq

    def _obstacle_move(self, t0: float, t1: float) -> float:
        """The farthest any obstacle's boundary point moves from ``t0`` to ``t1``."""
        s0, s1 = self.step_of(t0), self.step_of(t1)
        out = 0.0
        for o in self.obstacles:
            a, b = o.state_at(s0), o.state_at(s1)
            if a is None or b is None or not o.dynamic:
                continue
            r = float(np.max(np.hypot(o.local[:, 0], o.local[:, 1]))) if len(o.local) else 0.0
            out = max(out, math.hypot(*(b[0] - a[0])) + abs(b[1] - a[1]) * r)
        return out


def _interp_pose(z: np.ndarray, k: float) -> np.ndarray:
    """The pose at fractional record index ``k`` (linear in x, y, phi)."""
    i = int(min(math.floor(k + 1e-9), len(z) - 1))
    f = k - i
    if f <= 1e-9 or i + 1 >= len(z):
        return z[i, :3]
    return (1 - f) * z[i, :3] + f * z[i + 1, :3]


# ----------------------------------------------------------------------------- the scenario
def from_commonroad(path: str | Path, planning_problem_id: int | None = None,
                    perception: CommonRoadPerception | None = None,
                    vehicle: VehicleParams | None = None, name: str | None = None) -> Scenario:
    """A CommonRoad file's scenario and planning problem as a :class:`Scenario` (module
    docstring): the world moves along the recorded trajectories, success is
    ``GoalRegion.is_reached``."""
    perception = perception or CommonRoadPerception()
    if not isinstance(perception, CommonRoadPerception):
        raise ValueError(f"perception must be a CommonRoadPerception, got {perception!r}")
    path = Path(path)
    cr, problems = read(path)
    problem = pick_problem(path, problems, planning_problem_id)
    ist = problem.initial_state
    for field_name in ("position", "orientation", "velocity", "time_step"):
        if getattr(ist, field_name, None) is None:
            raise ValueError(f"{path}: <planningProblem id=\"{problem.planning_problem_id}\"> "
                             f"<initialState> has no {field_name}")
    world = CommonRoadWorld(path, cr, problem, perception)
    start = np.array([*np.asarray(ist.position, float), float(ist.orientation),
                      float(ist.velocity)])
    goal = goal_mapping(world, start)
    wp, tol, notes = goal.waypoint, goal.tolerances, list(goal.notes)
    last = max(float(g.time_step.end) for g in problem.goal.state_list)
    t_end = (last - world.t0_step) * world.dt
    if len(problem.goal.state_list) > 1:
        notes.append(f"{len(problem.goal.state_list)} goal states: the first is the waypoint, any "
                     "counts as success")
    if t_end <= 0:
        raise ValueError(f"{path}: <planningProblem id=\"{problem.planning_problem_id}\"> "
                         f"<goalState> <time> ends at step {last:g}, not after the start")
    if name is None:
        name = "commonroad-" + path.stem + ("" if planning_problem_id is None
                                            else f"-p{int(planning_problem_id)}")
    desc = (f"CommonRoad {path.stem}, planning problem {problem.planning_problem_id}: "
            f"{len(world.obstacles)} obstacles, dt = {world.dt:g} s"
            + ("; " + "; ".join(notes) if notes else ""))
    return Scenario(name, Mission(start, [wp]), vehicle=vehicle or VehicleParams(),
                    time_limit_s=t_end, world=world,
                    tolerances=None if tol == Tolerances() else tol, description=desc,
                    standstill=goal.standstill)
