# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 19 · The CommonRoad benchmark: solved by CommonRoad's own checks, beside its reactive planner
#
# Notebook 16 drives three CommonRoad scenes. Here the planner is scored the way the
# automated-driving community scores planners, on **35 real scenes** of CommonRoad's public
# repositories (`data/commonroad/benchmark/`: each file's source repository, path, commit and
# BSD 3-Clause licence in `MANIFEST.csv` and `licenses/`), beside a planner that community knows,
# **CommonRoad's reactive planner** (`commonroad-reactive-planner`, a sampling-based planner in
# the Frenet frame of a reference path from CommonRoad's route planner).
#
# A run is **solved** when all three hold, each by CommonRoad's own tools
# (`nnsample.studies.commonroad_benchmark`):
#
# * the goal is reached: `GoalRegion.is_reached` at a step inside the goal's time interval;
# * it is collision-free and on the road: the drivability checker's collision checker against
#   the obstacles' real occupancies (between the steps too) and its road polygon;
# * its CommonRoad solution (vehicle model KS, BMW 320i; `nnsample.world.commonroad_solution`)
#   is feasible by the drivability checker's feasibility checks; the same module writes the
#   solution file and scores it with CommonRoad's cost function evaluator.
#
# Three planners run every scene, one seed each (the reactive planner draws nothing at random):
# the NN sampler at the paper's hyperparameters with the paper's chassis check (`nn`), the same
# with the chassis inflated by 0.3 m (`nn-margin-0.3`, `PlannerConfig.safety_margin_m`), and the
# reactive planner at its package's defaults (`reactive`). Both NN variants run the stage-6
# default of notebook 18, with the virtual velocity constraint at κ = 1/s
# (`commonroad_benchmark.NN_PINNED`): the benchmark was run with it, before stage 8b raised
# today's default to 2/s. For context only, not as a
# comparison: Frenetix, the reactive planner's successor, reports 88 % success over 1,750
# CommonRoad scenarios.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Full mode reads the committed benchmark `data/benchmark/commonroad/`
# (`python -m nnsample benchmark commonroad`: one stored run per planner and scene, `results.csv`,
# the solution files under `solutions/`) and writes `figures/benchmark_*` and
# `data/benchmark/commonroad/{solved,outcomes,failed_checks}.csv`. Quick mode (`NNSAMPLE_QUICK=1`,
# CI) runs the quick benchmark (two short scenes, the planners' quick settings) under
# `NNSAMPLE_OUT`, never into tracked files.

# %%
import json

import numpy as np
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.experiments import commonroad_benchmark as bench
from nnsample.experiments import store
from nnsample.studies import commonroad_benchmark as scores
from nnsample.world import scenarios

ctx = notebook.setup("19_commonroad_benchmark", QUICK, OUT)
FIG_DIR, REPO = ctx.fig_dir, ctx.repo
print(ctx.banner())

SCENES = bench.load_manifest()
manifest = pd.read_csv(bench.MANIFEST, keep_default_na=False)
print(f"{len(SCENES)} scenes from {manifest['source_repository'].nunique()} repositories")
display(manifest.groupby("source_repository").size().rename("scenes").to_frame())
assert len(SCENES) >= 30

# %% [markdown]
# ## The runs
# Each (planner, scene) is one run of the store under `data/benchmark/commonroad/<planner>/<scene>/`,
# made as `python -m nnsample run commonroad:FILE --planner P [--set safety_margin_m=0.3]`
# makes it: resumable per scene and seed, one Dask task per seed with `--scheduler`.

# %%
if QUICK:
    BENCH = ctx.base / "benchmark" / "commonroad"
    CHOSEN = bench.select(SCENES, list(bench.QUICK_SCENES))
    _out, FAILED = bench.run(list(bench.QUICK_SCENES), None, 1, True, BENCH, force=True, progress=False)
    RESULTS = scores.score(BENCH, CHOSEN, bench.variants(None), FAILED, solutions=BENCH / "solutions")
else:
    BENCH = REPO / "data" / "benchmark" / "commonroad"
    CHOSEN = SCENES
    RESULTS = pd.read_csv(BENCH / "results.csv", keep_default_na=False, na_values=[""])
    FAILED = json.loads((BENCH / "not_set_up.json").read_text())
metas = [store.load_run(d).meta for d in sorted(BENCH.glob("*/*")) if (d / "run.json").exists()]
commits = sorted({m["git_commit"] for m in metas})
machines = sorted({ctx.machine(m) for m in metas})
STAMP = f"runs at {', '.join(commits)} on {', '.join(machines)}"
print(f"{len(RESULTS)} runs; {STAMP}")
for f in FAILED:
    print(f"not set up: {f['variant']} / {f['scene']}: {f['reason']}")
# which scenes each planner ran (a scene a variant has not run yet is listed, not hidden)
COVERAGE = pd.DataFrame([dict(variant=v.label, scenes_run=int(RESULTS.loc[RESULTS.variant == v.label, "scene"].nunique()),
                              not_run=", ".join(sorted({s.name for s in CHOSEN}
                                                       - set(RESULTS.loc[RESULTS.variant == v.label, "scene"]))))
                         for v in bench.variants(None)])
with pd.option_context("display.max_colwidth", 200):
    display(COVERAGE)

# %% [markdown]
# ## Solved, per planner
# Runs that reached the goal, were collision-free and on the road, were feasible, and all three
# (solved); the margin kept (least clearance ≥ the planner's margin, 0 for `nn` and `reactive`);
# the 5th percentile and median of the least clearance; the mean SM1 cost of the solved runs.

# %%
SOLVED = scores.solved_table(RESULTS)
OUTCOMES = scores.outcomes(RESULTS)
CHECKS = scores.failed_checks(RESULTS)
for table, name in ((SOLVED, "solved.csv"), (OUTCOMES, "outcomes.csv"), (CHECKS, "failed_checks.csv")):
    if not QUICK:
        table.round(4).to_csv(BENCH / name, index=name == "outcomes.csv")
with pd.option_context("display.width", 200, "display.max_columns", 20):
    display(SOLVED.round(3))
    display(OUTCOMES)
    display(CHECKS)
# the table is the runs': every run is in exactly one outcome class, and solved means all three
assert (OUTCOMES.sum(axis=1).to_numpy() == SOLVED["runs"].to_numpy()).all()
assert (OUTCOMES["solved"].to_numpy() == SOLVED["solved"].to_numpy()).all()
ran = scores.stored(RESULTS)
assert (ran["solved"] == (ran["goal_reached"] & ran["collision_free"] & ran["on_road"] & ran["feasible"])).all()
assert not RESULTS.loc[~RESULTS.index.isin(ran.index), "solved"].astype(bool).any()  # refused or crashed

# %% [markdown]
# ## On the same scenes
# The solved rates above are over the scenes each planner ran. Here two planners are compared on
# the scenes both ran (a stored run of each): the NN sampler against the reactive planner, and
# the NN sampler without and with the 0.3 m margin. A scene one of them has not run, or that the
# loader refused, is left out of that pair.

# %%
PAIRED = pd.concat([scores.paired(RESULTS, "nn", "reactive"),
                    scores.paired(RESULTS, "nn", f"nn-margin-{bench.MARGIN_M:g}")], ignore_index=True)
if not QUICK:
    PAIRED.round(4).to_csv(BENCH / "paired.csv", index=False)
with pd.option_context("display.width", 200, "display.max_columns", 20):
    display(PAIRED.round(3))
for r in PAIRED.itertuples():
    assert r.both + r.only_a + r.only_b + r.neither == r.scenes
    print(f"{r.a} vs {r.b} on the {r.scenes} scenes both ran: solved {r.solved_a} and {r.solved_b} "
          f"(both {r.both}, only {r.a} {r.only_a}, only {r.b} {r.only_b}); median least clearance "
          f"{r.clearance_median_a_m:.3f} m and {r.clearance_median_b_m:.3f} m")

# %%
fig = plotting.outcomes_figure(OUTCOMES, f"CommonRoad benchmark: {RESULTS.scene.nunique()} scenes, outcome of each run "
                               f"(first failure: collision, road, goal, feasibility)\n{STAMP}")
plotting.savefig(fig, "benchmark_outcomes", FIG_DIR)
display(fig)

# %% [markdown]
# ## Cost and clearance
# The SM1 cost (CommonRoad's cost function evaluator) of the solved runs, and the share of runs
# whose least clearance to an obstacle's real shape is at most d. The paper's collision check has
# no margin: a candidate that passes an obstacle by a centimetre is as good as one that passes it
# by a metre, and the shortest-path ranking of today's default prefers the first. The margin
# variant inflates the chassis of every check by 0.3 m (exact in the kernel, its NumPy twin and
# the verifier).

# %%
fig = plotting.costs_figure(RESULTS, f"CommonRoad benchmark: SM1 cost of the solved runs\n{STAMP}")
plotting.savefig(fig, "benchmark_costs", FIG_DIR)
display(fig)
fig = plotting.clearance_figure(RESULTS, f"CommonRoad benchmark: least clearance per run (drivability "
                                f"checker, real shapes)\n{STAMP}", margin_m=bench.MARGIN_M)
plotting.savefig(fig, "benchmark_clearance", FIG_DIR)
display(fig)
margin = scores.stored(RESULTS)[lambda r: r["variant"] == f"nn-margin-{bench.MARGIN_M:g}"]
kept = margin[margin["collision_free"].astype(bool)]
print(f"margin variant: {int(kept['margin_kept'].sum())} of {len(kept)} collision-free runs keep "
      f"{bench.MARGIN_M} m of clearance")

# %% [markdown]
# ## Where each planner fails: one figure per failure class
# For each outcome class other than solved, the first run of each planner in that class: the
# scene's lanelets, goal region and obstacles (real shapes) and the planner's path.

# %%
CLASSED = RESULTS.assign(outcome=RESULTS.apply(scores.outcome, axis=1))
by_scene = {s.name: s for s in CHOSEN}
for cls in scores.OUTCOMES:
    if cls in ("solved", "not set up", "crashed"):  # the last two have no path to draw
        continue
    rows = CLASSED[CLASSED["outcome"] == cls].groupby("variant", sort=False).head(1)
    for r in rows.itertuples():
        d = BENCH / r.variant / r.scene
        _summary, traj, meta = store.load_run(d)
        sc = scenarios.get(meta["settings"]["scenario"])
        run = traj[traj["seed"] == r.seed]
        detail = (r.failed_checks if cls == "infeasible" else str(r.problems)[:110] or r.reason)
        fig = plotting.commonroad_figure(sc, {r.variant: run},
                                         title=f"{r.scene}, {r.variant}, seed {r.seed}: {cls}",
                                         note=f"{detail}")
        plotting.savefig(fig, f"benchmark_{cls.replace(' ', '_')}_{r.variant}", FIG_DIR)
        display(fig)
