"""Why a seed of a CommonRoad scene failed (notebook 16), computed from its records and the
independent verifier's verdicts.

A run on a CommonRoad scene succeeds by the format's own test (``GoalRegion.is_reached``, time
interval included), so a failed seed says little by itself: :func:`failures` gives one row per
seed that did not solve its scene or that the verifier faulted, with what it missed of the goal
during the goal's time interval (step by step, ``World.goal_misses``), where it ended, its
fallback steps and the verifier's problems -- the evidence, as numbers, for the notebook to show.
:func:`point_counts`: the points the planner perceived at each control step.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from nnsample.experiments.store import StoredRun
from nnsample.world.mission import Scenario

#: the columns of :func:`failures`
FAILURE_COLUMNS = ["scene", "planner", "seed", "solved", "verified_ok", "reason",
                   "goal_interval_steps", "goal_interval_t0_s", "goal_interval_t1_s",
                   "goal_interval_y_min_m", "goal_interval_y_max_m", "missed",
                   "end_distance_m", "end_speed_kmh", "waypoint_speed_kmh", "fallbacks",
                   "problems"]


def failure_row(scenario: Scenario, summary: pd.DataFrame, traj: pd.DataFrame,
                seed: int) -> dict[str, Any]:
    """The evidence of one seed (``summary``, ``traj``: its run's, :func:`load_run`): its
    summary's success, reason and fallbacks; the steps inside the goal's time interval (their
    count, first and last time, range of y) and how often each part of the goal was missed
    there (``missed``: part -> steps); its distance to the waypoint and speed at the end."""
    row = summary.set_index("seed").loc[seed]
    df = traj[traj["seed"] == seed]
    w = scenario.world
    wp = scenario.mission.waypoints[0]
    last = df.iloc[-1]
    misses = [w.goal_misses([r.x, r.y, r.phi, r.v], r.t) for r in df.itertuples()]
    inside = [(r, m) for r, m in zip(df.itertuples(), misses, strict=True) if "time_step" not in m]
    missed = pd.Series([p for _r, m in inside for p in m], dtype=object).value_counts()
    return dict(
        seed=int(seed), solved=bool(row["success"]), reason=row["reason"],
        goal_interval_steps=len(inside),
        goal_interval_t0_s=inside[0][0].t if inside else np.nan,
        goal_interval_t1_s=inside[-1][0].t if inside else np.nan,
        goal_interval_y_min_m=min(r.y for r, _m in inside) if inside else np.nan,
        goal_interval_y_max_m=max(r.y for r, _m in inside) if inside else np.nan,
        missed={str(k): int(n) for k, n in missed.items()},
        end_distance_m=float(np.hypot(last.x - wp[0], last.y - wp[1])),
        end_speed_kmh=float(last.v * 3.6), waypoint_speed_kmh=float(wp[3] * 3.6),
        fallbacks=int(row["fallbacks"]))


def failures(loaded: Mapping[tuple[str, str], StoredRun], verdicts: pd.DataFrame,
             scenes: Mapping[str, Scenario]) -> pd.DataFrame:
    """One row (:data:`FAILURE_COLUMNS`) per seed that did not solve its scene or that the
    verifier faulted.  ``loaded``: ``{(scene, planner label): load_run(...)}``; ``verdicts``: the
    verifier's rows (columns scene, planner, seed, verified_ok, problems); ``scenes``: scene ->
    scenario.  Empty when every seed solved its scene and passed the verifier."""
    rows = []
    for (scene, label), (summary, traj, _meta) in loaded.items():
        mine = verdicts[(verdicts["scene"] == scene) & (verdicts["planner"] == label)]
        mine = mine.set_index("seed")
        bad = set(summary.loc[~summary["success"].astype(bool), "seed"].astype(int))
        bad |= set(mine.index[~mine["verified_ok"].astype(bool)].astype(int))
        for seed in sorted(bad):
            row = failure_row(scenes[scene], summary, traj, seed)
            v = mine.loc[seed] if seed in mine.index else None
            row.update(scene=scene, planner=label,
                       verified_ok=bool(v["verified_ok"]) if v is not None else None,
                       problems=(v["problems"] or "") if v is not None else "")
            rows.append(row)
    return pd.DataFrame(rows, columns=FAILURE_COLUMNS)


def point_counts(sc: Any, traj: pd.DataFrame) -> pd.DataFrame:
    """Perceived points at every control step of every seed of a CommonRoad run: (seed, t,
    obstacle points, road points, total)."""
    out = []
    for seed, df in traj.groupby("seed"):
        for row in df.iloc[:-1].itertuples():
            z = np.array([row.x, row.y, row.phi, row.v])
            n_obs, n_road = len(sc.world.points(row.t)), len(sc.world.road_points(z))
            out.append(dict(seed=seed, t=row.t, obstacle_points=n_obs, road_points=n_road,
                            total=n_obs + n_road))
    return pd.DataFrame(out, columns=["seed", "t", "obstacle_points", "road_points", "total"])
