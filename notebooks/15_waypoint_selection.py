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
# # 15 · Online waypoint selection by rules
#
# Experiments 3(b) and 5 depend on auxiliary setpoints placed by hand: (3b) a setpoint in the
# left lane to pass the oncoming car, (5) the pose (0, 0, π/2) in front of the bay. The paper
# names "methods for efficient online waypoint selection (guided by traffic rules and geometric
# consideration)" as future work. `PlannerConfig.waypoint_selection = "rules"` (off by default)
# lets the NN sampler plan towards a setpoint that the rules of `nnsample.nn.waypoints` derive at
# every step from the mission's waypoints, the perceived 4-D points (extrapolated at constant
# velocity) and the road's bounds (`Observation.road_bounds`):
#
# * **bay approach**: when the active waypoint lies in a bay (a closed end behind it, points
#   flanking its axis on the open side), the pose on its axis whose chassis edge towards the bay
#   lies on the bay's mouth line, until reached;
# * **overtaking**: when a predicted point enters the vehicle's path in its lane within the
#   horizon and the left lane is free, a setpoint on the left lane's centre where the vehicle
#   will meet it; hold the left lane until alongside, then back to the lane's waypoint (right-hand
#   traffic; setpoints only on the road, the left lane only while overtaking).
#
# The rules are general (no scenario names or coordinates); the module docstring states them in
# full. Each experiment is measured three ways, 10 seeds at the paper's hyperparameters, all with
# the stage-3 default of notebook 18 (ties to the index, σ up to 1, κ = 1/s; not rerun since):
# **hand-set** (the paper's missions: `exp3-auxiliary`, `exp5-3wp`, `exp5-2wp`), **none** (the
# missions without the hand-set setpoint: `exp3-explicit`, whose car is perceived,
# `exp5-3wp-noaux`, `exp5-2wp-noaux`) and **rules** (the same missions with selection on).
# In `exp3-auxiliary` the car is not perceived (the paper's 3(b)); with the rules the planner
# keeps the car's points, so its collision check still guards the manoeuvre.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Full mode reads the committed runs: the hand-set and explicit ones under
# `data/default-stage3/<scenario>/` (that default's runs of the paper's scenarios; today's
# `data/<scenario>/` are stage 8b's), the others under `data/waypoints/` (made by
# `python -m nnsample run NAME --seeds 10 [--set waypoint_selection=rules] --out data/waypoints`),
# verifies every seed with the independent verifier and writes `data/waypoints/comparison.csv`,
# `data/waypoints/verification.csv` and `figures/waypoints_*`. Quick mode (`NNSAMPLE_QUICK=1`,
# CI) runs two short seeds of each at n = 512 and writes everything under `NNSAMPLE_OUT`.

# %%
import math

import numpy as np
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.common.paths import STAGE3_RUNS
from nnsample.experiments import runner, store
from nnsample.nn import waypoints
from nnsample.planning import metrics
from nnsample.studies import waypoints as waypoint_study
from nnsample.world import scenarios

ctx = notebook.setup("15_waypoint_selection", QUICK, OUT)
FIG_DIR, REPO = ctx.fig_dir, ctx.repo
print(ctx.banner())

# %%
RULES = {"waypoint_selection": "rules"}
VARIANTS = {  # experiment: [(variant, scenario, overrides)]
    "exp3": [("hand-set", "exp3-auxiliary", None), ("none", "exp3-explicit", None),
             ("rules", "exp3-explicit", RULES)],
    "exp5-3wp": [("hand-set", "exp5-3wp", None), ("none", "exp5-3wp-noaux", None),
                 ("rules", "exp5-3wp-noaux", RULES)],
    "exp5-2wp": [("hand-set", "exp5-2wp", None), ("none", "exp5-2wp-noaux", None),
                 ("rules", "exp5-2wp-noaux", RULES)],
}
COMMITTED = {"exp3-auxiliary", "exp3-explicit", "exp5-3wp", "exp5-2wp"}  # under data/


def run_dir(name: str, overrides: dict | None):
    """The run folder of ``name`` with ``overrides``: run now in quick mode, else committed."""
    if QUICK:
        return runner.run_experiment(name, seeds=2, quick=True, overrides=overrides,
                                     out=ctx.base / "runs" / ctx.notebook, progress=False,
                                     force=True, time_limit_s=20.0)
    if name in COMMITTED and not overrides:  # the default the waypoint runs were made with
        return STAGE3_RUNS / name
    return REPO / "data" / "waypoints" / store.variant_name(name, overrides)


runs = [(exp, variant, name, run_dir(name, ov)) for exp, vs in VARIANTS.items()
        for variant, name, ov in vs]
for exp, variant, _name, d in runs:
    print(f"{exp:9s} {variant:9s} {d.relative_to(ctx.base if QUICK else REPO)}")
LOADED = {d: store.load_run(d) for _e, _v, _n, d in runs}  # (summary, trajectories, run.json)

# %% [markdown]
# ## The selected setpoints
#
# The selector is deterministic, so the setpoints of a stored run are recomputed from its
# states (`waypoints.replay_selection`): the observations are rebuilt as the closed loop built
# them.

# %%
def setpoints_of(name: str, d) -> pd.DataFrame:
    sc = scenarios.get(name)
    out = []
    for seed, steps in LOADED[d].trajectories.groupby("seed"):
        sp = waypoints.replay_selection(sc, steps.reset_index(drop=True))
        sp.insert(0, "seed", seed)
        out.append(sp)
    return pd.concat(out, ignore_index=True)


selected = {(exp, v): setpoints_of(name, d) for exp, v, name, d in runs if v == "rules"}
for (exp, _v), sp in selected.items():
    first = sp.drop_duplicates(["seed", "rule", "goal_x", "goal_y"])
    print(f"{exp}: rules used per seed", sp.groupby("seed")["rule"].unique().map(list).iloc[0])
    display(first[first["rule"] != "mission"].round(3).head(6))

# the overtaking setpoints lie on the left lane's centre, on the road, with the road's heading
sc3 = scenarios.get("exp3-explicit")
left = selected[("exp3", "rules")]
lane = left[left["rule"].isin(["lane_change", "hold_left"])]
assert len(lane) and set(lane["seed"]) == set(left["seed"]), "every seed overtakes"
rb = sc3.road_bounds
assert np.allclose(lane["goal_y"], 3.5) and (lane["goal_y"] + 1.75 <= rb[:, 1].max() + 1e-9).all()
assert np.allclose(lane["goal_phi"], 0.0)
# ... and every seed ends tracking the mission's goal in its lane
last = left.groupby("seed").tail(1)
assert (last["rule"] == "mission").all() and np.allclose(last["goal_y"], 0.0)
# the bay's pose derived from its points is the pose the paper set by hand, (0, 0, pi/2)
for key in (("exp5-3wp", "rules"), ("exp5-2wp", "rules")):
    bay = selected[key][selected[key]["rule"] == "bay_approach"]
    assert len(bay) and np.allclose(bay[["goal_x", "goal_y", "goal_phi", "goal_v"]],
                                    [0.0, 0.0, math.pi / 2, 0.0], atol=1e-12)

# %% [markdown]
# On experiment 5 the rules recover the hand-set pose exactly (the derived position is rounded
# to the nanometre: 5 cos(π/2) ≈ 3e-16 m is a float32 of its own, which the IEEE kernels would
# plan towards instead of 0), and the closed loops follow the hand-set mission's: the largest
# difference of any state or control over all seeds is printed.

# %%
def states(d) -> pd.DataFrame:
    return LOADED[d].trajectories[["seed", "t", "x", "y", "phi", "v", "a0", "a1"]].fillna(0.0)


dirs = {(exp, v): d for exp, v, _n, d in runs}
for exp in ("exp5-3wp", "exp5-2wp"):
    a, b = states(dirs[(exp, "hand-set")]), states(dirs[(exp, "rules")])
    diff = float((a - b).abs().to_numpy().max()) if a.shape == b.shape else math.inf
    print(f"{exp}: rules vs the hand-set mission, max |difference| of states and controls: "
          f"{diff:.3g}")
    assert diff < 1e-9

# %% [markdown]
# ## Trajectories and setpoints
#
# Blue: every seed's path; orange arrows: the setpoints planned towards in place of the mission's
# waypoint (hand-set ones are the mission's own auxiliary waypoints, drawn by the mission panel);
# purple: holding the left lane until alongside the car.

# %%
def panels(exp: str) -> list:
    row = []
    for variant, name, _ov in VARIANTS[exp]:
        d = dirs[(exp, variant)]
        row.append((f"{exp} {variant}", scenarios.get(name),
                    LOADED[d].trajectories, selected.get((exp, variant))))
    return row


fig3 = plotting.waypoint_selection_figure([panels("exp3")], "experiment 3: passing the oncoming car")
plotting.savefig(fig3, "waypoints_exp3", FIG_DIR)
display(fig3)
fig5 = plotting.waypoint_selection_figure([panels("exp5-3wp"), panels("exp5-2wp")],
                                          "experiment 5: reverse parking")
plotting.savefig(fig5, "waypoints_exp5", FIG_DIR)
display(fig5)

# %% [markdown]
# ## The comparison
#
# Per run: seeds solved, collisions at the recorded poses, seeds the independent verifier
# (`nnsample.world.verify`: shapely, densely interpolated between records, success re-derived,
# limits) passes, the path length's mean and spread across seeds, smoothness (Σ|Δa| per metre,
# mean over seeds), the mean τ̄_a (wall clock on a shared 2-core machine: the runs were made at
# different times and loads, so τ̄_a compares loosely) and the rollout-steps simulated per control
# step (`work_mean`, the same on any machine). The ratios are to the experiment's hand-set row.

# %%
checked = waypoint_study.verdicts({d.name: d for _e, _v, _n, d in runs})
table = waypoint_study.comparison_table([(exp, v, d) for exp, v, _n, d in runs], checked)
(ctx.tab_dir / "waypoints").mkdir(parents=True, exist_ok=True)
ctx.save_table(table, "waypoints/comparison.csv")
ctx.save_table(checked, "waypoints/verification.csv")
display(table.round(4))
bad = checked[~checked["ok"]]
print("verifier:", "every seed passed" if bad.empty else bad[["run", "seed", "problems"]])
if not QUICK:
    assert bad.empty and (table["solved"] == table["seeds"]).all()

# %% [markdown]
# **The target**: automatic selection at least as smooth (mean Σ|Δa| per metre) and as
# consistent (std of the path length across seeds) as the hand-set setpoints on both
# experiments.

# %%
display(waypoint_study.targets(table).round(3))

# %% [markdown]
# How far the per-seed noise reaches: the 95 % bootstrap interval (over seeds) of each variant's
# mean smoothness.

# %%
rows = []
for exp, v, _n, d in runs:
    sm = LOADED[d].summary["smoothness_per_m"].to_numpy()
    lo, hi = metrics.bootstrap_interval(sm)
    rows.append(dict(experiment=exp, variant=v, smoothness_per_m=sm.mean(), ci95_lo=lo,
                     ci95_hi=hi))
display(pd.DataFrame(rows).round(4))
