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
# # Experiment 4: tracking four waypoints around a square
#
# Start $[0, 0, 0, 0]$; waypoints (10, 0, π/2), (10, 10, π), (0, 10, −π/2), (0, 0, 0), tracked in
# order, no obstacles, NN-[5,2,2]. The paper: all 4 reached in 10/10 seeds,
# $\bar\tau_a = 0.035$ s, v −37.1/1.2/35.0 km/h, P 74/90/110 m.
#
# Choices where the paper is silent (`nnsample.scenarios.exp4`): the waypoint speeds are 0; a run
# ends unsolved after 120 s; the next waypoint becomes active as soon as the current one is
# reached within tolerance.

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
from IPython.display import display

from nnsample import notebook, plotting, scenarios

ctx = notebook.setup("08_experiment4", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR = ctx.fig_dir
results, problems = ctx.results, notebook.problems
print(ctx.banner())


# %%
NAME = "exp4"
scenario = scenarios.get(NAME)
summary, traj, meta = results(NAME, seeds=1)  # quick: one seed (a seed takes ~10-20 s here)
print(problems(summary))
display(summary[["seed", "success", "waypoints_reached", "sim_time_s", "reversals",
                 "path_len_m", "collisions", "tau_a_mean_s"]])

# %%
fig = plotting.experiment_figure(traj, scenario, side="states", summary_df=summary)
plotting.savefig(fig, "exp4", FIG_DIR)
display(fig)

# %%
agg, table = notebook.compare_run(NAME, summary, traj, meta)
ctx.save_table(table, "exp4_vs_paper.csv")
print("waypoints reached per seed:", summary.set_index("seed")["waypoints_reached"].to_dict(),
      "of", len(scenario.mission.waypoints))
display(table)

# %%
if QUICK:
    assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
    assert (summary["waypoints_reached"] == 4).all()
    assert (summary["reversals"] > 0).all()  # forward and reverse driving, as in the paper
