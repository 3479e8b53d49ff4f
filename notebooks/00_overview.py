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
# # The method on one page
#
# Plessen's planner parameterises the controller C of the closed loop below by a small neural
# network $a = \mathcal{X}(s, \theta)$ (NN-[5,2,2]: 18 parameters, tanh) and, at **every** control
# step ($T_s = 0.1$ s), samples its parameters online:
#
# 1. perceive the state $z_t = [x, y, \varphi, v]$ and the obstacle points (4-D: position,
#    heading, speed; extrapolated at constant velocity over the horizon);
# 2. TSHC: $N_\text{restarts} = 15$ batches of $n = 20480$ candidates
#    $\theta + \sigma\,\varepsilon$ around the incumbent, each rolled out over $H = 200$ steps of
#    the kinematic bicycle with the features of eq. (2) fed back into the network, the steering
#    rate limit applied, and every chassis pose checked against every obstacle point (eq. 3);
# 3. rank the rollouts (reaching the goal within tolerance first, earlier is better; otherwise
#    collision-free and closest) and keep the best $\theta^\star$;
# 4. apply $a_t = \mathcal{X}(s_t, \theta^\star)$, step the vehicle, advance the waypoint when it
#    is reached.
#
# Notebooks 01–04 take each piece apart; 05–09 regenerate the paper's five experiments; 11
# compares every printed number with ours.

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

from nnsample import notebook, plotting, scenarios

ctx = notebook.setup("00_overview", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR, PAPER_DATA = ctx.fig_dir, scenarios.DATA_PAPER
results, problems = ctx.results, notebook.problems
print(ctx.banner())


# %%
fig = plotting.closed_loop_diagram()
plotting.savefig(fig, "closed_loop", FIG_DIR)
display(fig)

# %% [markdown]
# One run of experiment 1 (turn in place: $[0,0,0,0] \to [0,0,\pi,0]$), drawn in the paper's
# layout. Full mode: the committed results, all seeds; quick mode: one seed at n = 512.

# %%
scenario = scenarios.get("exp1")
summary, traj, meta = results("exp1", seeds=1)
print(problems(summary))
fig = plotting.experiment_figure(traj, scenario, side="states",
                                 paper_side_df=pd.read_csv(PAPER_DATA / "exp1_states_seed0.csv"),
                                 summary_df=summary)
plotting.savefig(fig, "overview_exp1", FIG_DIR)
display(fig)

# %%
if QUICK:
    assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
