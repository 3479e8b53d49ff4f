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
# # 07 · Experiment 3: an oncoming vehicle, explicit points vs an auxiliary setpoint
#
# As experiment 2 (NN-[5,2,2], 50 km/h to x = 50 m), with road bounds at y = −1.75 m and
# 5.25 m and a vehicle driving towards the EV in its lane at 20 km/h from x = 40 m.
# (a) `exp3-explicit`: 4 points on the oncoming car + 16 on the road bounds;
# (b) `exp3-auxiliary`: 20 points on the road bounds only, and an auxiliary setpoint in the left
# lane. The paper: (a) $\bar\tau_a = 0.090$ s, v 28.2/50.6/67.8 km/h; (b) 0.085 s,
# 38.0/49.4/58.6 km/h; (b) is "more consistent and smoother".
#
# Choices where the paper is silent (`nnsample.world.scenarios`): the oncoming car is 3.8 m × 2 m,
# centred at (40, 0), heading π; its 4 perceived points are the centre of its front edge and three
# points 1.9 m apart along the side the EV passes. Road bounds are perceived as points spaced
# 1.9 m (< the 2 m chassis width) starting 1.0 m behind the EV's projection on the bound
# (`nnsample.world.mission.RoadPerception`: `spacing`, `behind`; 8 per bound in (a), 10 in (b); the
# values are printed and checked below). The auxiliary setpoint of (b) lies in the left-lane
# centre (y = 3.5 m) before the goal [50, 0, 0, 50 km/h]; its exact value is printed below from
# `nnsample.world.scenarios.exp3_auxiliary` (in the figures: the orange cross; it is
# `Mission.auxiliary`). In (b) the oncoming car is not given to the planner,
# but our collision count checks it ("hidden points"). *Smoothness* is measured as
# `smoothness_per_m` = $\sum |\Delta a[0]| + |\Delta a[1]|$ per metre driven (smaller: smoother).

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Full mode reads the committed results `data/<scenario>/` (made by
# `python -m nnsample run NAME` at the paper's hyperparameters) and writes figures to `figures/`
# and tables to `data/`. Quick mode (`NNSAMPLE_QUICK=1`, CI) runs a few seeds at n = 512 and
# writes everything under `NNSAMPLE_OUT` (a temporary folder if unset), never into tracked files.

# %%
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.world import scenarios

ctx = notebook.setup("07_experiment3", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR, PAPER_DATA = ctx.fig_dir, scenarios.DATA_PAPER
results, problems = ctx.results, notebook.problems
print(ctx.banner())


# %%
NAMES = ["exp3-explicit", "exp3-auxiliary"]
runs = {name: results(name, seeds=2) for name in NAMES}
mission_b = scenarios.get("exp3-auxiliary").mission
aux = mission_b.waypoints[mission_b.auxiliary[0]]
print(f"auxiliary setpoint: x = {aux[0]:g} m, y = {aux[1]:g} m, phi = {aux[2]:g}, "
      f"v = {aux[3] * 3.6:g} km/h")
for name in NAMES:
    rp = scenarios.get(name).perception
    print(f"{name}: road bounds perceived as {rp.points_per_bound} points per bound, "
          f"{rp.spacing:g} m apart, from {rp.behind:g} m behind the EV")
    assert (rp.spacing, rp.behind) == (1.9, 1.0)  # what the text above says
for name, run in runs.items():
    print(f"{name}: {problems(run[0])}")
    display(run[0][["seed", "success", "collisions", "min_clearance_m", "y_abs_max_m",
                    "smoothness_per_m", "fallbacks", "tau_a_mean_s"]])

# %% [markdown]
# ## The paper's figures: planar grids (the oncoming car in red at the same instants as the EV),
# and all seeds overlaid beside the paper's trajectories
#
# `figures/exp3_<reading>_grid.png`: one panel per seed of our run of (a) or (b), NN-[5,2,2], the
# EV's chassis (blue) and the oncoming car (red) every 0.5 s.

# %%
TITLES = {"exp3-explicit": "Experiment 3(a), explicit obstacle points, NN-[5,2,2]",
          "exp3-auxiliary": "Experiment 3(b), auxiliary setpoint, NN-[5,2,2]"}
for name, (summary, traj, _meta) in runs.items():
    fig = plotting.planar_grid(traj, scenarios.get(name), ncols=2, summary_df=summary,
                               title=f"{TITLES[name]}: our {len(summary)} seeds")
    plotting.savefig(fig, f"{name.replace('-', '_')}_grid", FIG_DIR)
    display(fig)

# `figures/exp3_<reading>_overlay.png`: all our seeds (left) beside the paper's ten (right,
# `data/paper/exp3_*_xy.csv`), on the paper's axes (x −3 … 53 m, y −2.1 … 5.6 m). Our auxiliary
# setpoint (orange cross) is drawn on our panel only: the paper never gives its own.

# %%
paper_xy = {"exp3-explicit": pd.read_csv(PAPER_DATA / "exp3_explicit_xy.csv"),
            "exp3-auxiliary": pd.read_csv(PAPER_DATA / "exp3_auxiliary_xy.csv")}
for name, (_summary, traj, _meta) in runs.items():
    fig = plotting.overlay(traj, paper_xy[name], scenarios.get(name), title=TITLES[name],
                           xlim=(-3.0, 53.0), ylim=(-2.1, 5.6))
    plotting.savefig(fig, f"{name.replace('-', '_')}_overlay", FIG_DIR)
    display(fig)

# %% [markdown]
# ## Numbers beside the paper's, and which reading is smoother

# %%
tables, smooth = [], {}
for name, (summary, traj, meta) in runs.items():
    agg, t = notebook.compare_run(name, summary, traj, meta)
    smooth[name] = agg["smoothness_per_m"]
    t.insert(0, "scenario", name)
    tables.append(t)
table = pd.concat(tables, ignore_index=True)
ctx.save_table(table, "exp3_vs_paper.csv")
display(table)
aux_smoother = smooth["exp3-auxiliary"] < smooth["exp3-explicit"]
print(f"mean smoothness_per_m: explicit {smooth['exp3-explicit']:.4f}, auxiliary "
      f"{smooth['exp3-auxiliary']:.4f} -> the auxiliary setpoint is smoother: {aux_smoother} "
      f"(the paper: yes)")

# %%
for name in NAMES:
    assert len(paper_xy[name]["seed"].unique()) == 10
if QUICK:  # n = 512: the explicit reading is collision-free; the auxiliary one (which does not
    # perceive the car) is reported above, seed by seed, and must solve at least one seed
    summary = runs["exp3-explicit"][0]
    assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
    assert runs["exp3-auxiliary"][0]["success"].any()
