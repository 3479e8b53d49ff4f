"""Per-run measurements and the paper's aggregates (FACTS.md).

``summarize(result)`` gives one row per seed (the columns of ``summary.csv``); ``aggregate``
gives the paper's numbers over all seeds: ``v_min / v_mean / v_max`` and ``P_min / P_mean /
P_max`` over all seeds' closed-loop speeds and path lengths, ``|y|_max`` over all seeds.

Definitions the paper leaves open:

* a *move* is a stretch driven in one direction, its length the distance driven (sum of
  ``v_k T_s``); moves shorter than 1 m are merged away, so that a creep at a standstill is no
  reversal.  A *direction reversal* is the boundary between two moves, and a *3-point turn* is
  a run with exactly two reversals.  The paper's own Experiment 1 seed 0 comes out as +10.3,
  -7.9, +3.7 m (tested);
* *collisions* counts the recorded poses whose chassis strictly contains a true obstacle point
  (hidden points included) or crosses a road bound; *min clearance* is the smallest
  chassis-to-point/bound distance over the run (shapely, independent of the planner's code);
* *smoothness* (jaggedness) is ``sum |Delta a[0]| + |Delta a[1]|`` over the run per metre driven.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from nnsample.common.units import to_kmh
from nnsample.planning.result import SimResult
from nnsample.world.features import wrap_angle
from nnsample.world.model import VehicleParams, kappa_max
from nnsample.world.verify import chassis_contact, road_lines

MIN_MOVE_M = 1.0


def moves(v: np.ndarray, ts: float = 0.1, min_move: float = MIN_MOVE_M) -> list[float]:
    """Signed lengths of the moves of a run (+ forward, - reverse), from the speeds ``v`` of its
    step records: step k drives ``v[k] T_s`` (forward Euler; the last record is the final
    state).  Moves shorter than ``min_move`` are dropped and their neighbours, when they now
    share a direction, join into one move."""
    d = np.asarray(v, dtype=float)[:-1] * ts
    raw: list[float] = []
    for a in d[d != 0]:
        if raw and (raw[-1] > 0) == (a > 0):
            raw[-1] += a
        else:
            raw.append(float(a))
    out: list[float] = []
    for m in raw:
        if abs(m) < min_move:
            continue
        if out and (out[-1] > 0) == (m > 0):
            out[-1] += m
        else:
            out.append(m)
    return out


def reversals(v: np.ndarray, ts: float = 0.1) -> int:
    """Direction reversals between moves of at least 1 m (:func:`moves`)."""
    return max(len(moves(v, ts)) - 1, 0)


def move_signs(v: np.ndarray, ts: float = 0.1) -> str:
    """The directions of a run's moves (:func:`moves`) in order: ``"+−+"`` for forward, reverse,
    forward (a minus sign, U+2212); ``""`` when it never moved 1 m."""
    return "".join("+" if m > 0 else "\u2212" for m in moves(v, ts))


def manoeuvre(v: np.ndarray, ts: float = 0.1) -> str:
    """A run's manoeuvre in words, from its moves: ``"3-point turn +−+"`` (exactly two
    reversals, :func:`reversals`), ``"forward only +"``, ``"reverse only −"``, else
    ``"<k> reversals <signs>"``."""
    signs = move_signs(v, ts)
    if not signs:
        return "no move"
    if len(signs) == 1:
        return f"{'forward' if signs == '+' else 'reverse'} only {signs}"
    k = len(signs) - 1
    return f"3-point turn {signs}" if k == 2 else f"{k} reversal{'s' * (k > 1)} {signs}"


def matching_seed(traj: pd.DataFrame, v_ref: np.ndarray, ts: float = 0.1) -> int:
    """The lowest seed of ``traj`` whose moves go the directions of the reference speeds
    ``v_ref`` (m/s; e.g. the paper's seed 0) in the same order (:func:`move_signs`); else the
    lowest with as many reversals; else the lowest seed."""
    want = move_signs(v_ref, ts)
    signs = {int(s): move_signs(g["v"].to_numpy(), ts) for s, g in traj.groupby("seed", sort=True)}
    for test in (lambda x: x == want, lambda x: len(x) == len(want)):
        hit = [s for s, x in signs.items() if test(x)]
        if hit:
            return min(hit)
    return min(signs)


def wilson_interval(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate ``k / n`` (95 % by default)."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(mid - half, 0.0), min(mid + half, 1.0)


def bootstrap_interval(values: np.ndarray, stat=np.mean, n_boot: int = 10000, seed: int = 0,
                       level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of ``stat`` over per-seed ``values`` (seeded, so stable)."""
    v = np.asarray(values, dtype=float)
    r = np.random.default_rng(seed)
    boots = np.array([stat(v[r.integers(0, len(v), len(v))]) for _ in range(n_boot)])
    a = (1.0 - level) / 2.0
    return float(np.quantile(boots, a)), float(np.quantile(boots, 1.0 - a))


def path_length(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


def jaggedness(a0: np.ndarray, a1: np.ndarray, length: float) -> float:
    a0, a1 = np.asarray(a0), np.asarray(a1)
    ok = np.isfinite(a0) & np.isfinite(a1)
    total = np.sum(np.abs(np.diff(a0[ok]))) + np.sum(np.abs(np.diff(a1[ok])))
    return float(total / length) if length > 0 else math.nan


def clearance_profile(result: SimResult) -> tuple[np.ndarray, np.ndarray]:
    """Per recorded pose: min distance of the chassis to any true point / road bound, and whether
    it collides (point strictly inside, or a bound crossing the chassis)."""
    sc = result.scenario
    df = result.steps
    ts = result.ts
    bounds = road_lines(sc)
    dist = np.full(len(df), np.inf)
    hit = np.zeros(len(df), dtype=bool)
    for k, row in enumerate(df.itertuples(index=False)):
        clear, point_hit, bound_hit = chassis_contact(sc, np.array([row.x, row.y, row.phi]),
                                                      k * ts, bounds)
        dist[k], hit[k] = clear, point_hit or bound_hit
    return dist, hit


def summarize(result: SimResult) -> dict[str, Any]:
    df = result.steps
    v = df["v"].to_numpy()
    plen = path_length(df["x"].to_numpy(), df["y"].to_numpy())
    dist, hit = clearance_profile(result)
    tau = df["tau_a_s"].dropna()
    mv = moves(v, result.ts)
    rev = max(len(mv) - 1, 0)
    return dict(
        seed=result.seed,
        success=bool(result.success),
        steps=int(len(df) - 1),
        sim_time_s=round(float(df["t"].iloc[-1]), 6),
        tau_a_mean_s=float(tau.mean()) if len(tau) else math.nan,
        tau_a_median_s=float(tau.median()) if len(tau) else math.nan,
        tau_a_max_s=float(tau.max()) if len(tau) else math.nan,
        v_min_kmh=float(to_kmh(v.min())),
        v_mean_kmh=float(to_kmh(v.mean())),
        v_max_kmh=float(to_kmh(v.max())),
        path_len_m=plen,
        y_abs_max_m=float(np.abs(df["y"]).max()),
        min_clearance_m=float(dist.min()) if np.isfinite(dist).any() else math.inf,
        collisions=int(hit.sum()),
        fallbacks=int(df["fallback"].sum()),
        reversals=rev,
        three_point_turn=rev == 2,
        forward_m=float(sum(m for m in mv if m > 0)),
        reverse_m=float(-sum(m for m in mv if m < 0)),
        waypoints_reached=int(df["waypoint"].iloc[-1]) + int(bool(result.success)),
        reached_in_prediction=float(df["reached_in_prediction"].iloc[:-1].mean()),
        smoothness_per_m=jaggedness(df["a0"].to_numpy(), df["a1"].to_numpy(), plen),
        work_mean=float(df["work"].iloc[:-1].mean()),
        reason=result.reason,
    )


def aggregate(summary: pd.DataFrame, trajectories: pd.DataFrame) -> dict[str, Any]:
    """The paper's aggregates over all seeds."""
    v = to_kmh(trajectories["v"].to_numpy())
    return dict(
        seeds=int(len(summary)),
        solved=int(summary["success"].sum()),
        collisions=int(summary["collisions"].sum()),
        tau_a_mean_s=float(summary["tau_a_mean_s"].mean()),
        v_min_kmh=float(v.min()), v_mean_kmh=float(v.mean()), v_max_kmh=float(v.max()),
        P_min_m=float(summary["path_len_m"].min()), P_mean_m=float(summary["path_len_m"].mean()),
        P_max_m=float(summary["path_len_m"].max()),
        y_abs_max_m=float(summary["y_abs_max_m"].max()),
        three_point_turns=int(summary["three_point_turn"].sum()),
        smoothness_per_m=float(summary["smoothness_per_m"].mean()),
    )


# ----------------------------------------------------------------------------- path measures
# what the RRT comparison measures, on the paths of every planner (notebook 10)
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
