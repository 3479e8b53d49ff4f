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
# # 06 · Experiment 2: the effect of the network size
#
# Straight driving at 50 km/h from $[0, 0, 0, 50/3.6]$ to $[50, 0, 0, 50/3.6]$, no obstacles,
# with NN-[5,2,2] (18 parameters), NN-[5,10,2] (82) and NN-[5,10,10,2] (192), and NN-[5,2,2]
# with the goal at 25 m (the † row). The paper's Table III: larger networks wiggle less
# (smaller $|y|^\max$) and cost more ($\bar\tau_a$ grows).
#
# Choices where the paper is silent: tanh on every layer; a run ends unsolved after 20 s;
# $|y|^\max$ and $v^\min/\bar v/v^\max$ are taken over all seeds' closed-loop samples (what the
# paper's own `exp2_nn522_xy.csv` gives: 33.5/–/64.9 km/h, 0.51 m).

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
import numpy as np
import pandas as pd
from IPython.display import display

import nnsample as ns
from nnsample import notebook, plotting
from nnsample.planning import metrics
from nnsample.studies import paper
from nnsample.world import scenarios

ctx = notebook.setup("06_experiment2", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR, PAPER_DATA = ctx.fig_dir, scenarios.DATA_PAPER
results, machine, problems = ctx.results, notebook.machine, notebook.problems
print(ctx.banner())


# %%
NAMES = ["exp2-nn522", "exp2-nn5102", "exp2-nn510102", "exp2-nn522-25m"]
# Quick mode: Taichi compiles a kernel per network size, which takes minutes on a small CPU
# machine; the two larger networks then run one seed on the NumPy twin at n = 256 instead (their
# tau_a is then the NumPy one, not comparable to the paper's). Full mode: the committed results.
QUICK_SETTINGS = {"exp2-nn5102": (1, ns.PlannerConfig(n=256, backend="numpy")),
                  "exp2-nn510102": (1, ns.PlannerConfig(n=256, backend="numpy"))}
runs = {name: results(name, *QUICK_SETTINGS.get(name, (2, None))) for name in NAMES}
for name, run in runs.items():
    print(f"{name}: {problems(run[0])}")

# %% [markdown]
# ## Table III regenerated

# %%
from nnsample.nn.network import n_params

rows = []
for name, (summary, traj, meta) in runs.items():
    agg = metrics.aggregate(summary, traj)
    layers = tuple(meta["settings"]["config"]["layers"])
    p = paper.PAPER[name]
    rows.append({"NN": str(list(layers)) + (" †" if name.endswith("25m") else ""),
                 "|θ|": n_params(layers),
                 "|y|max ours": agg["y_abs_max_m"], "|y|max paper": p["y_abs_max_m"],
                 "v min/mean/max ours": "/".join(f"{agg[k]:.1f}" for k in
                                                 ("v_min_kmh", "v_mean_kmh", "v_max_kmh")),
                 "v min/mean/max paper": f"{p['v_min_kmh']}/{p['v_mean_kmh']}/{p['v_max_kmh']}",
                 "τ̄a ours [s]": agg["tau_a_mean_s"], "τ̄a paper [s]": p["tau_a_mean_s"],
                 "τ̄a ratio": agg["tau_a_mean_s"] / p["tau_a_mean_s"],
                 "solved": f"{agg['solved']}/{agg['seeds']}"})
table3 = pd.DataFrame(rows)
ctx.save_table(table3, "table3.csv")
print(f"ours: {machine(runs[NAMES[0]][2])}; paper: {paper.MACHINE}")
display(table3)

# %% [markdown]
# The trade-off, checked (computed on our runs; quick mode uses only 2 seeds at n = 512, so the
# check is reported, not asserted):

# %%
ymax = [float(table3.loc[i, "|y|max ours"]) for i in range(3)]
tau = [float(table3.loc[i, "τ̄a ours [s]"]) for i in range(3)]
less_wiggling = ymax[0] > ymax[1] > ymax[2]
costlier = tau[0] < tau[1] < tau[2]
print(f"|y|max for [5,2,2], [5,10,2], [5,10,10,2]: {np.round(ymax, 3)} -> larger NN, smaller "
      f"|y|max: {less_wiggling} (paper: 0.51 > 0.29 > 0.26)")
print(f"tau_a: {np.round(tau, 4)} s -> larger NN, larger tau_a: {costlier} "
      f"(paper: 0.036 < 0.047 < 0.130)")

# %% [markdown]
# ## The trend of Table III: $|y|^\max$ per network, ours beside the paper's
#
# `figures/exp2_ymax_trend.png`: for each of the four rows of Table III (NN-[5,2,2], NN-[5,10,2],
# NN-[5,10,10,2] with the goal at 50 m, NN-[5,2,2] with it at 25 m), our $|y|^\max$ over all
# seeds (blue diamond; the bar spans the seeds' own maxima) beside the paper's (black), all on one
# y scale. The paper's point is the ordering 0.51 > 0.29 > 0.26 m of the 50 m rows.

# %%
LABELS = {"exp2-nn522": "NN-[5,2,2]", "exp2-nn5102": "NN-[5,10,2]",
          "exp2-nn510102": "NN-[5,10,10,2]", "exp2-nn522-25m": "NN-[5,2,2]\ngoal at 25 m"}
trend = pd.DataFrame([dict(label=LABELS[name], ours=float(table3.loc[i, "|y|max ours"]),
                           paper=float(table3.loc[i, "|y|max paper"]),
                           ours_lo=float(runs[name][0]["y_abs_max_m"].min()),
                           ours_hi=float(runs[name][0]["y_abs_max_m"].max()))
                      for i, name in enumerate(NAMES)])
display(trend)
assert np.allclose(trend["ours"], trend["ours_hi"])  # the max over all seeds is a seed's max
n_seeds = sorted({len(runs[name][0]) for name in NAMES})
fig = plotting.trend_figure(
    trend, quantity="|y|max [m]",
    title=f"Experiment 2 (Table III): |y|max per network; ours {'/'.join(map(str, n_seeds))} "
          f"seeds, paper 10")
plotting.savefig(fig, "exp2_ymax_trend", FIG_DIR)
display(fig)

# %% [markdown]
# ## Figures: all seeds of NN-[5,2,2] beside the paper's, and the planar grids
#
# `figures/exp2_nn522_overlay.png`: all our seeds of NN-[5,2,2] (left) beside the paper's ten
# (right, `data/paper/exp2_nn522_xy.csv`), on the paper's axes (x −2.45 … 51.46 m, y −1 … 1 m).
# `figures/exp2_<network>_grid.png`: one panel per seed of our runs of each network, the chassis
# every 0.5 s. The grids are stretched in y (not equal aspect: y spans the seeds' lateral extent
# plus the chassis, y = 0 dotted), so that lateral deviations of a few decimetres show; the
# chassis is drawn stretched with them.

# %%
summary, traj, meta = runs["exp2-nn522"]
paper_xy = pd.read_csv(PAPER_DATA / "exp2_nn522_xy.csv")
fig = plotting.overlay(traj, paper_xy, scenarios.get("exp2-nn522"),
                       title="experiment 2, NN-[5,2,2]", xlim=(-2.45, 51.46), ylim=(-1.0, 1.0))
plotting.savefig(fig, "exp2_nn522_overlay", FIG_DIR)
display(fig)

# %%
for name, (summary, traj, _meta) in runs.items():
    goal_x = scenarios.get(name).mission.waypoints[0, 0]
    fig = plotting.planar_grid(traj, scenarios.get(name), ncols=2, summary_df=summary,
                               aspect="stretched",
                               title=f"Experiment 2, {LABELS[name].replace(chr(10), ', ')}: our "
                                     f"{len(summary)} seeds, goal at x = {goal_x:g} m (y stretched)")
    plotting.savefig(fig, f"{name.replace('-', '_')}_grid", FIG_DIR)
display(fig)

# %%
assert set(paper_xy["seed"]) == set(range(10))
assert abs(paper_xy["y_m"].abs().max() - paper.PAPER["exp2-nn522"]["y_abs_max_m"]) < 0.01
if QUICK:
    for name, (summary, traj, _meta) in runs.items():
        assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
        # the goal is reached at x within 1 m of it, as the paper's trajectories stop at ~49 m
        goal_x = scenarios.get(name).mission.waypoints[0, 0]
        assert (traj.groupby("seed")["x"].max() > goal_x - 1.5).all()
