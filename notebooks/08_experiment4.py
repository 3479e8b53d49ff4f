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
# # 08 · Experiment 4: tracking four waypoints around a square
#
# Start $[0, 0, 0, 0]$; waypoints (10, 0, π/2), (10, 10, π), (0, 10, −π/2), (0, 0, 0), tracked in
# order, no obstacles, NN-[5,2,2]. The paper: all 4 reached in 10/10 seeds,
# $\bar\tau_a = 0.035$ s, v −37.1/1.2/35.0 km/h, P 74/90/110 m.
#
# Choices where the paper is silent (`nnsample.world.scenarios.exp4`): the waypoint speeds are 0; a run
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
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.studies import fidelity
from nnsample.world import scenarios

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

# `figures/exp4.png`: mission, the planar grid of our seeds and the states of our lowest seed. The
# paper's states figure of experiment 4 is an `\input` file (`Ex5_statesSingle0.tex`) that its
# LaTeX source does not contain, so there is no curve of the paper's to compare with; the states
# panel's legend says so.

# %%
fig = plotting.experiment_figure(traj, scenario, side="states", summary_df=summary,
                                 title=f"Experiment 4, NN-[5,2,2]: our {len(summary)} seeds",
                                 no_paper_note="paper: no curve to compare with\n"
                                               "(its states data are not in its source)")
plotting.savefig(fig, "exp4", FIG_DIR)
display(fig)

# %%
agg, table = notebook.compare_run(NAME, summary, traj, meta)
ctx.save_table(table, "exp4_vs_paper.csv")
print("waypoints reached per seed:", summary.set_index("seed")["waypoints_reached"].to_dict(),
      "of", len(scenario.mission.waypoints))
display(table)

# %% [markdown]
# ## Forward and reverse driving
# The paper's caption: every seed tracks all four waypoints "requiring alternating forward and
# reverse motion". Each seed's run split into moves of one direction (`nnsample.planning.metrics.moves`:
# signed lengths, + forward, − reverse; moves under 1 m merged away), and whether it has both.
# The verdict is printed, not asserted: whether our runs share this behaviour is a finding.

# %%
TS = float(meta["settings"]["config"].get("ts", 0.1))
directions = fidelity.seed_moves(traj, TS)
directions["forward_and_reverse"] = (directions["forward_m"] > 0) & (directions["reverse_m"] > 0)
display(directions.round(2))
both = bool(directions["forward_and_reverse"].all())
one_way = directions.loc[~directions["forward_and_reverse"], "seed"].tolist()
print(f"every seed drives both forward and in reverse (moves of >= 1 m): {both}"
      + ("" if both else f" -- NOT the paper's behaviour: seed(s) {one_way} drive one way only"))

# %%
if QUICK:
    assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
    assert (summary["waypoints_reached"] == 4).all()
    # forward and reverse driving is reported above, not asserted, in both modes: the quick run
    # (seed 0, n = 512) has driven the square forward only, and so have some committed seeds
