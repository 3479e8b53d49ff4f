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

from .closed_loop import SimResult
from .units import to_kmh
from .verify import chassis_contact, road_lines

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
