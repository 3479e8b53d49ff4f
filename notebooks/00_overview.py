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
# # 00 · The method on one page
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
# **Data flow.** This notebook reads no results: it runs one short closed loop now (the first
# second of one seed). Full mode writes its figures to `figures/`; quick mode (`NNSAMPLE_QUICK=1`,
# CI) runs it at n = 512 and writes under `NNSAMPLE_OUT` (a temporary folder if unset), never into
# tracked files.

# %%
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.world import scenarios

ctx = notebook.setup("00_overview", QUICK, OUT)
FIG_DIR = ctx.fig_dir
print(ctx.banner())


# %%
fig = plotting.closed_loop_diagram()
plotting.savefig(fig, "closed_loop", FIG_DIR)
display(fig)

# %% [markdown]
# **One control step of the closed loop.** Experiment 3(a) (an oncoming car in the EV's lane, road
# bounds; its 4 car points and 16 road-bound points are all the planner sees), seed 0, run up to
# the control step at t = 1.0 s. The figure shows what the planner does at that step: from the
# current pose (filled) it samples candidates θ + σε around an incumbent, each rolled out over
# the whole horizon with the network in the loop; the winner θ* of all restarts (bold blue) gives
# the control applied now, and 0.1 s later everything starts again from the new pose.
# `figures/overview_closed_loop.png` draws 300 of the n candidates of the **last** restart, the
# batch θ* is chosen in (drawn as the planner draws them, around that restart's incumbent, the
# result of the restarts before it; the first of them is that incumbent), rolled out with the
# NumPy twin of the kernel. (Until issue 30 it drew restart 1's, around the warm start: at this
# step the warm start, last step's θ*, collides with a road-bound point perceived only now, and
# none of those 300 reached the goal, while θ* does; the legend's "reach: 0" stood beside a
# winner that reaches.) The candidates with a small σ stay close to the warm start, those with σ of 1 to 10
# scatter. Full mode: the paper's n = 20480; quick mode: n = 512. It costs 11 planner calls (10
# steps, and the last step's first 14 restarts again for the incumbent) and one small NumPy
# rollout.

# %%
import nnsample as ns
from nnsample.experiments import closed_loop

config = ns.PlannerConfig(n=512) if QUICK else ns.PlannerConfig()
snap = closed_loop.snapshot(scenarios.get("exp3-explicit"), config, seed=0, t_s=1.0, n_fan=300)
fig = plotting.snapshot_figure(snap)
plotting.savefig(fig, "overview_closed_loop", FIG_DIR)
display(fig)

# %%
from nnsample.nn.rollout import COLLIDED, REACHED, STATUS_NAMES

counts = pd.Series(snap.fan.status).map(STATUS_NAMES).value_counts()
print(f"step {snap.step} (t = {snap.step * config.ts:.1f} s): candidates by outcome:",
      counts.to_dict(), "; the winner:", STATUS_NAMES[int(snap.winner.status[0])])
# the winner never collides where a collision-free candidate exists (the ranking puts
# collision-free first), and the closed loop so far is the records of the steps before this one
assert not ((snap.fan.status != COLLIDED).any() and snap.winner.status[0] == COLLIDED)
assert len(snap.executed) == snap.step + 1 and snap.step == 10
assert snap.restart == config.n_restarts  # the fan is of the batch theta* is chosen in
if snap.winner.status[0] == REACHED:  # the fan's incumbent reaches when theta* does (N_iter_max 1)
    assert (snap.fan.status == REACHED).any()
if QUICK:  # true of this seed at n = 512 too
    assert snap.winner.status[0] == REACHED
