"""Independent verification of closed-loop results (not the planner's collision code).

For every stored run (``DIR/NAME/seeds/seed_K.csv``) and its scenario:

* **collisions** with shapely: the chassis polygon at every recorded pose *and* at poses
  interpolated between consecutive records (linear in x, y, phi) so densely that no point of
  the chassis moves more than ``max_gap`` (5 cm) between two checks, against every true obstacle
  point (moving points at their true positions, hidden points included) and the road bounds;
* **success re-derived** from the states: the waypoints are reached in order within tolerance
  (:func:`nnsample.world.features.reached`), and the run ends at the last one;
* **limits**: ``|a| <= 1``, the per-step steering-rate limit, and the plant equation
  ``z_{t+1} = f(z_t, a_t)`` at every step.

A CommonRoad scenario (one with a ``world``) is checked against its real obstacle shapes over
time and its road with ``commonroad-drivability-checker``, and its success re-derived with
CommonRoad's ``GoalRegion.is_reached`` (:meth:`nnsample.world.commonroad.CommonRoadWorld.verify`);
the limits as above.

**The safety margin** (``PlannerConfig.safety_margin_m``, read from the run's ``run.json``;
0 for runs that predate it): reported apart from the collisions, as whether the minimum
clearance (the true chassis to the nearest true obstacle point or shape, road bounds included)
is at least the margin, :data:`MARGIN_TOL_M` (1 mm) allowed for the float32 rollouts the plan
came from (:func:`kept_margin`), and refined to 1 mm wherever the checks 5 cm apart come near
the margin (:func:`refine_near_margin`).  A run that misses its margin without touching anything is
``ok`` (no problem) with ``margin_kept`` false.

``python -m nnsample verify DIR [NAME ...] [--write FILE]`` prints one line per run with its
minimum clearance (``--write`` also stores the verdicts as CSV: ``data/verification.csv`` is the
committed record that ``make test`` checks the committed results against).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import shapely
from shapely.geometry import LineString, Polygon

from nnsample.world import scenarios
from nnsample.world.features import Tolerances, reached
from nnsample.world.mission import Scenario
from nnsample.world.model import VehicleParams, chassis_world, step

#: m: the clearance a run may fall short of its safety margin by and still keep it (the plan is
#: checked in float32, the plant integrated in float64)
MARGIN_TOL_M = 1e-3


def kept_margin(clearance_m: float, margin_m: float, tol: float = MARGIN_TOL_M) -> bool:
    """Did a run whose minimum clearance is ``clearance_m`` keep the safety margin ``margin_m``
    (within ``tol``)?  Always with no margin."""
    return margin_m <= 0.0 or clearance_m >= margin_m - tol


def refine_near_margin(clear_at, z: np.ndarray, ts: float, interval_min: np.ndarray,
                       move: np.ndarray, margin_m: float, max_gap: float,
                       fine_gap: float = MARGIN_TOL_M) -> float:
    """The least clearance over the intervals between records ``k, k + 1`` whose sampled
    clearance (``interval_min[k]``, checks ``max_gap`` apart) comes within ``max_gap`` of the
    margin, resampled so that nothing moves more than ``fine_gap`` between two checks (the
    sampled clearance is then within ``fine_gap / 2`` of the continuous one: a distance moves at
    most as fast as the chassis and the points); ``clear_at(pose, t)`` is one check's clearance,
    ``move[k]`` the farthest anything moves in interval ``k``.  Infinity where none comes near."""
    best = math.inf
    for k in np.nonzero(interval_min < margin_m + max_gap)[0]:
        nsub = max(1, int(math.ceil(move[k] / fine_gap)))
        for j in range(nsub + 1):
            f = j / nsub
            pose = (1 - f) * z[k, :3] + f * z[k + 1, :3]
            best = min(best, clear_at(pose, (k + f) * ts))
    return best


@dataclass
class Verdict:
    name: str
    seed: int
    ok: bool
    success: bool
    min_clearance_m: float
    problems: list[str]
    margin_m: float = 0.0  # the run's PlannerConfig.safety_margin_m

    @property
    def margin_kept(self) -> bool:
        """The minimum clearance is at least the safety margin (:func:`kept_margin`)."""
        return kept_margin(self.min_clearance_m, self.margin_m)

    def line(self) -> str:
        state = "OK " if self.ok else "BAD"
        margin = ""
        if self.margin_m > 0:
            margin = f" margin={self.margin_m:g} m {'kept' if self.margin_kept else 'NOT kept'}"
        return (f"{state} {self.name} seed {self.seed}: success={self.success} "
                f"min_clearance={self.min_clearance_m:.3f} m{margin}"
                + ("" if self.ok else " | " + "; ".join(self.problems)))


def road_lines(sc: Scenario) -> list[LineString]:
    return [] if sc.road_bounds is None else [LineString([(p, q), (r, s)])
                                              for p, q, r, s in sc.road_bounds]


def chassis_contact(sc: Scenario, pose: np.ndarray, t: float,
                    bounds: list[LineString]) -> tuple[float, bool, bool]:
    """The chassis at ``pose`` and time ``t`` against the scenario's true points (hidden ones
    included) and road bounds: (clearance, a point strictly inside, a bound crossing it).  With
    a world: its real shapes at ``t`` and its road (an obstacle overlapped, the road left)."""
    if sc.world is not None:
        return sc.world.contact(pose, t, sc.vehicle)
    poly = Polygon(chassis_world(pose, sc.vehicle))
    clear, point_hit, bound_hit = math.inf, False, False
    pts = sc.points_at(t, hidden=True)
    if len(pts):
        geoms = shapely.points(pts[:, :2])
        clear = float(np.min(shapely.distance(poly, geoms)))
        point_hit = bool(np.any(shapely.contains_properly(poly, geoms)))
    for line in bounds:
        clear = min(clear, poly.distance(line))
        bound_hit |= poly.intersects(line) and not poly.touches(line)
    return clear, point_hit, bound_hit


def _chassis_reach(vp: VehicleParams) -> float:
    return float(np.max(np.hypot(*np.asarray(vp.chassis).T)))


def verify_steps(sc: Scenario, df: pd.DataFrame, ts: float = 0.1,
                 tol: Tolerances = Tolerances(), claimed_success: bool | None = None,
                 max_gap: float = 0.05, margin_m: float = 0.0) -> tuple[bool, float, list[str]]:
    """(re-derived success, min clearance, problems) for one run's step records.  With a safety
    margin ``margin_m > 0`` the clearance is refined where it comes near the margin
    (:func:`refine_near_margin`, to 1 mm), so that :func:`kept_margin` judges it to 0.5 mm;
    without one it is the checks' ``max_gap`` apart, as always."""
    vp = sc.vehicle
    problems: list[str] = []
    z = df[["x", "y", "phi", "v"]].to_numpy(float)
    a = df[["a0", "a1"]].to_numpy(float)[:-1]
    if not np.all(np.isfinite(z)):
        problems.append("non-finite state")
    if np.any(np.abs(a) > 1 + 1e-12):
        problems.append(f"control outside [-1, 1]: max |a| = {np.abs(a).max():.6f}")
    a0 = np.r_[0.0, a[:, 0]]
    rate = vp.rate_limit(ts)
    if np.any(np.abs(np.diff(a0)) > rate + 1e-9):
        problems.append(f"steering rate {np.abs(np.diff(a0)).max():.6f} > {rate:.6f} per step")
    if len(a):
        nxt = step(z[:-1], a, vp, ts)
        err = np.abs(nxt - z[1:]).max()
        if err > 1e-6:
            problems.append(f"states do not follow the model (max error {err:.2e})")
    if sc.world is not None:  # CommonRoad: its goal test, real shapes, the drivability checker
        success, min_clear, geo = sc.world.verify(z, vp, ts, max_gap, margin_m=margin_m)
        if claimed_success is not None and bool(claimed_success) != success:
            problems.append(f"claimed success={claimed_success} but GoalRegion.is_reached says "
                            f"{success}")
        uniq = list(dict.fromkeys(problems + geo))
        return success, min_clear, uniq[:5] + ([f"... {len(uniq) - 5} more"] if len(uniq) > 5 else [])
    # success, re-derived: waypoints in order
    wps = sc.mission.waypoints
    wp = 0
    for k in range(1, len(z)):
        if wp < len(wps) and reached(z[k], wps[wp], tol):
            wp += 1
    success = wp == len(wps)
    if claimed_success is not None and bool(claimed_success) != success:
        problems.append(f"claimed success={claimed_success} but states say {success}")
    # geometry
    reach_r = _chassis_reach(vp)
    bounds = road_lines(sc)
    min_clear = math.inf
    nothing = not len(sc.points_at(0.0, hidden=True)) and not bounds
    at = np.full(len(z), math.inf)  # each interval's least sampled clearance (with its start)
    moves = np.zeros(len(z))
    for k in range(0 if nothing else len(z)):
        nsub = 1
        if k + 1 < len(z):
            move = np.hypot(*(z[k + 1, :2] - z[k, :2])) + abs(z[k + 1, 2] - z[k, 2]) * reach_r
            moves[k] = move
            nsub = max(1, int(math.ceil(move / max_gap)))
        for j in range(nsub if k + 1 < len(z) else 1):
            f = j / nsub
            pose = z[k, :3] if f == 0 else (1 - f) * z[k, :3] + f * z[k + 1, :3]
            t = (k + f) * ts
            clear, point_hit, bound_hit = chassis_contact(sc, pose, t, bounds)
            min_clear = min(min_clear, clear)
            at[k] = min(at[k], clear)
            if point_hit:
                problems.append(f"collision with an obstacle point at t = {t:.2f} s")
            if bound_hit:
                problems.append(f"crosses a road bound at t = {t:.2f} s")
    if margin_m > 0 and len(z) > 1 and not nothing:
        interval = np.minimum(at[:-1], at[1:])  # an interval ends at the next record
        pts = sc.points_at(0.0, hidden=True)
        vmax = float(np.abs(pts[:, 3]).max()) if len(pts) else 0.0  # the points move too
        min_clear = min(min_clear, refine_near_margin(
            lambda pose, t: chassis_contact(sc, pose, t, bounds)[0], z, ts, interval,
            moves[:-1] + vmax * ts, margin_m, max_gap))
    # keep the first few problems only
    uniq = list(dict.fromkeys(problems))
    return success, min_clear, uniq[:5] + ([f"... {len(uniq) - 5} more"] if len(uniq) > 5 else [])


def verify_dir(dirpath: Path) -> list[Verdict]:
    dirpath = Path(dirpath)
    meta = json.loads((dirpath / "run.json").read_text())
    name = meta["settings"]["scenario"]
    sc = scenarios.get(name)
    cfg = meta["settings"].get("config") or {}
    ts = float(cfg.get("ts", 0.1))
    margin = float(cfg.get("safety_margin_m", 0.0))  # runs that predate it had none
    out = []
    for js in sorted((dirpath / "seeds").glob("seed_*.json"), key=lambda p: int(p.stem[5:])):
        row = json.loads(js.read_text())
        df = pd.read_csv(js.with_suffix(".csv"))
        success, clear, problems = verify_steps(sc, df, ts, claimed_success=row["success"],
                                                margin_m=margin)
        out.append(Verdict(name, int(row["seed"]), not problems, success, clear, problems,
                           margin))
    return out


LIMIT_WORDS = ("non-finite", "outside [-1, 1]", "steering rate", "do not follow", "claimed")


def verdict_row(v: Verdict) -> dict:
    return dict(scenario=v.name, seed=v.seed, ok=v.ok, success=v.success,
                min_clearance_m=round(v.min_clearance_m, 9), problems=" | ".join(v.problems),
                margin_m=v.margin_m, margin_kept=v.margin_kept)


def main(root: Path, names: list[str] | None = None, write: Path | None = None) -> int:
    root = Path(root)
    if (root / "run.json").exists():
        dirs = [root]
    else:
        dirs = sorted(p for p in root.iterdir() if (p / "run.json").exists()
                      and (not names or p.name in names))
    if not dirs:
        raise ValueError(f"no results (run.json) under {str(root)!r}")
    bad = 0
    rows = []
    for d in dirs:
        for v in verify_dir(d):
            print(v.line())
            bad += not v.ok
            rows.append(verdict_row(v))
    if write is not None:
        pd.DataFrame(rows).to_csv(write, index=False)
    return 1 if bad else 0
