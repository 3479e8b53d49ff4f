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
* three kinodynamic planners on ``"control"``, with no model mismatch: OMPL's control ``RRT``
  and ``KPIECE1`` (``ompl.control``) and ``SST`` (OMPL 2.0.1's bindings give
  ``ompl.control.SST`` no constructor, so :func:`_sst_segment` transcribes OMPL's ``SST.cpp``
  to Python over the same space, propagator, validity check and goal; its exact
  nearest-neighbour queries are NumPy brute force, so an SST iteration costs more than a C++
  one would).  The state is ``(x, y, phi)`` (SE(2), CoG) x ``(v, a0)`` -- the applied steering
  a[0] is carried in the state so that the rate limit can be enforced -- with
  ``|v| <= v_max_kmh`` and the compound metric ``|dxy| + 0.5 |dphi| + control_speed_weight
  |(dv, da0)|`` (:func:`control_distance`).  Controls ``a in [-1, 1]^2``; the propagator is the
  paper's model, forward-Euler steps of :func:`nnsample.model.step` of ``T_s`` with
  ``a0 = clip(a_cmd0, a0_prev - 0.05, a0_prev + 0.05)``; one OMPL propagation step is
  ``<planner>_propagation_steps`` Euler steps (validity is checked after each propagation step,
  the verification at every Euler step), and a control is held for ``<planner>_min_steps ..
  <planner>_max_steps`` propagation steps.  KPIECE1's projection is the SE(2) part's (x, y),
  square cells of ``kpiece_cell_m``.  SST's selection radius is ``sst_selection_radius`` and its
  pruning radius half of it (OMPL's defaults 0.2 and 0.1 keep that ratio), in the metric above.
  The goal is the paper's: every EV-aligned deviation (xi, eta, phi, v) within its tolerance
  (:func:`_goal_excess`, the normalised excess over the tolerances, is OMPL's ``distanceGoal``,
  0 inside; its goal samples are the waypoint itself).  Each planner stops at its first
  solution.

**Judged by the same geometry.**  A state is valid when the chassis polygon at the CoG pose
contains no obstacle point -- the half-planes ``halfplanes(VehicleParams().chassis)`` and the strict
inequality of :func:`nnsample.collision.collides` -- and the planned position lies in the planning
box (the mission's start, waypoints and obstacle points, ``margin_m`` around).  Inside OMPL's loop
the check is :meth:`ValidityChecker.colliding_cog`, the scalar transcription of ``collides`` (same
operations, same order: the same answer bit for bit, tested; a NumPy call per state would cost most
of the planning time).  OMPL checks motions every ``check_resolution_m``; afterwards the whole path
is re-checked with ``collides`` itself every ``verify_resolution_m`` (the kinodynamic planners at every
Euler step, as the NN sampler checks its rollouts) and a collision found there fails the run.

**Reproducible budgets.**  Budgets are iterations of the planner's main loop (OMPL evaluates the
termination condition once per iteration; we count the evaluations), never seconds, per waypoint
segment: 5000 for RRT and RRTConnect (they stop at the first solution), 500 for RRT* (it keeps
optimising to its budget; on the Dubins space OMPL warns that RRT* needs a symmetric metric,
which Dubins is not).  The kinodynamic planners share one *time* budget expressed as per-planner
iteration budgets (:func:`tune_kinodynamic`, ``data/rrt/kinodynamic_budget.csv``): ``W``, the
CPU time per segment of the control RRT's original budget (30000 iterations, propagation step
T_s, controls held 1-10 steps) measured on this machine, and for each planner the iterations it
runs in ``W`` CPU seconds at its tuned settings (:class:`RRTConfig`'s defaults).  The runs are
therefore seeded and reproducible anywhere; the calibration is a measurement of this machine
(elsewhere the same iterations take another time).  OMPL's RNG is seeded per run with
``seed + 1`` (OMPL refuses 0) before any OMPL object of that run is built, so every sampler and
planner of the run draws from a seeded stream, and SST draws from ``numpy.random.default_rng(
seed)``: the same seed gives the same path, bit for bit (tested).  OMPL's log is silenced to
warnings (it reports an error when the RNG is re-seeded after a first run in the same process --
the seeds of the new samplers are still taken from the re-seeded generator, which is what the
reproducibility test checks -- so that one call runs with the log off).

**Measures** (:func:`geometric_metrics`, :func:`control_metrics`): success (every waypoint reached
within the paper's tolerances, collision-free, within budget), planning time to the first solution
(wall clock, summed over the segments; includes the Python callbacks of the validity check and
the propagator),
iterations to the first solution, path length (CoG), cusps (direction reversals), the largest
curvature against ``tan(delta_max) / (l_f + l_r)`` and the steering rate the path implies when it
is driven at ``speed_kmh`` against ``delta_dot_max``, and for trajectories with controls
(kinodynamic planners, NN sampler) the jaggedness ``sum_t |a_t[0] - a_{t-1}[0]| +
|a_t[1] - a_{t-1}[1]|`` per metre.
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
#: the planners on the control space (the paper's model): OMPL's control RRT and KPIECE1, SST
KINODYNAMIC_PLANNERS = ("RRT", "SST", "KPIECE1")
#: every (planner, space) this module runs; the kinodynamic ones are (planner, "control")
COMBINATIONS = tuple((p, s) for p in GEOMETRIC_PLANNERS for s in GEOMETRIC_SPACES) + tuple(
    (p, "control") for p in KINODYNAMIC_PLANNERS)
EXPERIMENTS = ("exp1", "exp5-3wp", "exp5-2wp")
SUMMARY_COLUMNS = ["planner", "space", "seed", "success", "plan_time_s", "iterations",
                   "path_len_m", "cusps", "max_curvature_ratio", "max_steer_rate_ratio",
                   "jaggedness", "iterations_total", "max_slip_deg", "reason"]
#: RRTConfig field prefix of each kinodynamic planner's settings
KINO_PREFIX = {"RRT": "control", "SST": "sst", "KPIECE1": "kpiece"}
KMH = 1.0 / 3.6


@dataclass(frozen=True)
class KinodynamicSettings:
    """One kinodynamic planner's budget and propagation (see :meth:`RRTConfig.kinodynamic`)."""

    iterations: int  #: iterations per waypoint segment
    propagation_steps: int  #: Euler steps of T_s per OMPL propagation step (validity after each)
    min_steps: int  #: a control is held for min_steps .. max_steps propagation steps
    max_steps: int


@dataclass(frozen=True)
class RRTConfig:
    """Budgets and settings of the RRT baselines; the defaults are the committed full run (the
    kinodynamic budgets and settings from ``data/rrt/kinodynamic_budget.csv``)."""

    iterations: int = 5000  #: RRT and RRTConnect: iterations per waypoint segment
    rrtstar_iterations: int = 500  #: RRT* (it optimises to its budget): per waypoint segment
    goal_threshold: float = 0.05  #: geometric goal threshold, in the space's metric
    margin_m: float = 8.0  #: planning box: mission and obstacles, this much around
    check_resolution_m: float = 0.1  #: OMPL's motion-check spacing (geometric planners)
    verify_resolution_m: float = 0.02  #: re-check spacing of the finished path
    speed_kmh: float = 5.0  #: speed at which a geometric path's steering rate is judged
    ts: float = 0.1  #: T_s of the kinodynamic planners' propagator (the paper's)
    v_max_kmh: float = 30.0  #: |v| bound of the control state space
    control_speed_weight: float = 0.25  #: weight of (v, a0) in the control space's metric
    control_iterations: int = 18144  #: control RRT: iterations per waypoint segment
    control_propagation_steps: int = 1  #: Euler steps per propagation step
    control_min_steps: int = 5  #: a control is held min..max propagation steps
    control_max_steps: int = 20
    sst_iterations: int = 16945  #: SST: iterations per waypoint segment
    sst_propagation_steps: int = 2
    sst_min_steps: int = 1
    sst_max_steps: int = 10
    sst_selection_radius: float = 0.1  #: SST's selection radius (pruning radius: half of it)
    sst_prune: bool = True  #: SST deactivates replaced witness representatives (the paper's)
    kpiece_iterations: int = 57431  #: KPIECE1: iterations per waypoint segment
    kpiece_propagation_steps: int = 1
    kpiece_min_steps: int = 1
    kpiece_max_steps: int = 10
    kpiece_cell_m: float = 0.5  #: KPIECE1's grid on the (x, y) projection: square cells
    tolerances: Tolerances = field(default_factory=Tolerances)

    def __post_init__(self) -> None:
        ints = ["iterations", "rrtstar_iterations"] + [
            f"{p}_{f}" for p in KINO_PREFIX.values()
            for f in ("iterations", "propagation_steps", "min_steps", "max_steps")]
        for name in ints:
            check_positive_int(f"RRTConfig.{name}", getattr(self, name))
        for name in ("goal_threshold", "margin_m", "check_resolution_m", "verify_resolution_m",
                     "speed_kmh", "ts", "v_max_kmh", "control_speed_weight",
                     "sst_selection_radius", "kpiece_cell_m"):
            check_positive(f"RRTConfig.{name}", getattr(self, name))
        for p in KINO_PREFIX.values():
            lo, hi = getattr(self, f"{p}_min_steps"), getattr(self, f"{p}_max_steps")
            if lo > hi:
                raise ValueError(f"RRTConfig.{p}_min_steps must be <= {p}_max_steps, got "
                                 f"{lo!r} > {hi!r}")
        if not isinstance(self.sst_prune, bool):
            raise ValueError(f"RRTConfig.sst_prune must be a bool, got {self.sst_prune!r}")
        if not isinstance(self.tolerances, Tolerances):
            raise ValueError(f"RRTConfig.tolerances must be a Tolerances, got {self.tolerances!r}")

    def with_(self, **kw) -> RRTConfig:
        return replace(self, **kw)

    def kinodynamic(self, planner: str) -> KinodynamicSettings:
        """The budget and propagation settings of kinodynamic ``planner`` (RRT, SST, KPIECE1)."""
        if planner not in KINO_PREFIX:
            raise ValueError(f"planner on space 'control' must be one of "
                             f"{KINODYNAMIC_PLANNERS}, got {planner!r}")
        p = KINO_PREFIX[planner]
        return KinodynamicSettings(*(getattr(self, f"{p}_{f}") for f in (
            "iterations", "propagation_steps", "min_steps", "max_steps")))

    def with_kinodynamic(self, planner: str, **kw) -> RRTConfig:
        """A copy with ``planner``'s kinodynamic settings (``iterations``, ``propagation_steps``,
        ``min_steps``, ``max_steps``) replaced."""
        self.kinodynamic(planner)
        bad = set(kw) - set(KinodynamicSettings.__dataclass_fields__)
        if bad:
            raise ValueError(f"kinodynamic setting must be one of "
                             f"{tuple(KinodynamicSettings.__dataclass_fields__)}, got {sorted(bad)}")
        return replace(self, **{f"{KINO_PREFIX[planner]}_{k}": v for k, v in kw.items()})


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
    #: kinodynamic planners, per segment planned: iterations run, wall and CPU seconds, solved,
    #: and whether the budget (or time limit) stopped it
    segments: list[dict[str, Any]] = field(default_factory=list)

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
    """The termination condition: counts the planner's iterations, stops at the budget (or, with
    ``time_limit_s``, after that many seconds of this process's CPU time from :meth:`start`), and
    notes the first iteration (and time) at which an exact solution exists (RRT*)."""

    def __init__(self, budget: int, planner, name: str, time_limit_s: float | None = None) -> None:
        self.budget, self.n = budget, 0
        self.planner, self.name = planner, name
        self.time_limit_s = time_limit_s
        self.first_iter: int | None = None
        self.first_time: float | None = None
        self.stopped = False
        self.start()

    def start(self) -> None:
        self.t0, self.c0 = time.perf_counter(), time.process_time()

    @property
    def cpu_s(self) -> float:
        return time.process_time() - self.c0

    def __call__(self) -> bool:
        if self.name == "RRTstar" and self.first_iter is None and self.n > 0:
            if math.isfinite(self.planner.bestCost().value()):
                self.first_iter, self.first_time = self.n, time.perf_counter() - self.t0
        self.n += 1
        self.stopped = self.n > self.budget or (
            self.time_limit_s is not None and self.cpu_s > self.time_limit_s)
        return self.stopped

    @property
    def iterations_run(self) -> int:
        """Iterations the planner ran (the last evaluation that stopped it starts none)."""
        return self.n - 1 if self.stopped else self.n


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


def _goal_excess(x: float, y: float, phi: float, v: float, wp, tol: tuple) -> float:
    """The kinodynamic planners' goal distance: the sum of the EV-aligned deviations' excess over
    their tolerances, each in units of its tolerance -- 0 exactly when the paper's goal holds."""
    gx, gy, gphi, gv = wp
    c, s = math.cos(phi), math.sin(phi)
    dx, dy = gx - x, gy - y
    dev = (c * dx + s * dy, -s * dx + c * dy, math.remainder(gphi - phi, 2 * math.pi), gv - v)
    return sum(max(0.0, abs(d) - t) / t for d, t in zip(dev, tol, strict=True))


def control_distance(a: np.ndarray, b: np.ndarray, speed_weight: float) -> np.ndarray:
    """The kinodynamic state space's metric between states ``(x, y, phi, v, a0)`` (broadcast over
    leading axes): OMPL's compound distance ``|dxy| + 0.5 |dphi| + speed_weight |(dv, da0)|``
    (SE(2) weights 1 and 0.5, the heading difference wrapped), vectorised for the Python SST."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    dphi = np.abs(np.remainder(d[..., 2] + math.pi, 2 * math.pi) - math.pi)
    return (np.hypot(d[..., 0], d[..., 1]) + 0.5 * dphi
            + speed_weight * np.hypot(d[..., 3], d[..., 4]))


class _Problem:
    """What every kinodynamic planner of a run shares: the validity check (box, |v| bound,
    chassis), the propagator (:meth:`step`: ``n`` Euler steps of ``ts``, one control held),
    the goal tolerances and the OMPL state space (built per segment; KPIECE1's projection on it)."""

    def __init__(self, scenario: Scenario, cfg: RRTConfig, planner: str) -> None:
        self.vp = scenario.vehicle
        self.cfg = cfg
        self.planner = planner
        self.chk = ValidityChecker(scenario, cfg.margin_m)
        self.ts = cfg.ts
        self.rate = self.vp.rate_limit(cfg.ts)
        self.vmax = cfg.v_max_kmh * KMH
        self.ks = cfg.kinodynamic(planner)
        t = cfg.tolerances
        self.tol = (t.xi, t.eta, t.phi, t.v)

    def valid(self, st: tuple) -> bool:
        return abs(st[3]) <= self.vmax and self.chk.valid_cog(st[0], st[1], st[2])

    def step(self, st: tuple, c0: float, c1: float, n: int) -> tuple:
        vp, ts, rate = self.vp, self.ts, self.rate
        for _ in range(n):
            st = _propagate_one(*st, c0, c1, vp, ts, rate)
        return st

    def ompl_space(self, ob):
        space = ob.CompoundStateSpace()
        se2 = _space(ob, "se2", 1.0, self.chk.bounds)
        rv = ob.RealVectorStateSpace(2)
        b = ob.RealVectorBounds(2)
        b.setLow(0, -self.vmax)
        b.setHigh(0, self.vmax)
        b.setLow(1, -1.0)
        b.setHigh(1, 1.0)
        rv.setBounds(b)
        space.addSubspace(se2, 1.0)
        space.addSubspace(rv, self.cfg.control_speed_weight)
        if self.planner == "KPIECE1":
            # KPIECE1's grid: the SE(2) part's default projection (x, y), square cells of
            # kpiece_cell_m; set on the subspace's own projection, which SubspaceProjection
            # evaluator copies its cell sizes from
            se2.setup()
            p = se2.getDefaultProjection()
            p.setCellSizes(0, self.cfg.kpiece_cell_m)
            p.setCellSizes(1, self.cfg.kpiece_cell_m)
            space.registerDefaultProjection(ob.SubspaceProjectionEvaluator(space, 0))
        return space


def _ompl_control_segment(pb: _Problem, cur: tuple, wp: np.ndarray, counter: _Counter):
    """One waypoint segment with OMPL's control RRT or KPIECE1; returns (exact, status, the
    controls of the solution path -- exact or OMPL's approximate one -- as (c0, c1, Euler
    steps))."""
    ob, _, oc, _ = _ompl()
    space = pb.ompl_space(ob)
    cs = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(-1.0)
    cb.setHigh(1.0)
    cs.setBounds(cb)
    ss = oc.SimpleSetup(cs)
    n_euler = pb.ks.propagation_steps
    ts = pb.ts

    def valid(s) -> bool:
        p, r = s[0], s[1]
        return pb.valid((p.getX(), p.getY(), p.getYaw(), r[0], r[1]))

    def propagate(start, control, duration, out) -> None:
        p, r = start[0], start[1]
        st = pb.step((p.getX(), p.getY(), p.getYaw(), r[0], r[1]), control[0], control[1],
                     max(1, int(round(duration / ts))))
        o, q = out[0], out[1]
        o.setX(st[0])
        o.setY(st[1])
        o.setYaw(_yaw(st[2]))
        q[0] = st[3]
        q[1] = st[4]

    ss.setStateValidityChecker(valid)
    ss.setStatePropagator(propagate)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(ts * n_euler)
    si.setMinMaxControlDuration(pb.ks.min_steps, pb.ks.max_steps)
    start = space.allocState()
    start[0].setX(cur[0])
    start[0].setY(cur[1])
    start[0].setYaw(_yaw(cur[2]))
    start[1][0] = cur[3]
    start[1][1] = cur[4]
    ss.setStartState(start)
    goal = _WaypointGoal(si, space, np.asarray(wp, float), pb.tol)
    ss.setGoal(goal)
    pl = getattr(oc, pb.planner)(si)
    ss.setPlanner(pl)
    ss.setup()
    counter.planner = pl
    counter.start()
    status = ss.solve(ob.PlannerTerminationCondition(counter))
    exact = bool(ss.haveExactSolutionPath())
    controls = []
    if ss.haveSolutionPath():
        path = ss.getSolutionPath()
        for i in range(path.getControlCount()):
            c = path.getControl(i)
            controls.append((float(c[0]), float(c[1]),
                             int(round(path.getControlDuration(i) / ts))))
    del ss, pl, si, space, goal
    return exact, status.asString(), controls


class _SSTTree:
    """SST's node or witness set with the exact nearest-neighbour queries OMPL's GNAT answers,
    by brute force: growable columns (position as a complex number, phi wrapped, v, a0), cost and
    active flag.  A query computes ``|dxy|`` (a lower bound of :func:`control_distance`) for all
    entries and the full metric only where that bound allows (inactive entries sit at infinity)."""

    def __init__(self, w: float, cap: int = 4096) -> None:
        self.w, self.n = w, 0
        self.c = np.zeros(cap, dtype=complex)
        self.r = np.zeros((3, cap))  # phi, v, a0
        self.cost = np.zeros(cap)
        self.active = np.zeros(cap, dtype=bool)

    def add(self, st, cost: float = 0.0) -> int:
        if self.n == len(self.cost):
            self.c, self.r, self.cost, self.active = (
                np.concatenate([a, np.zeros_like(a)], axis=-1)
                for a in (self.c, self.r, self.cost, self.active))
        i = self.n
        self.c[i] = complex(st[0], st[1])
        self.r[:, i] = (_wrap_pi(st[2]), st[3], st[4])
        self.cost[i] = cost
        self.active[i] = True
        self.n += 1
        return i

    def deactivate(self, i: int) -> None:
        self.active[i] = False
        self.c[i] = complex(math.inf, math.inf)

    def state(self, i: int) -> tuple:
        return (self.c[i].real, self.c[i].imag, *(float(u) for u in self.r[:, i]))

    def _full(self, idx: np.ndarray, st, dxy: np.ndarray) -> np.ndarray:
        p, v, a = self.r[:, idx]
        dp = np.abs(p - _wrap_pi(st[2]))
        return dxy[idx] + 0.5 * np.minimum(dp, 2 * math.pi - dp) + self.w * np.hypot(
            v - st[3], a - st[4])

    def within(self, st, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Indices of the active entries within ``radius`` of ``st`` and their distances, and
        ``|dxy|`` of every entry."""
        dxy = np.abs(self.c[:self.n] - complex(st[0], st[1]))
        idx = np.flatnonzero(dxy <= radius)
        if not len(idx):
            return idx, dxy[idx], dxy
        d = self._full(idx, st, dxy)
        keep = d <= radius
        return idx[keep], d[keep], dxy

    def nearest(self, st, dxy: np.ndarray) -> int:
        """The nearest active entry, given ``|dxy|`` from :meth:`within`."""
        k = int(np.argmin(dxy))
        p, v, a = self.r[:, k]
        dp = abs(p - _wrap_pi(st[2]))
        bound = dxy[k] + 0.5 * min(dp, 2 * math.pi - dp) + self.w * math.hypot(
            v - st[3], a - st[4])
        idx = np.flatnonzero(dxy <= bound)
        return int(idx[np.argmin(self._full(idx, st, dxy))])


def _wrap_pi(phi: float) -> float:
    """``phi`` in [-pi, pi) (scalar, as :func:`_yaw`, without NumPy)."""
    w = math.remainder(phi, 2 * math.pi)
    return w - 2 * math.pi if w >= math.pi else w


def _sst_segment(pb: _Problem, cur: tuple, wp: np.ndarray, counter: _Counter,
                 rng: np.random.Generator):
    """One waypoint segment with SST (Li, Littlefield and Bekris 2016), transcribed from OMPL's
    ``control/planners/sst/src/SST.cpp`` (OMPL 2.0.1's Python bindings give ``ompl.control.SST``
    no constructor): goal bias 0.05; the parent is the cheapest active node within
    ``sst_selection_radius`` of a uniform sample (else the nearest active node); a uniform
    control for a uniform duration, kept only if valid throughout; a witness within
    ``sst_selection_radius / 2`` (OMPL's ratio) keeps only its cheapest representative; cost is
    the path length in the space's metric (:func:`control_distance`), as OMPL's default
    objective.  With ``sst_prune`` the replaced representative is deactivated and inactive leaves
    removed, as in the paper (OMPL's loop never sets a node inactive).  It stops at the first
    solution, as the other planners do.  Same return as :func:`_ompl_control_segment`."""
    cfg, ks = pb.cfg, pb.ks
    r_sel = cfg.sst_selection_radius
    r_prune = 0.5 * r_sel
    lo = np.array([pb.chk.bounds[0], pb.chk.bounds[2], -math.pi, -pb.vmax, -1.0])
    span = np.array([pb.chk.bounds[1], pb.chk.bounds[3], math.pi, pb.vmax, 1.0]) - lo
    goal_state = (float(wp[0]), float(wp[1]), _wrap_pi(float(wp[2])), float(wp[3]), 0.0)
    nodes, wit = _SSTTree(cfg.control_speed_weight), _SSTTree(cfg.control_speed_weight)
    parent, ctrl, children, rep = [-1], [(0.0, 0.0, 0)], [0], [0]
    nodes.add(cur)
    wit.add(cur)
    solution, approx, approx_d = -1, -1, math.inf
    counter.start()
    while not counter():
        xs = goal_state if rng.random() < 0.05 else tuple(lo + span * rng.random(5))
        idx, _, dxy = nodes.within(xs, r_sel)
        if len(idx):  # the cheapest in the selection radius (the first of equals)
            j = int(idx[np.argmin(nodes.cost[idx])])
        else:
            j = nodes.nearest(xs, dxy)
        c0, c1 = rng.uniform(-1.0, 1.0, 2).tolist()
        cd = int(rng.integers(ks.min_steps, ks.max_steps + 1))
        st = nodes.state(j)
        ok = True
        for _ in range(cd):
            st = pb.step(st, c0, c1, ks.propagation_steps)
            if not pb.valid(st):
                ok = False
                break
        if not ok:
            continue
        new_cost = nodes.cost[j] + float(
            control_distance(nodes.state(j), st, cfg.control_speed_weight))
        widx, wd, _ = wit.within(st, r_prune)
        fresh = not len(widx)
        if not fresh:
            wi = int(widx[np.argmin(wd)])
            if not new_cost < nodes.cost[rep[wi]]:
                continue
        old = -1
        if fresh:
            wi = wit.add(st)
            rep.append(-1)
        else:
            old = rep[wi]
        i = nodes.add(st, new_cost)
        parent.append(j)
        ctrl.append((c0, c1, cd))
        children.append(0)
        children[j] += 1
        rep[wi] = i
        dist = _goal_excess(st[0], st[1], st[2], st[3], wp, pb.tol)
        if dist == 0.0:
            solution = i
            break
        if dist < approx_d:
            approx, approx_d = i, dist
        if cfg.sst_prune and old >= 0:
            nodes.deactivate(old)
            while old > 0 and not nodes.active[old] and children[old] == 0:
                children[parent[old]] -= 1
                old = parent[old]
    end = solution if solution >= 0 else approx
    chain = []
    while end > 0:
        c0, c1, cd = ctrl[end]
        chain.append((c0, c1, cd * ks.propagation_steps))
        end = parent[end]
    status = ("Exact solution" if solution >= 0 else
              "Approximate solution" if approx >= 0 else "No solution")
    return solution >= 0, status, chain[::-1]


def _plan_control(scenario: Scenario, cfg: RRTConfig, seed: int, planner: str = "RRT",
                  time_limit_s: float | None = None) -> RRTResult:
    """A kinodynamic planner (RRT, SST or KPIECE1) on the control space, waypoint by waypoint,
    each segment from where the previous one ended; ``time_limit_s`` adds a limit of CPU seconds
    per segment (the tuning's, :func:`tune_kinodynamic`; the iteration budget still applies)."""
    pb = _Problem(scenario, cfg, planner)
    seed_ompl(seed)
    rng = np.random.default_rng(seed)
    budget = pb.ks.iterations
    z0 = scenario.mission.start
    cur = (float(z0[0]), float(z0[1]), float(z0[2]), float(z0[3]), 0.0)
    rows: list[tuple] = []  # (x, y, phi, v, a0_applied, a1, waypoint)
    t_plan, iters, iters_total = 0.0, 0, 0
    success, reason = True, "all waypoints reached"
    segments = []
    for k, wp in enumerate(scenario.mission.waypoints):
        counter = _Counter(budget, None, planner, time_limit_s)
        if planner == "SST":
            exact, status, controls = _sst_segment(pb, cur, wp, counter, rng)
        else:
            exact, status, controls = _ompl_control_segment(pb, cur, wp, counter)
        elapsed, cpu = time.perf_counter() - counter.t0, counter.cpu_s
        iters_total += counter.iterations_run
        segments.append(dict(waypoint=k, iterations=counter.iterations_run, wall_s=elapsed,
                             cpu_s=cpu, solved=exact, stopped=counter.stopped))
        st = cur
        for c0, c1, n in controls:
            for _ in range(n):
                nxt = _propagate_one(*st, c0, c1, pb.vp, pb.ts, pb.rate)
                rows.append((*st[:4], nxt[4], c1, k))
                st = nxt
        cur = st
        if not exact:
            success = False
            limit = f"{budget} iterations" + (
                f" or {time_limit_s:g} CPU s" if time_limit_s is not None else "")
            reason = f"waypoint {k}: no exact solution in {limit} ({status})"
            break
        t_plan += elapsed
        iters += counter.n
    rows.append((*cur[:4], math.nan, math.nan, len(scenario.mission.waypoints) - 1
                 if success else k))
    arr = np.array(rows, dtype=float)
    steps = pd.DataFrame(dict(t=np.arange(len(arr)) * pb.ts, x=arr[:, 0], y=arr[:, 1],
                              phi=arr[:, 2], v=arr[:, 3], a0=arr[:, 4], a1=arr[:, 5],
                              waypoint=arr[:, 6].astype(int)))
    if success:
        success, reason = _verify_control(steps, scenario, cfg, pb.chk)
    metrics = control_metrics(steps, pb.vp, pb.ts)
    return RRTResult(scenario, cfg, int(seed), planner, "control", success, reason, steps,
                     t_plan if success else math.nan, iters if success else -1, iters_total,
                     metrics, segments)


def _verify_control(steps, scenario, cfg, chk) -> tuple[bool, str]:
    """Collision-free at every Euler step and each waypoint within the paper's tolerances at the
    state where its segment ended."""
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

        ``distanceGoal`` is :func:`_goal_excess` (0 inside).  OMPL 2.0.1's ``isSatisfied`` is
        ``distanceGoal < threshold`` (strict: a threshold of 0 is never satisfied), so the
        threshold is the smallest positive double and ``isSatisfied`` is exactly "excess 0",
        i.e. :func:`nnsample.features.reached`; OMPL also uses the distance to pick the
        approximate solution.  Its goal samples are the waypoint itself."""

        def __init__(self, si, space, wp: np.ndarray, tol: tuple) -> None:
            super().__init__(si)
            self.setThreshold(math.ulp(0.0))
            self.wp = tuple(float(u) for u in wp)
            self.tol = tol

        def distanceGoal(self, s) -> float:
            p, r = s[0], s[1]
            return _goal_excess(p.getX(), p.getY(), p.getYaw(), r[0], self.wp, self.tol)

        def sampleGoal(self, s) -> None:
            p, r = s[0], s[1]
            p.setX(self.wp[0])
            p.setY(self.wp[1])
            p.setYaw(_yaw(self.wp[2]))
            r[0] = self.wp[3]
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
    see the module docstring.  On ``space="control"`` the planner is one of
    :data:`KINODYNAMIC_PLANNERS` (RRT, SST, KPIECE1)."""
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {scenario!r}")
    config = config or RRTConfig()
    if not isinstance(config, RRTConfig):
        raise ValueError(f"config must be an RRTConfig, got {config!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if space == "control":
        if planner not in KINODYNAMIC_PLANNERS:
            raise ValueError(f"planner on space 'control' must be one of "
                             f"{KINODYNAMIC_PLANNERS}, got {planner!r}")
        return _plan_control(scenario, config, int(seed), planner)
    if space not in GEOMETRIC_SPACES:
        raise ValueError(f"space must be one of {GEOMETRIC_SPACES + ('control',)}, got {space!r}")
    if planner not in GEOMETRIC_PLANNERS:
        raise ValueError(f"planner must be one of {GEOMETRIC_PLANNERS}, got {planner!r}")
    return _plan_geometric(scenario, planner, space, config, int(seed))


#: the RRTConfig fields every run depends on, and those of each family (:func:`config_fields`)
_SHARED_FIELDS = ("margin_m", "tolerances")
_GEOMETRIC_FIELDS = ("iterations", "rrtstar_iterations", "goal_threshold", "check_resolution_m",
                     "verify_resolution_m", "speed_kmh", "ts")
_KINODYNAMIC_FIELDS = ("ts", "v_max_kmh", "control_speed_weight")


def config_fields(planner: str, space: str) -> tuple[str, ...]:
    """The :class:`RRTConfig` fields whose values the rows of (``planner``, ``space``) depend on
    (merging a run into stored results keeps other rows only where these agree)."""
    if (planner, space) not in COMBINATIONS:
        raise ValueError(f"(planner, space) must be one of {COMBINATIONS}, got "
                         f"{(planner, space)!r}")
    if space != "control":
        return _SHARED_FIELDS + _GEOMETRIC_FIELDS
    own = tuple(f for f in RRTConfig.__dataclass_fields__
                if f.startswith(KINO_PREFIX[planner] + "_") and f != "control_speed_weight")
    return _SHARED_FIELDS + _KINODYNAMIC_FIELDS + own


def config_dict(config: RRTConfig) -> dict[str, Any]:
    """``config`` as written to ``config.json`` (tolerances as a dict)."""
    cfg = asdict(config)
    cfg["tolerances"] = asdict(config.tolerances)
    return cfg


def _stored(target: Path) -> tuple[pd.DataFrame | None, pd.DataFrame | None, dict]:
    import json

    if not (target / "summary.csv").exists():
        return None, None, {}
    summary = pd.read_csv(target / "summary.csv")
    paths = pd.read_csv(target / "paths.csv") if (target / "paths.csv").exists() else None
    cfg = (json.loads((target / "config.json").read_text())
           if (target / "config.json").exists() else {})
    return summary, paths, cfg


def _order(df: pd.DataFrame) -> pd.DataFrame:
    rank = {c: i for i, c in enumerate(COMBINATIONS)}
    key = [rank.get((p, s), len(rank)) for p, s in zip(df["planner"], df["space"], strict=True)]
    return (df.assign(_rank=key).sort_values(["_rank", "seed"], kind="stable")
            .drop(columns="_rank").reset_index(drop=True))


def run_experiment(experiment: str, seeds: int = 10, config: RRTConfig | None = None,
                   combinations=COMBINATIONS, out_dir: Path | str | None = None,
                   progress: bool = False, resume: bool = False
                   ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every (planner, space) of ``combinations`` on ``experiment`` for seeds ``0 .. seeds-1``.

    Returns ``(summary, paths)`` of this call's runs.  With ``out_dir`` it merges them into
    ``out_dir/rrt/<experiment>/summary.csv`` (:data:`SUMMARY_COLUMNS`), ``paths.csv`` (planner,
    space, seed and the steps' columns) and ``config.json``, by (planner, space, seed): stored
    rows of other keys are kept when the config fields they depend on (:func:`config_fields`)
    equal ``config``'s (else ``ValueError``: they would be described by a config that did not
    make them); the files are rewritten after each (planner, space).  ``resume`` reuses stored
    rows of this call's keys whose fields agree instead of running them again."""
    from .. import scenarios

    if experiment not in EXPERIMENTS:
        raise ValueError(f"experiment must be one of {', '.join(EXPERIMENTS)}, got {experiment!r}")
    check_positive_int("seeds", seeds)
    config = config or RRTConfig()
    combinations = [tuple(c) for c in combinations]
    for planner, space in combinations:
        config_fields(planner, space)
    target = None
    old_s, old_p, old_cfg = None, None, {}
    new_cfg = config_dict(config)
    if out_dir is not None:
        target = Path(out_dir) / "rrt" / experiment
        try:
            target.mkdir(parents=True, exist_ok=True)
            probe = target / ".write_probe"
            probe.write_text("")
            probe.unlink()
        except OSError as e:
            raise ValueError(f"out must be a writable folder, got {str(out_dir)!r} ({e})") from None
        old_s, old_p, old_cfg = _stored(target)

    def agrees(planner: str, space: str) -> bool:
        return all(f in old_cfg and old_cfg[f] == new_cfg[f] for f in config_fields(planner, space))

    keys = {(p, s, k) for p, s in combinations for k in range(seeds)}
    kept_s = kept_p = None
    if old_s is not None:
        own = [(p, s, int(k)) in keys for p, s, k in
               zip(old_s["planner"], old_s["space"], old_s["seed"], strict=True)]
        kept_s = old_s[~np.asarray(own, dtype=bool)]
        for (planner, space), _ in kept_s.groupby(["planner", "space"], sort=False):
            if not agrees(planner, space):
                bad = [f for f in config_fields(planner, space)
                       if old_cfg.get(f, "absent") != new_cfg[f]]
                raise ValueError(
                    f"out: {target / 'summary.csv'} keeps {planner}/{space} rows made with other "
                    f"{', '.join(bad)} than this config; run them too or write elsewhere")
        if old_p is not None:
            pk = set(zip(kept_s["planner"], kept_s["space"], kept_s["seed"].astype(int),
                         strict=True))
            mask = [(p, s, int(k)) in pk for p, s, k in
                    zip(old_p["planner"], old_p["space"], old_p["seed"], strict=True)]
            kept_p = old_p[np.asarray(mask, dtype=bool)]
    scen = scenarios.get(experiment)
    rows, paths = [], []

    def write() -> None:
        import json

        summary = pd.DataFrame(rows, columns=SUMMARY_COLUMNS)
        allp = pd.concat(paths, ignore_index=True) if paths else pd.DataFrame()
        if kept_s is not None and len(kept_s):
            summary = pd.concat([kept_s, summary], ignore_index=True)
        if kept_p is not None and len(kept_p):
            allp = pd.concat([kept_p, allp], ignore_index=True)
        summary, allp = _order(summary), _order(allp) if len(allp) else allp
        summary.to_csv(target / "summary.csv", index=False, float_format="%.6g")
        allp.to_csv(target / "paths.csv", index=False, float_format="%.5f")
        combos = [list(c) for c in COMBINATIONS
                  if ((summary.planner == c[0]) & (summary.space == c[1])).any()]
        cfg = dict(new_cfg, experiment=experiment, seeds=int(summary["seed"].nunique()),
                   ompl="2.0.1", combinations=combos)
        (target / "config.json").write_text(json.dumps(cfg, indent=1, sort_keys=True) + "\n")

    for planner, space in combinations:
        reuse = resume and old_s is not None and agrees(planner, space)
        for seed in range(seeds):
            if reuse:
                hit = old_s[(old_s.planner == planner) & (old_s.space == space)
                            & (old_s.seed == seed)]
                if len(hit) and old_p is not None:
                    rows.extend(hit.to_dict("records"))
                    paths.append(old_p[(old_p.planner == planner) & (old_p.space == space)
                                       & (old_p.seed == seed)])
                    continue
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
        if target is not None:
            write()
    summary = pd.DataFrame(rows, columns=SUMMARY_COLUMNS)
    allp = pd.concat(paths, ignore_index=True) if paths else pd.DataFrame()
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
        max_steer_rate_ratio_max=ok["max_steer_rate_ratio"].max(),
        jaggedness_median=ok["jaggedness"].median(),
        max_slip_deg_max=ok["max_slip_deg"].max(),
        jaggedness_median_all_runs=g["jaggedness"].median())


# ----------------------------------------------------------------------------- tuning
#: the control RRT's original settings and budget: the reference of the common time budget
REFERENCE = dict(planner="RRT", iterations=30000, propagation_steps=1, min_steps=1, max_steps=10)
#: stage 1 of :func:`tune_kinodynamic`: (propagation_steps, min_steps, max_steps) -- with T_s =
#: 0.1 s: steps of 0.1 s held 0.1-1 s, 0.1-2 s, 0.5-2 s; steps of 0.2 s held 0.2-2 s; of 0.5 s
#: held 0.5-2 s
PROPAGATION_GRID = ((1, 1, 10), (1, 1, 20), (1, 5, 20), (2, 1, 10), (5, 1, 4))
#: stage 2: SST's selection radius (pruning radius half of it) with pruning, then without
#: pruning at the best radius; KPIECE1's cell size (m)
SST_RADII = (0.1, 0.5, 1.0, 2.0)
KPIECE_CELLS = (0.25, 0.5, 2.0)
TUNING_COLUMNS = ["stage", "planner", "propagation_steps", "min_steps", "max_steps",
                  "sst_selection_radius", "sst_prune", "kpiece_cell_m", "experiment", "seed",
                  "success", "waypoints_reached", "plan_time_s", "iterations", "iterations_total",
                  "wall_s", "cpu_s", "limited_segments", "limited_iterations", "limited_cpu_s",
                  "reason"]


def _tuning_row(stage: str, planner: str, cfg: RRTConfig, experiment: str, seed: int,
                res: RRTResult, wall: float) -> dict[str, Any]:
    """One row of the tuning table (:data:`TUNING_COLUMNS`); ``limited_*``: the segments the
    budget or time limit stopped, their iterations and CPU seconds."""
    ks = cfg.kinodynamic(planner)
    lim = [g for g in res.segments if g["stopped"]]
    return dict(stage=stage, planner=planner, propagation_steps=ks.propagation_steps,
                min_steps=ks.min_steps, max_steps=ks.max_steps,
                sst_selection_radius=cfg.sst_selection_radius if planner == "SST" else math.nan,
                sst_prune=cfg.sst_prune if planner == "SST" else None,
                kpiece_cell_m=cfg.kpiece_cell_m if planner == "KPIECE1" else math.nan,
                experiment=experiment, seed=seed, success=res.success,
                waypoints_reached=sum(bool(g["solved"]) for g in res.segments),
                plan_time_s=res.plan_time_s, iterations=res.iterations,
                iterations_total=res.iterations_total, wall_s=wall,
                cpu_s=sum(g["cpu_s"] for g in res.segments), limited_segments=len(lim),
                limited_iterations=sum(g["iterations"] for g in lim),
                limited_cpu_s=sum(g["cpu_s"] for g in lim), reason=res.reason)


def _score(g: pd.DataFrame, n_wp: dict[str, int]) -> tuple[float, float, float]:
    """A setting's rank on its tuning runs: successes, then the mean fraction of waypoints
    reached, then the shorter median planning time of the successes."""
    frac = np.mean([r.waypoints_reached / n_wp[r.experiment] for r in g.itertuples()])
    t = g.loc[g.success.astype(bool), "plan_time_s"].median()
    return (float(g.success.sum()), float(frac), -float(t) if np.isfinite(t) else -math.inf)


def _tune_planner(planner: str, base: RRTConfig, run, W: float, n_wp: dict[str, int]
                  ) -> tuple[RRTConfig, pd.DataFrame]:
    """Stages 1 and 2 of :func:`tune_kinodynamic` for one planner: the best config, its runs."""
    best, best_score, best_df = base, None, None

    def consider(stage: str, cfg: RRTConfig) -> None:
        nonlocal best, best_score, best_df
        df = run(stage, planner, cfg.with_kinodynamic(planner, iterations=10**9), W)
        sc = _score(df, n_wp)
        if best_score is None or sc > best_score:
            best, best_score, best_df = cfg, sc, df

    for p_steps, lo, hi in PROPAGATION_GRID:
        consider("stage1", base.with_kinodynamic(planner, propagation_steps=p_steps,
                                                 min_steps=lo, max_steps=hi))
    stage1 = best
    if planner == "SST":
        for radius in SST_RADII:
            consider("stage2", stage1.with_(sst_selection_radius=radius))
        consider("stage2", best.with_(sst_prune=not best.sst_prune))
    elif planner == "KPIECE1":
        for cell in KPIECE_CELLS:
            consider("stage2", stage1.with_(kpiece_cell_m=cell))
    return best, best_df


def tune_kinodynamic(experiments: tuple[str, ...] = ("exp1", "exp5-2wp"),
                     seeds: tuple[int, ...] = (100, 101, 102), config: RRTConfig | None = None,
                     out_dir: Path | str | None = None, progress: bool = False
                     ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Tune the kinodynamic planners at a common time budget and calibrate their iteration
    budgets to it (seeds disjoint from the reported 0-9).  Time is this process's CPU time
    (``time.process_time``: a planner is one thread, and CPU time is what other jobs on a shared
    machine disturb least).

    1. The budget ``W``: the control RRT with its original settings (:data:`REFERENCE`, 30000
       iterations per segment) on ``experiments`` x ``seeds``; ``W`` is the median CPU time of
       the segments that ran the whole budget (this machine).
    2. Stage 1, per planner: every :data:`PROPAGATION_GRID` setting with ``W`` CPU seconds per
       segment (no iteration limit); stage 2 at each planner's stage-1 winner: SST's
       :data:`SST_RADII` (and no pruning at the best), KPIECE1's :data:`KPIECE_CELLS`.  A setting
       ranks by successes, then the mean fraction of waypoints reached, then the median planning
       time (:func:`_score`).
    3. Each planner's iteration budget: ``W`` x its iterations per CPU second at the chosen
       setting, measured on the tuning segments the time limit stopped.

    Returns ``(tuning, budget)``: one row per run (:data:`TUNING_COLUMNS`) and one per planner
    (the chosen settings, ``W``, the rate, the iteration budget; ``RRTConfig``'s defaults are
    these).  With ``out_dir`` writes ``out_dir/rrt/kinodynamic_tuning.csv`` and
    ``kinodynamic_budget.csv``."""
    from .. import scenarios

    for e in experiments:
        if e not in EXPERIMENTS:
            raise ValueError(f"experiments must be among {', '.join(EXPERIMENTS)}, got {e!r}")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0:
            raise ValueError(f"seeds must be non-negative integers, got {s!r}")
    base = config or RRTConfig()
    scen = {e: scenarios.get(e) for e in experiments}
    n_wp = {e: len(scen[e].mission.waypoints) for e in experiments}
    rows: list[dict[str, Any]] = []

    def run(stage: str, planner: str, cfg: RRTConfig, limit: float | None) -> pd.DataFrame:
        out = []
        for e in experiments:
            for seed in seeds:
                t0 = time.perf_counter()
                res = _plan_control(scen[e], cfg, int(seed), planner, time_limit_s=limit)
                wall = time.perf_counter() - t0
                out.append(_tuning_row(stage, planner, cfg, e, int(seed), res, wall))
                if progress:
                    ks = cfg.kinodynamic(planner)
                    extra = (f" r={cfg.sst_selection_radius:g} prune={cfg.sst_prune}"
                             if planner == "SST" else
                             f" cell={cfg.kpiece_cell_m:g}" if planner == "KPIECE1" else "")
                    print(f"tune {stage:9s} {planner:8s} x{ks.propagation_steps} "
                          f"{ks.min_steps}-{ks.max_steps}{extra} {e} seed {seed}: "
                          f"{'ok ' if res.success else 'FAIL'} {wall:6.2f} s", flush=True)
        rows.extend(out)
        return pd.DataFrame(out)

    ref = REFERENCE
    ref_cfg = base.with_kinodynamic("RRT", iterations=ref["iterations"],
                                    propagation_steps=ref["propagation_steps"],
                                    min_steps=ref["min_steps"], max_steps=ref["max_steps"])
    r = run("reference", "RRT", ref_cfg, None)
    full = r[r.limited_segments > 0]
    if not len(full):
        raise ValueError("tuning: no reference segment ran its whole budget; W is undefined")
    W = float(np.median((full.limited_cpu_s / full.limited_segments).to_numpy()))
    budget_rows = [dict(planner="reference", propagation_steps=ref["propagation_steps"],
                        min_steps=ref["min_steps"], max_steps=ref["max_steps"],
                        sst_selection_radius=math.nan, sst_prune=None, kpiece_cell_m=math.nan,
                        time_budget_cpu_s=W, iterations_per_cpu_s=ref["iterations"] / W,
                        iterations=ref["iterations"], runs=len(r),
                        successes=int(r.success.sum()))]
    for planner in KINODYNAMIC_PLANNERS:
        best, best_df = _tune_planner(planner, base, run, W, n_wp)
        lim = best_df[best_df.limited_segments > 0]
        rate = (float(np.median(lim.limited_iterations / lim.limited_cpu_s)) if len(lim) else
                float(np.median(best_df.iterations_total / best_df.cpu_s)))
        ks = best.kinodynamic(planner)
        is_ref = planner == ref["planner"] and all(
            getattr(ks, f) == ref[f] for f in ("propagation_steps", "min_steps", "max_steps"))
        # the reference's own budget is W's definition, not its measured rate
        iters = ref["iterations"] if is_ref else int(round(W * rate))
        budget_rows.append(dict(
            planner=planner, propagation_steps=ks.propagation_steps, min_steps=ks.min_steps,
            max_steps=ks.max_steps,
            sst_selection_radius=best.sst_selection_radius if planner == "SST" else math.nan,
            sst_prune=best.sst_prune if planner == "SST" else None,
            kpiece_cell_m=best.kpiece_cell_m if planner == "KPIECE1" else math.nan,
            time_budget_cpu_s=W, iterations_per_cpu_s=rate, iterations=iters, runs=len(best_df),
            successes=int(best_df.success.sum())))
    tuning = pd.DataFrame(rows, columns=TUNING_COLUMNS)
    budget = pd.DataFrame(budget_rows)
    if out_dir is not None:
        target = Path(out_dir) / "rrt"
        try:
            target.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ValueError(f"out must be a writable folder, got {str(out_dir)!r} ({e})") from None
        tuning.to_csv(target / "kinodynamic_tuning.csv", index=False, float_format="%.6g")
        budget.to_csv(target / "kinodynamic_budget.csv", index=False, float_format="%.6g")
    return tuning, budget


def config_from_budget(budget: pd.DataFrame, config: RRTConfig | None = None) -> RRTConfig:
    """``config`` (default ``RRTConfig()``) with the kinodynamic budgets and settings of a
    :func:`tune_kinodynamic` budget table (``data/rrt/kinodynamic_budget.csv``)."""
    cfg = config or RRTConfig()
    for r in budget.itertuples():
        if r.planner not in KINODYNAMIC_PLANNERS:
            continue
        cfg = cfg.with_kinodynamic(r.planner, iterations=int(r.iterations),
                                   propagation_steps=int(r.propagation_steps),
                                   min_steps=int(r.min_steps), max_steps=int(r.max_steps))
        if r.planner == "SST":
            cfg = cfg.with_(sst_selection_radius=float(r.sst_selection_radius),
                            sst_prune=str(r.sst_prune) == "True")
        if r.planner == "KPIECE1":
            cfg = cfg.with_(kpiece_cell_m=float(r.kpiece_cell_m))
    return cfg
