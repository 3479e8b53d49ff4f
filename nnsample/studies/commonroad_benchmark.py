"""The CommonRoad benchmark's scores, from its stored runs (notebook 16; ``benchmark commonroad``).

A run is **solved** when all three hold, each by CommonRoad's own tools:

* the goal is reached: ``GoalRegion.is_reached`` at a step inside the goal's time interval
  (the closed loop's success, re-derived by the verifier);
* it is collision-free and stays on the road: the drivability checker's collision checker against
  the obstacles' real occupancies, between the steps as well, and its road polygon
  (:meth:`nnsample.world.commonroad.CommonRoadWorld.verify`);
* its CommonRoad solution (vehicle model KS, BMW 320i) is feasible: it starts at the problem's
  initial state and every transition passes the drivability checker's
  ``state_transition_feasibility`` (:func:`nnsample.world.commonroad_solution.evaluate`, which
  also writes the solution file and scores it with SM1 and JB1).

Beside the verdicts: the least clearance to an obstacle's shape, whether the run kept its
planner's safety margin, τ̄_a and the perceived points per step.  A scene the loader refused is
a row of its own (not solved, with the reason).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nnsample.common.paths import REPO
from nnsample.experiments import commonroad_benchmark as bench
from nnsample.experiments import store
from nnsample.studies.commonroad import point_counts
from nnsample.world import scenarios, verify

#: the solution checks that decide feasibility: the trajectory's (every transition, KS model of the
#: BMW 320i) and its start; the solution checker's goal and collision checks (with the 320i's
#: rectangle) are reported in ``failed_checks`` too, but the goal and the collisions are judged
#: by the verifier with the run's own chassis
TRAJECTORY_CHECKS = ("trajectory_feasibility", "starts_at_correct_state")
#: the columns of :func:`score`
COLUMNS = ["variant", "planner", "scene", "seed", "solved", "goal_reached", "collision_free",
           "on_road", "feasible", "failed_checks", "causes", "model_difference",
           "first_infeasible_step", "cost_SM1", "cost_JB1", "euler_dev_max_m",
           "min_clearance_m", "margin_m", "margin_kept",
           "tau_a_mean_s", "tau_a_max_s", "steps", "points_per_step_mean", "reason",
           "problems", "solution_file"]


def _kind(problem: str) -> str:
    if problem.startswith("collision"):
        return "collision"
    if "road" in problem:
        return "road"
    return "other"


def _relative(path: str | None) -> str:
    """A solution file's path relative to the repository where it lies inside it."""
    if not path:
        return ""
    p = Path(path).resolve()
    return str(p.relative_to(REPO)) if p.is_relative_to(REPO) else str(p)


def score_run(dirpath: Path, variant: bench.Variant, scene: str,
              solutions: Path | None = None) -> list[dict]:
    """One row (:data:`COLUMNS`) per stored seed of the run in ``dirpath``; ``solutions``: where
    the solution files go (None: none written)."""
    from nnsample.world import commonroad_solution

    summary, traj, meta = store.load_run(dirpath)
    sc = scenarios.get(meta["settings"]["scenario"])
    verdicts = {v.seed: v for v in verify.verify_dir(dirpath)}
    counts = point_counts(sc, traj)
    rows = []
    for srow in summary.itertuples():
        seed = int(srow.seed)
        df = traj[traj["seed"] == seed].drop(columns="seed").reset_index(drop=True)
        v = verdicts[seed]
        kinds = [_kind(p) for p in v.problems]
        out_dir = None if solutions is None else Path(solutions) / variant.label
        try:
            ev = commonroad_solution.evaluate(sc, df, out_dir=out_dir,
                                              name=f"{scene}_seed{seed}")
        except ValueError as exc:  # nothing to export (a run that ended at its start)
            ev = dict(feasible=False, failed_checks=f"not exported: {exc}", causes="",
                      model_difference=False, first_infeasible_step=None, cost_SM1=np.nan,
                      cost_JB1=np.nan, euler_dev_max_m=np.nan, solution_path=None)
        collision_free = "collision" not in kinds
        on_road = "road" not in kinds
        tau = df["tau_a_s"].to_numpy(float)
        c = counts[counts["seed"] == seed]["total"]
        rows.append(dict(
            variant=variant.label, planner=variant.planner, scene=scene, seed=seed,
            goal_reached=bool(v.success), collision_free=collision_free, on_road=on_road,
            feasible=(not set(str(ev["failed_checks"]).split(";")) & set(TRAJECTORY_CHECKS)
                      and not str(ev["failed_checks"]).startswith("not exported")),
            failed_checks=ev["failed_checks"],
            causes=ev["causes"], model_difference=bool(ev["model_difference"]),
            first_infeasible_step=ev["first_infeasible_step"], cost_SM1=ev["cost_SM1"],
            cost_JB1=ev["cost_JB1"], euler_dev_max_m=ev["euler_dev_max_m"],
            min_clearance_m=float(v.min_clearance_m), margin_m=variant.margin_m,
            margin_kept=bool(v.min_clearance_m >= variant.margin_m - 1e-6) and collision_free,
            tau_a_mean_s=float(np.nanmean(tau)) if np.isfinite(tau).any() else np.nan,
            tau_a_max_s=float(np.nanmax(tau)) if np.isfinite(tau).any() else np.nan,
            steps=int(len(df) - 1), points_per_step_mean=float(c.mean()) if len(c) else np.nan,
            reason=str(srow.reason), problems=" | ".join(v.problems),
            solution_file=_relative(ev.get("solution_path"))))
        rows[-1]["solved"] = bool(rows[-1]["goal_reached"] and collision_free and on_road
                                  and rows[-1]["feasible"])
    return rows


def score(out: Path, scenes: list[bench.Scene], chosen: list[bench.Variant],
          failed: list[dict] | None = None, solutions: Path | None = None) -> pd.DataFrame:
    """Every stored seed of the benchmark under ``out`` (:data:`COLUMNS`), plus a row per
    (variant, scene) that could not be set up (``failed``, from :func:`bench.prepare`)."""
    rows = []
    for v in chosen:
        for sc in scenes:
            d = Path(out) / v.label / sc.name
            if (d / "summary.csv").exists():
                rows.extend(score_run(d, v, sc.name, solutions))
            for seed, how in bench.crashes(d).items():
                rows.append(dict(variant=v.label, planner=v.planner, scene=sc.name, seed=seed,
                                 solved=False, goal_reached=False, margin_m=v.margin_m,
                                 reason=how))
    for f in failed or []:
        v = bench.VARIANTS[f["variant"]]
        rows.append(dict(variant=v.label, planner=v.planner, scene=f["scene"], seed=-1,
                         solved=False, goal_reached=False, margin_m=v.margin_m,
                         reason="not set up: " + f["reason"]))
    return pd.DataFrame(rows, columns=COLUMNS)


#: the outcome classes of a run, in the order :func:`outcome` tests them
OUTCOMES = ("not set up", "crashed", "collision", "off the road", "goal not reached", "infeasible",
            "solved")


def stored(results: pd.DataFrame) -> pd.DataFrame:
    """The rows of runs that were stored and verified (not a scene refused, not a crash)."""
    return results[results["steps"].notna() & (results["seed"] >= 0)]


def outcome(row: Any) -> str:
    """A run's one outcome class (:data:`OUTCOMES`): the first failure in the order a driver
    would weigh them (the scene refused; the planner's process crashed; a collision; leaving the
    road; missing the goal; a trajectory CommonRoad's vehicle model cannot drive), else solved."""
    if row["seed"] < 0:
        return "not set up"
    if str(row["reason"]).startswith("planner crashed"):
        return "crashed"
    if not row["collision_free"]:
        return "collision"
    if not row["on_road"]:
        return "off the road"
    if not row["goal_reached"]:
        return "goal not reached"
    if not row["feasible"]:
        return "infeasible"
    return "solved"


def outcomes(results: pd.DataFrame) -> pd.DataFrame:
    """Runs per variant and outcome class (a column per class of :data:`OUTCOMES`)."""
    cls = results.apply(outcome, axis=1)
    t = pd.crosstab(results["variant"], cls).reindex(columns=list(OUTCOMES), fill_value=0)
    return t.reindex(list(dict.fromkeys(results["variant"])))


def solved_table(results: pd.DataFrame) -> pd.DataFrame:
    """Per variant: scenes, runs, and how many runs reached the goal, were collision-free and on
    the road, were feasible, were solved (all three), kept the margin; the solved rate over the
    runs; the clearance's 5th percentile and median; the mean SM1 cost of the solved runs."""
    rows = []
    for label, g in results.groupby("variant", sort=False):
        ran = stored(g)
        solved = g[g["solved"].astype(bool)]
        rows.append(dict(
            variant=label, scenes=int(g["scene"].nunique()), runs=int(len(g)),
            not_set_up=int((g["seed"] < 0).sum()),
            goal_reached=int(g["goal_reached"].astype(bool).sum()),
            collision_free=int(ran["collision_free"].astype(bool).sum()),
            on_road=int(ran["on_road"].astype(bool).sum()),
            feasible=int(ran["feasible"].astype(bool).sum()),
            solved=int(len(solved)), solved_rate=float(len(solved) / len(g)) if len(g) else np.nan,
            margin_kept=int(ran["margin_kept"].astype(bool).sum()),
            clearance_p5_m=float(ran["min_clearance_m"].quantile(0.05)) if len(ran) else np.nan,
            clearance_median_m=float(ran["min_clearance_m"].median()) if len(ran) else np.nan,
            cost_SM1_solved_mean=float(solved["cost_SM1"].mean()) if len(solved) else np.nan))
    return pd.DataFrame(rows)


def paired(results: pd.DataFrame, a: str, b: str) -> pd.DataFrame:
    """Two variants on the scenes both ran (a stored run each, seed 0): how many scenes each
    solved, both, only one or neither, and the least clearance of each (median and 5th
    percentile over those scenes), so that solved rates are compared on the same scenes."""
    ran = stored(results)
    ran = ran[ran["seed"] == ran["seed"].min()] if len(ran) else ran
    sa = ran[ran["variant"] == a].set_index("scene")
    sb = ran[ran["variant"] == b].set_index("scene")
    common = sorted(set(sa.index) & set(sb.index))
    ok_a = sa.loc[common, "solved"].astype(bool).to_numpy()
    ok_b = sb.loc[common, "solved"].astype(bool).to_numpy()
    ca = sa.loc[common, "min_clearance_m"].astype(float)
    cb = sb.loc[common, "min_clearance_m"].astype(float)
    return pd.DataFrame([dict(
        a=a, b=b, scenes=len(common), solved_a=int(ok_a.sum()), solved_b=int(ok_b.sum()),
        both=int((ok_a & ok_b).sum()), only_a=int((ok_a & ~ok_b).sum()),
        only_b=int((~ok_a & ok_b).sum()), neither=int((~ok_a & ~ok_b).sum()),
        clearance_median_a_m=float(ca.median()) if common else np.nan,
        clearance_median_b_m=float(cb.median()) if common else np.nan,
        clearance_p5_a_m=float(ca.quantile(0.05)) if common else np.nan,
        clearance_p5_b_m=float(cb.quantile(0.05)) if common else np.nan)])


def failed_checks(results: pd.DataFrame) -> pd.DataFrame:
    """How often each of CommonRoad's solution checks failed, per variant (runs that ran), and
    for ``trajectory_feasibility`` the cause of its failed transitions (the 320i's steering,
    acceleration or friction-circle limit: model differences; ``tolerance``: a state the model
    cannot reach): runs and transitions per cause."""
    rows = []
    for label, g in stored(results).groupby("variant", sort=False):
        names = [c for s in g["failed_checks"].fillna("") for c in str(s).split(";") if c]
        for check, n in pd.Series(names, dtype=object).value_counts().items():
            rows.append(dict(variant=label, check=check, cause="", runs=int(n), transitions=np.nan))
        causes: dict[str, list[int]] = {}
        for s in g["causes"].fillna(""):
            for item in str(s).split(";"):
                if item:
                    cause, n = item.rsplit(":", 1)
                    causes.setdefault(cause, []).append(int(n))
        for cause, ns in causes.items():
            rows.append(dict(variant=label, check="trajectory_feasibility", cause=cause,
                             runs=len(ns), transitions=int(sum(ns))))
    return pd.DataFrame(rows, columns=["variant", "check", "cause", "runs", "transitions"])


def main(scenes: list[str] | None = None, planners: list[str] | None = None, seeds: int = 1,
         quick: bool = False, out: Path | None = None, force: bool = False,
         scheduler: str | None = None, write: Path | None = None) -> int:
    """``benchmark commonroad``: run what is left, score every run, write ``results.csv`` (and
    the solution files under ``solutions/``) into the benchmark's folder, print the solved
    table.  Every stored run of the folder is scored, not only those of ``scenes`` and
    ``planners``: a partial run adds to the table rather than replacing it (``not_set_up.json``
    keeps the refusals of the scenes and variants not run now)."""
    out, failed = bench.run(scenes, planners, seeds, quick, out, force, scheduler)
    manifest = bench.load_manifest()
    chosen_scenes = bench.select(manifest, scenes or (list(bench.QUICK_SCENES) if quick else None))
    all_scenes = manifest if not quick else chosen_scenes
    path_ns = out / "not_set_up.json"
    now = {(v.label, s.name) for v in bench.variants(planners) for s in chosen_scenes}
    kept = [f for f in (json.loads(path_ns.read_text()) if path_ns.exists() else [])
            if (f["variant"], f["scene"]) not in now]
    failed = kept + failed
    results = score(out, all_scenes, bench.variants(None), failed, solutions=out / "solutions")
    path = Path(write) if write is not None else out / "results.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    results.to_csv(path, index=False)
    path_ns.write_text(json.dumps(failed, indent=1) + "\n")
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(solved_table(results).to_string(index=False))
    print(f"per run: {path}")
    return 0
