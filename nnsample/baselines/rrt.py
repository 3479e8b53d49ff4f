"""RRT baselines on OMPL (issue 4): the paper's claims about RRT (experiment 1 section), measured.

The paper argues that RRT struggles where the NN sampler does not: the nearest-neighbour step needs
a distance metric, a Euclidean metric ignores the car's kinematics, a Dubins metric forbids reverse
driving and assumes instantaneous steering changes, and RRT paths are jagged.  This module runs the
planners robotics people use -- OMPL 2.0.1 (PyPI ``ompl``, nanobind bindings) -- behind the NN
sampler's planning contract: :func:`plan` takes a :class:`~nnsample.mission.Scenario`, a config and
a seed and returns an :class:`RRTResult` whose ``.steps`` frame has the columns of the closed loop
(``t, x, y, phi, v, a0, a1, waypoint``; CoG pose, as :func:`nnsample.closed_loop.simulate`).

**Planners and spaces.**

* geometric ``RRT``, ``RRTstar``, ``RRTConnect`` (``ompl.geometric``, OMPL's default settings:
  range 0.2 x the space's maximum extent, goal bias 0.05) on three state spaces:
  ``"se2"`` (SE(2), OMPL's weighted Euclidean metric: |dxy| + 0.5 |dphi|, straight-line
  interpolation), ``"dubins"`` (forward only) and ``"reedsshepp"`` (forward and reverse), with the
  turning radius ``R = (l_f + l_r) / tan(delta_max) = 2.98 m`` that follows from delta_max and the
  wheelbase.  In the paper's bicycle the *rear axle* moves exactly like a Dubins / Reeds-Shepp car
  (its speed is ``v``, its heading ``phi``, its curvature ``tan(delta) / (l_f + l_r)``; the CoG
  drifts by the slip angle beta), so the geometric planners plan the rear-axle pose
  ``(x - l_r cos phi, y - l_r sin phi, phi)`` and every check and output maps it back to the CoG.
  A waypoint is a :class:`ompl.base.GoalState` with threshold ``goal_threshold`` in the space's
  metric (well inside the paper's tolerances, which are checked afterwards).  Waypoints are
  planned in order, each segment from where the previous one ended.
* ``RRT`` on ``"control"`` (``ompl.control``): the RRT with no model mismatch.  The state is
  ``(x, y, phi)`` (SE(2), CoG) x ``(v, a0)`` -- the applied steering a[0] is carried in the state
  so that the rate limit can be enforced -- with ``|v| <= v_max_kmh`` and the compound metric
  ``|dxy| + 0.5 |dphi| + control_speed_weight |(dv, da0)|``.  Controls ``a in [-1, 1]^2``; the
  propagator is the paper's model, one forward-Euler step of :func:`nnsample.model.step` per
  ``T_s`` with ``a0 = clip(a_cmd0, a0_prev - 0.05, a0_prev + 0.05)``; a control is held for
  ``control_min_steps .. control_max_steps`` steps.  The goal is the paper's: every EV-aligned
  deviation (xi, eta, phi, v) within its tolerance (``distanceGoal`` is the normalised excess over
  the tolerances, 0 inside; its goal samples are the waypoint itself).

**Judged by the same geometry.**  A state is valid when the chassis polygon at the CoG pose
contains no obstacle point -- the half-planes ``halfplanes(VehicleParams().chassis)`` and the strict
inequality of :func:`nnsample.collision.collides` -- and the planned position lies in the planning
box (the mission's start, waypoints and obstacle points, ``margin_m`` around).  Inside OMPL's loop
the check is :meth:`ValidityChecker.colliding_cog`, the scalar transcription of ``collides`` (same
operations, same order: the same answer bit for bit, tested; a NumPy call per state would cost most
of the planning time).  OMPL checks motions every ``check_resolution_m``; afterwards the whole path
is re-checked with ``collides`` itself every ``verify_resolution_m`` (the control RRT at every Euler
step, as the NN sampler checks its rollouts) and a collision found there fails the run.

**Reproducible budgets.**  Budgets are iterations of the planner's main loop (OMPL evaluates the
termination condition once per iteration; we count the evaluations), never seconds, per waypoint
segment: by default 5000 for RRT and RRTConnect (they stop at the first solution), 500 for RRT*
(it keeps optimising to its budget; on the Dubins space OMPL warns that RRT* needs a symmetric
metric, which Dubins is not) and 30000 for the control RRT (:class:`RRTConfig`).  OMPL's RNG is
seeded per run with ``seed + 1`` (OMPL refuses 0) before any OMPL object
of that run is built, so every sampler and planner of the run draws from a seeded stream: the same
seed gives the same path, bit for bit (tested).  OMPL's log is silenced to warnings (it reports an
error when the RNG is re-seeded after a first run in the same process -- the seeds of the new
samplers are still taken from the re-seeded generator, which is what the reproducibility test
checks -- so that one call runs with the log off).

**Measures** (:func:`geometric_metrics`, :func:`control_metrics`): success (every waypoint reached
within the paper's tolerances, collision-free, within budget), planning time to the first solution
(wall clock, summed over the segments; includes the Python callbacks of the validity check),
iterations to the first solution, path length (CoG), cusps (direction reversals), the largest
curvature against ``tan(delta_max) / (l_f + l_r)`` and the steering rate the path implies when it
is driven at ``speed_kmh`` against ``delta_dot_max``, and for trajectories with controls (control
RRT, NN sampler) the jaggedness ``sum_t |a_t[0] - a_{t-1}[0]| + |a_t[1] - a_{t-1}[1]|`` per metre.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..collision import collides, halfplanes
from ..features import Tolerances, deviations, reached, wrap_angle
from ..mission import Scenario
from ..model import VehicleParams
from ..validation import check_positive, check_positive_int

GEOMETRIC_PLANNERS = ("RRT", "RRTstar", "RRTConnect")
GEOMETRIC_SPACES = ("se2", "dubins", "reedsshepp")
#: every (planner, space) this module runs; the control RRT is ("RRT", "control")
COMBINATIONS = tuple((p, s) for p in GEOMETRIC_PLANNERS for s in GEOMETRIC_SPACES) + (
    ("RRT", "control"),)
EXPERIMENTS = ("exp1", "exp5-3wp", "exp5-2wp")
SUMMARY_COLUMNS = ["planner", "space", "seed", "success", "plan_time_s", "iterations",
                   "path_len_m", "cusps", "max_curvature_ratio", "max_steer_rate_ratio",
                   "jaggedness", "iterations_total", "max_slip_deg", "reason"]
KMH = 1.0 / 3.6


@dataclass(frozen=True)
class RRTConfig:
    """Budgets and settings of the RRT baselines; the defaults are the committed full run."""

    iterations: int = 5000  #: RRT and RRTConnect: iterations per waypoint segment
    rrtstar_iterations: int = 500  #: RRT* (it optimises to its budget): per waypoint segment
    control_iterations: int = 30000  #: control RRT: iterations per waypoint segment
    goal_threshold: float = 0.05  #: geometric goal threshold, in the space's metric
    margin_m: float = 8.0  #: planning box: mission and obstacles, this much around
    check_resolution_m: float = 0.1  #: OMPL's motion-check spacing (geometric planners)
    verify_resolution_m: float = 0.02  #: re-check spacing of the finished path
    speed_kmh: float = 5.0  #: speed at which a geometric path's steering rate is judged
    ts: float = 0.1  #: T_s of the control RRT's propagator (the paper's)
    control_min_steps: int = 1
    control_max_steps: int = 10
    v_max_kmh: float = 30.0  #: |v| bound of the control RRT's state space
    control_speed_weight: float = 0.25  #: weight of (v, a0) in the control RRT's metric
    tolerances: Tolerances = field(default_factory=Tolerances)

    def __post_init__(self) -> None:
        for name in ("iterations", "rrtstar_iterations", "control_iterations", "control_min_steps",
                     "control_max_steps"):
            check_positive_int(f"RRTConfig.{name}", getattr(self, name))
        for name in ("goal_threshold", "margin_m", "check_resolution_m", "verify_resolution_m",
                     "speed_kmh", "ts", "v_max_kmh", "control_speed_weight"):
            check_positive(f"RRTConfig.{name}", getattr(self, name))
        if self.control_min_steps > self.control_max_steps:
            raise ValueError(
                f"RRTConfig.control_min_steps must be <= control_max_steps, got "
                f"{self.control_min_steps!r} > {self.control_max_steps!r}")
        if not isinstance(self.tolerances, Tolerances):
            raise ValueError(f"RRTConfig.tolerances must be a Tolerances, got {self.tolerances!r}")

    def with_(self, **kw) -> RRTConfig:
        return replace(self, **kw)


@dataclass
class RRTResult:
    """One run: the NN closed loop's ``SimResult`` fields plus the planner's measurements."""

    scenario: Scenario
    config: RRTConfig
    seed: int
    planner: str
    space: str
    success: bool
    reason: str
    steps: pd.DataFrame  #: t, x, y, phi, v, a0, a1, waypoint (CoG; see :func:`plan`)
    plan_time_s: float
    iterations: int  #: iterations to the first solution, summed over the segments
    iterations_total: int  #: iterations run (RRT* keeps optimising to its budget)
    metrics: dict[str, float]

    def summary_row(self) -> dict[str, Any]:
        row = dict(planner=self.planner, space=self.space, seed=self.seed, success=self.success,
                   plan_time_s=self.plan_time_s, iterations=self.iterations,
                   iterations_total=self.iterations_total, reason=self.reason)
        row.update(self.metrics)
        return {k: row.get(k, math.nan) for k in SUMMARY_COLUMNS}


# ----------------------------------------------------------------------------- OMPL
def _ompl():
    try:
        from ompl import base as ob
        from ompl import control as oc
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as e:  # pragma: no cover - depends on the extra
        raise ImportError(
            "the RRT baselines need OMPL: pip install 'nnsample[rrt]' (ompl==2.0.1)") from e
    ou.setLogLevel(ou.LOG_WARN)
    return ob, og, oc, ou


def seed_ompl(seed: int) -> int:
    """Seed OMPL's global RNG for run ``seed`` (OMPL refuses 0, so ``seed + 1``); returns it."""
    _, _, _, ou = _ompl()
    s = int(seed) + 1
    ou.setLogLevel(ou.LOG_NONE)  # "changing the seed now will not lead to deterministic sampling"
    try:
        ou.RNG.setSeed(s)
    finally:
        ou.setLogLevel(ou.LOG_WARN)
    return s


def turning_radius(vp: VehicleParams) -> float:
    """Rear-axle turning radius at full steering: ``(l_f + l_r) / tan(delta_max)``."""
    return vp.wheelbase / math.tan(vp.delta_max)


def kappa_max(vp: VehicleParams) -> float:
    """Largest curvature the vehicle can drive: ``tan(delta_max) / (l_f + l_r)``."""
    return math.tan(vp.delta_max) / vp.wheelbase


# ----------------------------------------------------------------------------- validity
class ValidityChecker:
    """The project's collision check on CoG poses, plus the planning box.

    ``valid_cog(x, y, phi)`` is False when :func:`nnsample.collision.collides` finds an obstacle
    point strictly inside the chassis; only points within the chassis' circumradius of the CoG are
    skipped (they cannot be inside).  Moving obstacle points are not supported (the
    RRT plans once, offline): ``ValueError``.
    """

    def __init__(self, scenario: Scenario, margin_m: float) -> None:
        vp = scenario.vehicle
        pts = scenario.obstacle_points
        if len(pts) and np.any(pts[:, 3] != 0.0):
            raise ValueError(f"scenario {scenario.name!r}: the RRT baselines plan once and need "
                             "static obstacle points (speed 0)")
        if scenario.road_bounds is not None or len(scenario.hidden_points):
            raise ValueError(f"scenario {scenario.name!r}: road bounds and hidden points are not "
                             "supported by the RRT baselines")
        self.hp = halfplanes(vp.chassis)
        self.points = [(float(p[0]), float(p[1])) for p in pts]
        self.rows = [(float(a), float(b), float(c)) for a, b, c in self.hp]
        self.r2 = float(np.max(np.sum(np.asarray(vp.chassis) ** 2, axis=1))) * (1 + 1e-9) + 1e-9
        m = scenario.mission
        xy = np.vstack([m.start[None, :2], m.waypoints[:, :2], pts[:, :2]])
        lo, hi = xy.min(0) - margin_m, xy.max(0) + margin_m
        self.bounds = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
        self.lr = vp.lr
        self.calls = 0

    def colliding_cog(self, x: float, y: float, phi: float) -> bool:
        """Is an obstacle point strictly inside the chassis at CoG pose (x, y, phi)?

        The scalar transcription of :func:`nnsample.collision.collides` (the same operations in
        the same order on the same half-planes, so the same answer bit for bit -- tested), with
        the points outside the circumcircle skipped; it runs inside OMPL's loop, where a NumPy
        call per state would cost most of the planning time."""
        c, s = math.cos(phi), math.sin(phi)
        for px, py in self.points:
            dx, dy = px - x, py - y
            if dx * dx + dy * dy >= self.r2:
                continue
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            for nx, ny, cc in self.rows:
                if not nx * lx + ny * ly < cc:
                    break
            else:
                return True
        return False

    def colliding_poses(self, poses: np.ndarray) -> np.ndarray:
        """Per CoG pose ``[K, 3]``: does :func:`nnsample.collision.collides` find a point inside?
        (the verification of finished paths, vectorised)."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        if not self.points or not len(poses):
            return np.zeros(len(poses), dtype=bool)
        return collides(poses, np.asarray(self.points), self.hp).any(axis=-1)

    def in_box(self, x: float, y: float) -> bool:
        b = self.bounds
        return b[0] <= x <= b[1] and b[2] <= y <= b[3]

    def valid_cog(self, x: float, y: float, phi: float) -> bool:
        self.calls += 1
        return self.in_box(x, y) and not self.colliding_cog(x, y, phi)

    def valid_rear(self, xr: float, yr: float, phi: float) -> bool:
        """Validity of a rear-axle pose (the geometric planners' state)."""
        self.calls += 1
        if not self.in_box(xr, yr):
            return False
        return not self.colliding_cog(xr + self.lr * math.cos(phi), yr + self.lr * math.sin(phi),
                                      phi)


# ----------------------------------------------------------------------------- metrics
def _direction_changes(direction: np.ndarray) -> int:
    d = direction[direction != 0]
    return int(np.count_nonzero(d[1:] != d[:-1])) if len(d) > 1 else 0


def _rear(x, y, phi, lr):
    return x - lr * np.cos(phi), y - lr * np.sin(phi)


def geometric_metrics(x: np.ndarray, y: np.ndarray, phi: np.ndarray, vp: VehicleParams,
                      speed: float, ts: float, min_move: float = 1e-6,
                      skip: np.ndarray | None = None) -> dict[str, float]:
    """Measures of a densely sampled CoG path ``(x, y, phi)`` (heading unwrapped or not).

    Per piece between consecutive samples: the rear axle's chord ``c`` and the heading change
    ``dphi``; its arc length ``c (dphi/2) / sin(dphi/2)`` (exact on circular arcs), its curvature
    ``dphi / arc`` (inf for a turn on the spot), its direction (sign of the chord along the mean
    heading; pieces shorter than ``min_move`` have none) and its slip (angle between the chord and
    the mean heading, 0 for a drivable arc, up to 90 deg sideways).  The implied steering is
    ``delta = atan(l kappa)`` (signed for the direction, +-90 deg at infinite curvature); driven at
    ``speed``, one control step covers ``speed ts`` metres, and ``max_steer_rate_ratio`` is the
    largest change of delta within that distance, over ``delta_dot_max ts``.  Changes across a cusp
    are not counted (the car stops there and may steer at standstill).  Pieces flagged in
    ``skip`` (those that contain a Reeds-Shepp cusp) count as a stop: no direction, curvature,
    slip or steering of their own.
    """
    x, y, phi = (np.asarray(a, dtype=float) for a in (x, y, phi))
    if len(x) < 2:
        return dict(path_len_m=0.0, cusps=0, max_curvature_ratio=0.0, max_steer_rate_ratio=0.0,
                    max_slip_deg=0.0, jaggedness=math.nan)
    xr, yr = _rear(x, y, phi, vp.lr)
    dx, dy = np.diff(xr), np.diff(yr)
    dphi = wrap_angle(np.diff(phi))
    chord = np.hypot(dx, dy)
    mid = phi[:-1] + 0.5 * dphi
    along = dx * np.cos(mid) + dy * np.sin(mid)
    across = -dx * np.sin(mid) + dy * np.cos(mid)
    half = 0.5 * np.abs(dphi)
    with np.errstate(divide="ignore", invalid="ignore"):
        arc = np.where(half > 1e-12, chord * half / np.sin(np.maximum(half, 1e-300)), chord)
        kappa = np.where(arc > min_move, np.abs(dphi) / arc,
                         np.where(np.abs(dphi) > 1e-12, np.inf, 0.0))
    moving = chord > min_move
    if skip is not None:
        skip = np.asarray(skip, dtype=bool)
        moving &= ~skip
        kappa = np.where(skip, 0.0, kappa)
    direction = np.where(moving, np.sign(along), 0.0)
    slip = np.degrees(np.arctan2(np.abs(across), np.abs(along)))
    cusps = _direction_changes(direction)
    # signed steering per piece: tan(delta) = l dphi / (direction arc)
    d_eff = direction.copy()
    for i in range(len(d_eff)):  # a piece without motion keeps the previous direction
        if d_eff[i] == 0.0:
            d_eff[i] = d_eff[i - 1] if i > 0 else 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        finite = np.where(np.isinf(kappa), 0.0, kappa)
        delta = np.where(np.isinf(kappa), np.sign(dphi) * d_eff * math.pi / 2,
                         np.arctan(vp.wheelbase * np.sign(dphi) * d_eff * finite))
    s = np.concatenate([[0.0], np.cumsum(arc)])
    centre = 0.5 * (s[:-1] + s[1:])
    step_len = speed * ts
    j = np.searchsorted(centre, centre + step_len, side="right") - 1
    j = np.clip(j, 0, len(delta) - 1)
    # no rate across a direction change
    brk = np.concatenate([[0], (d_eff[1:] != d_eff[:-1]).astype(int)])
    if skip is not None:
        delta = np.where(skip, np.nan, delta)
        brk = brk | skip.astype(int)
    seg_id = np.cumsum(brk)
    same = (seg_id[j] == seg_id) & np.isfinite(delta) & np.isfinite(delta[j])
    jumps = np.where(same, np.abs(np.nan_to_num(delta[j]) - np.nan_to_num(delta)), 0.0)
    # a turn on the spot (zero arc, nonzero dphi) changes steering within no distance at all
    rate_ratio = float(np.max(jumps)) / (vp.delta_rate_max * ts) if len(jumps) else 0.0
    cog_len = float(np.sum(np.hypot(np.diff(x), np.diff(y))))
    return dict(path_len_m=cog_len, cusps=cusps,
                max_curvature_ratio=float(np.max(kappa)) / kappa_max(vp),
                max_steer_rate_ratio=rate_ratio,
                max_slip_deg=float(np.max(np.where(moving, slip, 0.0))),
                jaggedness=math.nan)


def control_metrics(steps: pd.DataFrame, vp: VehicleParams, ts: float) -> dict[str, float]:
    """Measures of a trajectory driven with controls (columns x, y, phi, v, a0, a1; one row per
    T_s, the last row's controls may be NaN): length (CoG polyline), cusps (sign changes of v
    among steps that move more than 1 mm), curvature ``|tan(delta_max a0)| / tan(delta_max)``,
    steering rate ``max |a0_t - a0_{t-1}|`` over the per-step limit, jaggedness ``sum_t
    |a_t[0] - a_{t-1}[0]| + |a_t[1] - a_{t-1}[1]|`` per metre, slip from the states."""
    x, y, phi = (steps[c].to_numpy(float) for c in ("x", "y", "phi"))
    v = steps["v"].to_numpy(float)
    a = steps[["a0", "a1"]].to_numpy(float)
    a = a[~np.isnan(a).any(axis=1)]
    length = float(np.sum(np.hypot(np.diff(x), np.diff(y))))
    move = np.abs(v[:-1]) * ts > 1e-3 if len(v) > 1 else np.zeros(0, bool)
    cusps = _direction_changes(np.where(move, np.sign(v[:-1]), 0.0))
    if len(a):
        curv = float(np.max(np.abs(np.tan(vp.delta_max * a[:, 0])))) / math.tan(vp.delta_max)
    else:
        curv = 0.0
    da = np.abs(np.diff(a, axis=0))
    rate = float(np.max(da[:, 0])) / vp.rate_limit(ts) if len(da) else 0.0
    jag = float(da.sum()) / length if length > 0 else math.nan
    slip = geometric_metrics(x, y, phi, vp, 1.0, ts)["max_slip_deg"] if len(x) > 1 else 0.0
    return dict(path_len_m=length, cusps=cusps, max_curvature_ratio=curv,
                max_steer_rate_ratio=rate, jaggedness=jag, max_slip_deg=slip)


def trajectory_summary(steps: pd.DataFrame, scenario: Scenario, ts: float = 0.1,
                       tol: Tolerances | None = None) -> dict[str, Any]:
    """NN-sampler rows beside the RRT rows: success (the last waypoint reached within tolerance by
    the final state, no state in collision) and :func:`control_metrics`."""
    tol = tol or Tolerances()
    vp = scenario.vehicle
    chk = ValidityChecker(scenario, margin_m=1e9)
    z = steps[["x", "y", "phi", "v"]].to_numpy(float)
    hit = int(chk.colliding_poses(z[:, :3]).sum())
    ok = bool(reached(z[-1], scenario.mission.waypoints[-1], tol)) and hit == 0
    if "waypoint" in steps:
        ok = ok and int(steps["waypoint"].iloc[-1]) == len(scenario.mission.waypoints) - 1
    row = dict(success=ok, collisions=int(hit))
    row.update(control_metrics(steps, vp, ts))
    return row


# ----------------------------------------------------------------------------- geometric
def _space(ob, kind: str, radius: float, bounds: tuple[float, float, float, float]):
    if kind == "se2":
        sp = ob.SE2StateSpace()
    elif kind == "dubins":
        sp = ob.DubinsStateSpace(radius, False)
    elif kind == "reedsshepp":
        sp = ob.ReedsSheppStateSpace(radius)
    else:
        raise ValueError(f"space must be one of {GEOMETRIC_SPACES + ('control',)}, got {kind!r}")
    b = ob.RealVectorBounds(2)
    b.setLow(0, bounds[0])
    b.setHigh(0, bounds[1])
    b.setLow(1, bounds[2])
    b.setHigh(1, bounds[3])
    sp.setBounds(b)
    return sp


def _yaw(phi: float) -> float:
    """``phi`` in [-pi, pi), the range OMPL's SO(2) accepts (it rejects +pi)."""
    w = float(wrap_angle(phi))
    return w - 2.0 * math.pi if w >= math.pi else w


def _set_se2(st, x: float, y: float, phi: float) -> None:
    st.setX(float(x))
    st.setY(float(y))
    st.setYaw(_yaw(phi))


class _Counter:
    """The termination condition: counts the planner's iterations, stops at the budget, and
    notes the first iteration (and time) at which an exact solution exists."""

    def __init__(self, budget: int, planner, name: str) -> None:
        self.budget, self.n = budget, 0
        self.planner, self.name = planner, name
        self.first_iter: int | None = None
        self.first_time: float | None = None
        self.t0 = time.perf_counter()

    def __call__(self) -> bool:
        if self.name == "RRTstar" and self.first_iter is None and self.n > 0:
            if math.isfinite(self.planner.bestCost().value()):
                self.first_iter, self.first_time = self.n, time.perf_counter() - self.t0
        self.n += 1
        return self.n > self.budget


def _plan_geometric_segment(start_rear, goal_rear, planner: str, space: str, cfg: RRTConfig,
                            chk: ValidityChecker, vp: VehicleParams):
    ob, og, _, _ = _ompl()
    sp = _space(ob, space, turning_radius(vp), chk.bounds)
    ss = og.SimpleSetup(sp)
    ss.setStateValidityChecker(lambda s: chk.valid_rear(s.getX(), s.getY(), s.getYaw()))
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(cfg.check_resolution_m / sp.getMaximumExtent())
    a, b = sp.allocState(), sp.allocState()
    _set_se2(a, *start_rear)
    _set_se2(b, *goal_rear)
    ss.setStartAndGoalStates(a, b, cfg.goal_threshold)
    pl = getattr(og, planner)(si)
    ss.setPlanner(pl)
    ss.setup()
    budget = cfg.rrtstar_iterations if planner == "RRTstar" else cfg.iterations
    counter = _Counter(budget, pl, planner)
    t0 = time.perf_counter()
    counter.t0 = t0
    status = ss.solve(ob.PlannerTerminationCondition(counter))
    elapsed = time.perf_counter() - t0
    exact = bool(ss.haveExactSolutionPath())
    poses = []
    if ss.haveSolutionPath():
        path = ss.getSolutionPath()
        poses = [(path.getState(i).getX(), path.getState(i).getY(), path.getState(i).getYaw())
                 for i in range(path.getStateCount())]
    if planner == "RRTstar":
        first_iter = counter.first_iter if exact else None
        first_time = counter.first_time if exact else None
        if exact and first_iter is None:  # found on the last iteration
            first_iter, first_time = counter.n - 1, elapsed
    else:
        first_iter = counter.n if exact else None
        first_time = elapsed if exact else None
    dense = _densify(sp, poses, cfg.verify_resolution_m) if poses else np.zeros((0, 4))
    info = dict(status=status.asString(), exact=exact, first_iter=first_iter,
                first_time=first_time, iterations_total=min(counter.n, budget), budget=budget)
    del ss, pl, si, sp
    return dense, info


def _densify(sp, poses, ds: float) -> np.ndarray:
    """Rear-axle poses along the planned path every <= ``ds`` (in the space's metric, which is
    the arc length for Dubins and Reeds-Shepp), with the space's own interpolation."""
    a, b, out = sp.allocState(), sp.allocState(), sp.allocState()
    rows = [(*poses[0], 0.0)]
    for p, q in zip(poses[:-1], poses[1:], strict=True):
        _set_se2(a, *p)
        _set_se2(b, *q)
        d = sp.distance(a, b)
        n = max(1, int(math.ceil(d / ds)))
        for k in range(1, n + 1):
            sp.interpolate(a, b, k / n, out)
            rows.append((out.getX(), out.getY(), out.getYaw(), d / n))
    arr = np.array(rows, dtype=float)
    arr[:, 2] = np.unwrap(arr[:, 2])
    return arr  # columns: x_rear, y_rear, phi, the piece's length in the space's metric


def _geometric_steps(rear: np.ndarray, wp_index: np.ndarray, vp: VehicleParams,
                     cfg: RRTConfig) -> pd.DataFrame:
    """The closed loop's columns for a geometric path: CoG pose per dense sample, ``t`` the time
    at ``speed_kmh`` along the rear-axle arc, ``v = +-speed`` (direction), ``a0`` the implied
    steering delta / delta_max (unclipped: > 1 is beyond the vehicle), ``a1`` NaN."""
    xr, yr, phi = rear[:, 0], rear[:, 1], rear[:, 2]
    x, y = xr + vp.lr * np.cos(phi), yr + vp.lr * np.sin(phi)
    speed = cfg.speed_kmh * KMH
    dx, dy = np.diff(xr), np.diff(yr)
    dphi = np.diff(phi)
    mid = phi[:-1] + 0.5 * dphi
    along = dx * np.cos(mid) + dy * np.sin(mid)
    chord = np.hypot(dx, dy)
    direction = np.where(chord > 1e-6, np.sign(along), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa_signed = np.where(chord > 1e-6, dphi / chord, np.sign(dphi) * np.inf)
        delta = np.arctan(vp.wheelbase * kappa_signed * np.where(direction == 0, 1, direction))
    t = np.concatenate([[0.0], np.cumsum(chord)]) / speed
    v = np.concatenate([direction, [0.0]]) * speed
    a0 = np.concatenate([delta / vp.delta_max, [np.nan]])
    return pd.DataFrame(dict(t=t, x=x, y=y, phi=phi, v=v, a0=a0,
                             a1=np.full(len(x), np.nan), waypoint=wp_index))


def _plan_geometric(scenario: Scenario, planner: str, space: str, cfg: RRTConfig,
                    seed: int) -> RRTResult:
    vp = scenario.vehicle
    chk = ValidityChecker(scenario, cfg.margin_m)
    seed_ompl(seed)
    z0 = scenario.mission.start
    cur = (z0[0] - vp.lr * math.cos(z0[2]), z0[1] - vp.lr * math.sin(z0[2]), z0[2])
    pieces, wp_idx = [], []
    t_plan, iters, iters_total = 0.0, 0, 0
    success, reason = True, "all waypoints reached"
    for k, wp in enumerate(scenario.mission.waypoints):
        goal = (wp[0] - vp.lr * math.cos(wp[2]), wp[1] - vp.lr * math.sin(wp[2]), wp[2])
        dense, info = _plan_geometric_segment(cur, goal, planner, space, cfg, chk, vp)
        iters_total += info["iterations_total"]
        if len(dense):
            if pieces:  # continue the heading where the previous piece ended
                dense[:, 2] += pieces[-1][-1, 2] - dense[0, 2]
                dense = dense[1:]
            pieces.append(dense)
            wp_idx.append(np.full(len(dense), k))
        if not info["exact"]:
            success = False
            reason = (f"waypoint {k}: no exact solution in {info['budget']} iterations "
                      f"({info['status']})")
            break
        t_plan += info["first_time"]
        iters += info["first_iter"]
        end = dense[-1]
        cur = (end[0], end[1], end[2])
    rear = np.vstack(pieces) if pieces else np.zeros((0, 4))
    straddle = None
    if len(rear) > 1 and space != "se2":
        # a piece whose rear-axle arc is shorter than its length along the Dubins /
        # Reeds-Shepp curve contains the curve's cusp: it has no single direction or curvature
        xr, yr, ph = rear[:, 0], rear[:, 1], rear[:, 2]
        half = 0.5 * np.abs(np.diff(ph))
        chord = np.hypot(np.diff(xr), np.diff(yr))
        with np.errstate(divide="ignore", invalid="ignore"):
            arc = np.where(half > 1e-12, chord * half / np.sin(np.maximum(half, 1e-300)), chord)
        straddle = arc < (1.0 - 1e-3) * rear[1:, 3]
    if len(rear):
        steps = _geometric_steps(rear[:, :3], np.concatenate(wp_idx), vp, cfg)
    else:
        steps = pd.DataFrame(columns=["t", "x", "y", "phi", "v", "a0", "a1", "waypoint"])
    if success:
        success, reason = _verify(steps, scenario, cfg, chk)
    metrics = {}
    if len(steps) > 1:
        metrics = geometric_metrics(steps["x"], steps["y"], steps["phi"], vp,
                                    cfg.speed_kmh * KMH, cfg.ts, skip=straddle)
    return RRTResult(scenario, cfg, int(seed), planner, space, success, reason, steps,
                     t_plan if success else math.nan, iters if success else -1, iters_total,
                     metrics)


def _verify(steps: pd.DataFrame, scenario: Scenario, cfg: RRTConfig,
            chk: ValidityChecker) -> tuple[bool, str]:
    """Collision-free at every sample and each waypoint reached within the paper's tolerances
    (geometric paths stop at their waypoints: v = 0 there)."""
    z = steps[["x", "y", "phi"]].to_numpy(float)
    hit = np.flatnonzero(chk.colliding_poses(z))
    if len(hit):
        i = int(hit[0])
        return False, f"collision on verification at sample {i}, pose {z[i].round(3).tolist()}"
    wpi = steps["waypoint"].to_numpy()
    for k, wp in enumerate(scenario.mission.waypoints):
        idx = np.flatnonzero(wpi == k)
        if not len(idx):
            return False, f"waypoint {k} not planned"
        end = np.array([*z[idx[-1]], 0.0])
        if not bool(reached(end, wp, cfg.tolerances)):
            dev = deviations(end, wp).round(3).tolist()
            return False, f"waypoint {k} missed the tolerances: deviations {dev}"
    return True, "all waypoints reached"


# ----------------------------------------------------------------------------- control
def _propagate_one(x, y, phi, v, a0p, c0, c1, vp: VehicleParams, ts: float, rate: float):
    """One step of the paper's model (:func:`nnsample.model.step`, scalar) with the rate limit."""
    a0 = min(max(c0, a0p - rate), a0p + rate)
    a0 = min(max(a0, -1.0), 1.0)
    delta = vp.delta_max * a0
    uv = vp.uv_min + 0.5 * (c1 + 1.0) * (vp.uv_max - vp.uv_min)
    td = math.tan(delta)
    tb = vp.lr * td / vp.wheelbase
    c, s = math.cos(phi), math.sin(phi)
    return (x + ts * v * (c - tb * s), y + ts * v * (s + tb * c),
            phi + ts * v * td / vp.wheelbase, v + ts * uv, a0)


def _plan_control(scenario: Scenario, cfg: RRTConfig, seed: int) -> RRTResult:
    ob, _, oc, _ = _ompl()
    vp = scenario.vehicle
    chk = ValidityChecker(scenario, cfg.margin_m)
    seed_ompl(seed)
    ts, rate = cfg.ts, vp.rate_limit(cfg.ts)
    vmax = cfg.v_max_kmh * KMH
    tol = cfg.tolerances
    z0 = scenario.mission.start
    cur = (float(z0[0]), float(z0[1]), float(z0[2]), float(z0[3]), 0.0)
    rows: list[tuple] = []  # (x, y, phi, v, a0_applied, a1, waypoint)
    t_plan, iters, iters_total = 0.0, 0, 0
    success, reason = True, "all waypoints reached"
    for k, wp in enumerate(scenario.mission.waypoints):
        space = ob.CompoundStateSpace()
        se2 = _space(ob, "se2", 1.0, chk.bounds)
        rv = ob.RealVectorStateSpace(2)
        b = ob.RealVectorBounds(2)
        b.setLow(0, -vmax)
        b.setHigh(0, vmax)
        b.setLow(1, -1.0)
        b.setHigh(1, 1.0)
        rv.setBounds(b)
        space.addSubspace(se2, 1.0)
        space.addSubspace(rv, cfg.control_speed_weight)
        cs = oc.RealVectorControlSpace(space, 2)
        cb = ob.RealVectorBounds(2)
        cb.setLow(-1.0)
        cb.setHigh(1.0)
        cs.setBounds(cb)
        ss = oc.SimpleSetup(cs)

        def valid(s) -> bool:
            p, r = s[0], s[1]
            return abs(r[0]) <= vmax and chk.valid_cog(p.getX(), p.getY(), p.getYaw())

        def propagate(start, control, duration, out) -> None:
            p, r = start[0], start[1]
            st = (p.getX(), p.getY(), p.getYaw(), r[0], r[1])
            for _ in range(max(1, int(round(duration / ts)))):
                st = _propagate_one(*st, control[0], control[1], vp, ts, rate)
            o, q = out[0], out[1]
            o.setX(st[0])
            o.setY(st[1])
            o.setYaw(_yaw(st[2]))
            q[0] = st[3]
            q[1] = st[4]

        ss.setStateValidityChecker(valid)
        ss.setStatePropagator(propagate)
        si = ss.getSpaceInformation()
        si.setPropagationStepSize(ts)
        si.setMinMaxControlDuration(cfg.control_min_steps, cfg.control_max_steps)
        start = space.allocState()
        start[0].setX(cur[0])
        start[0].setY(cur[1])
        start[0].setYaw(_yaw(cur[2]))
        start[1][0] = cur[3]
        start[1][1] = cur[4]
        ss.setStartState(start)
        goal = _WaypointGoal(si, space, np.asarray(wp, float), tol)
        ss.setGoal(goal)
        pl = oc.RRT(si)
        ss.setPlanner(pl)
        ss.setup()
        counter = _Counter(cfg.control_iterations, pl, "RRT")
        t0 = time.perf_counter()
        status = ss.solve(ob.PlannerTerminationCondition(counter))
        elapsed = time.perf_counter() - t0
        iters_total += min(counter.n, cfg.control_iterations)
        exact = bool(ss.haveExactSolutionPath())
        seg = []
        if ss.haveSolutionPath():
            path = ss.getSolutionPath()
            st = cur
            for i in range(path.getControlCount()):
                c = path.getControl(i)
                c0, c1 = float(c[0]), float(c[1])
                for _ in range(int(round(path.getControlDuration(i) / ts))):
                    nxt = _propagate_one(*st, c0, c1, vp, ts, rate)
                    seg.append((*st[:4], nxt[4], c1, k))
                    st = nxt
            cur = st
        rows.extend(seg)
        del ss, pl, si, space, goal
        if not exact:
            success = False
            reason = (f"waypoint {k}: no exact solution in {cfg.control_iterations} iterations "
                      f"({status.asString()})")
            break
        t_plan += elapsed
        iters += counter.n
    rows.append((*cur[:4], math.nan, math.nan, len(scenario.mission.waypoints) - 1
                 if success else k))
    arr = np.array(rows, dtype=float)
    steps = pd.DataFrame(dict(t=np.arange(len(arr)) * ts, x=arr[:, 0], y=arr[:, 1],
                              phi=arr[:, 2], v=arr[:, 3], a0=arr[:, 4], a1=arr[:, 5],
                              waypoint=arr[:, 6].astype(int)))
    if success:
        success, reason = _verify_control(steps, scenario, cfg, chk)
    metrics = control_metrics(steps, vp, ts)
    return RRTResult(scenario, cfg, int(seed), "RRT", "control", success, reason, steps,
                     t_plan if success else math.nan, iters if success else -1, iters_total,
                     metrics)


def _verify_control(steps, scenario, cfg, chk) -> tuple[bool, str]:
    z = steps[["x", "y", "phi", "v"]].to_numpy(float)
    hit = np.flatnonzero(chk.colliding_poses(z[:, :3]))
    if len(hit):
        return False, f"collision on verification at step {int(hit[0])}"
    wpi = steps["waypoint"].to_numpy()
    for k, wp in enumerate(scenario.mission.waypoints):
        idx = np.flatnonzero(wpi == k)
        last = idx[-1] + 1 if k < len(scenario.mission.waypoints) - 1 else idx[-1]
        if not bool(reached(z[min(last, len(z) - 1)], wp, cfg.tolerances)):
            return False, f"waypoint {k} missed the tolerances"
    return True, "all waypoints reached"


def _goal_class():
    ob, _, _, _ = _ompl()

    class WaypointGoal(ob.GoalSampleableRegion):
        """The paper's goal: every EV-aligned deviation within its tolerance.

        ``distanceGoal`` is the sum of the deviations' excess over their tolerances, each in
        units of its tolerance (0 inside, the threshold), so OMPL's ``isSatisfied`` is exactly
        :func:`nnsample.features.reached`; OMPL also uses it to pick the approximate solution."""

        def __init__(self, si, space, wp: np.ndarray, tol: Tolerances) -> None:
            super().__init__(si)
            self.setThreshold(0.0)
            self.wp = wp
            self.tol = (tol.xi, tol.eta, tol.phi, tol.v)

        def distanceGoal(self, s) -> float:
            p, r = s[0], s[1]
            x, y, phi, v = p.getX(), p.getY(), p.getYaw(), r[0]
            gx, gy, gphi, gv = self.wp
            c, si_ = math.cos(phi), math.sin(phi)
            dx, dy = gx - x, gy - y
            dev = (c * dx + si_ * dy, -si_ * dx + c * dy,
                   math.remainder(gphi - phi, 2 * math.pi), gv - v)
            return sum(max(0.0, abs(d) - t) / t for d, t in zip(dev, self.tol, strict=True))

        def sampleGoal(self, s) -> None:
            p, r = s[0], s[1]
            p.setX(float(self.wp[0]))
            p.setY(float(self.wp[1]))
            p.setYaw(_yaw(self.wp[2]))
            r[0] = float(self.wp[3])
            r[1] = 0.0

        def maxSampleCount(self) -> int:
            return 1

    return WaypointGoal


_GOAL_CLS = None


def _WaypointGoal(si, space, wp, tol):
    global _GOAL_CLS
    if _GOAL_CLS is None:
        _GOAL_CLS = _goal_class()
    return _GOAL_CLS(si, space, wp, tol)


# ----------------------------------------------------------------------------- contract
def plan(scenario: Scenario, planner: str = "RRT", space: str = "reedsshepp",
         config: RRTConfig | None = None, seed: int = 0) -> RRTResult:
    """Plan ``scenario``'s mission (its waypoints in order) with one OMPL planner on one space;
    see the module docstring.  ``space="control"`` is the control RRT (``planner="RRT"``)."""
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {scenario!r}")
    config = config or RRTConfig()
    if not isinstance(config, RRTConfig):
        raise ValueError(f"config must be an RRTConfig, got {config!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if space == "control":
        if planner != "RRT":
            raise ValueError(f"planner on space 'control' must be 'RRT', got {planner!r}")
        return _plan_control(scenario, config, int(seed))
    if space not in GEOMETRIC_SPACES:
        raise ValueError(f"space must be one of {GEOMETRIC_SPACES + ('control',)}, got {space!r}")
    if planner not in GEOMETRIC_PLANNERS:
        raise ValueError(f"planner must be one of {GEOMETRIC_PLANNERS}, got {planner!r}")
    return _plan_geometric(scenario, planner, space, config, int(seed))


def run_experiment(experiment: str, seeds: int = 10, config: RRTConfig | None = None,
                   combinations=COMBINATIONS, out_dir: Path | str | None = None,
                   progress: bool = False) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every (planner, space) of ``combinations`` on ``experiment`` for seeds ``0 .. seeds-1``.

    Returns ``(summary, paths)``; with ``out_dir`` writes ``out_dir/rrt/<experiment>/summary.csv``
    (:data:`SUMMARY_COLUMNS`), ``paths.csv`` (planner, space, seed and the steps' columns) and
    ``config.json``."""
    from .. import scenarios

    if experiment not in EXPERIMENTS:
        raise ValueError(f"experiment must be one of {', '.join(EXPERIMENTS)}, got {experiment!r}")
    check_positive_int("seeds", seeds)
    config = config or RRTConfig()
    target = None
    if out_dir is not None:
        target = Path(out_dir) / "rrt" / experiment
        try:
            target.mkdir(parents=True, exist_ok=True)
            probe = target / ".write_probe"
            probe.write_text("")
            probe.unlink()
        except OSError as e:
            raise ValueError(f"out must be a writable folder, got {str(out_dir)!r} ({e})") from None
    scen = scenarios.get(experiment)
    rows, paths = [], []
    for planner, space in combinations:
        for seed in range(seeds):
            t0 = time.perf_counter()
            res = plan(scen, planner, space, config, seed)
            rows.append(res.summary_row())
            p = res.steps.copy()
            p.insert(0, "seed", seed)
            p.insert(0, "space", space)
            p.insert(0, "planner", planner)
            paths.append(p)
            if progress:
                print(f"{experiment} {planner:10s} {space:10s} seed {seed}: "
                      f"{'ok ' if res.success else 'FAIL'} {time.perf_counter() - t0:6.2f} s "
                      f"cusps {res.metrics.get('cusps')} ", flush=True)
    summary = pd.DataFrame(rows, columns=SUMMARY_COLUMNS)
    allp = pd.concat(paths, ignore_index=True) if paths else pd.DataFrame()
    if target is not None:
        import json

        summary.to_csv(target / "summary.csv", index=False, float_format="%.6g")
        allp.to_csv(target / "paths.csv", index=False, float_format="%.5f")
        cfg = asdict(config)
        cfg["tolerances"] = asdict(config.tolerances)
        cfg.update(experiment=experiment, seeds=seeds, ompl="2.0.1",
                   combinations=[list(c) for c in combinations])
        (target / "config.json").write_text(json.dumps(cfg, indent=1, sort_keys=True) + "\n")
    return summary, allp


def aggregate(summary: pd.DataFrame) -> pd.DataFrame:
    """Per planner/space: success rate, and the medians (over successful runs) of the measures;
    cusps and curvature ratio also as max."""
    import warnings

    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # medians of no successful run: NaN
        for (planner, space), g in summary.groupby(["planner", "space"], sort=False):
            out.append(_aggregate_one(planner, space, g))
    return pd.DataFrame(out)


def _aggregate_one(planner: str, space: str, g: pd.DataFrame) -> dict[str, Any]:
    ok = g[g["success"].astype(bool)]
    return dict(
        planner=planner, space=space, runs=len(g), success_rate=float(g["success"].mean()),
        plan_time_s_median=ok["plan_time_s"].median(),
        iterations_median=ok["iterations"].median(),
        path_len_m_median=ok["path_len_m"].median(),
        cusps_median=ok["cusps"].median(), cusps_max=ok["cusps"].max(),
        max_curvature_ratio_median=ok["max_curvature_ratio"].median(),
        max_curvature_ratio_max=ok["max_curvature_ratio"].max(),
        max_steer_rate_ratio_median=ok["max_steer_rate_ratio"].median(),
        jaggedness_median=ok["jaggedness"].median(),
        max_slip_deg_max=ok["max_slip_deg"].max(),
        jaggedness_median_all_runs=g["jaggedness"].median())
