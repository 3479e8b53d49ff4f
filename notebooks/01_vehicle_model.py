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
# # 01 · The vehicle model
#
# Kinematic bicycle, $z = [x, y, \varphi, v]$, controls $a \in [-1, 1]^2$ mapped to the steering
# angle $\delta = \delta_\max a[0]$ and the acceleration
# $u_v = u_v^\min + (a[1] + 1)/2\,(u_v^\max - u_v^\min)$; $l_f = 1.1$, $l_r = 1.4$,
# $\delta_\max = 40°$, $\dot\delta_\max = 20°/s$. The paper does not name the integrator: its own
# figure data prove forward Euler at $T_s$ (below).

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

from nnsample import notebook, plotting
from nnsample.world import scenarios

ctx = notebook.setup("01_vehicle_model", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR, PAPER_DATA = ctx.fig_dir, scenarios.DATA_PAPER
print(ctx.banner())


# %%
from nnsample.world.model import VehicleParams, map_controls, rate_limit_steering, step

vp = VehicleParams()
print(f"u_v range [{vp.uv_min:.3f}, {vp.uv_max:.3f}] m/s^2, a_idle = {vp.a_idle:.4f} "
      f"(zero acceleration), rate limit per step = {vp.rate_limit(0.1):.3f}, "
      f"turning radius {vp.turning_radius:.2f} m")
delta, uv = map_controls(np.array([[1.0, 1.0], [-1.0, -1.0], [0.0, vp.a_idle]]), vp)
display(pd.DataFrame({"a": ["[1, 1]", "[-1, -1]", "[0, a_idle]"], "delta [deg]": np.degrees(delta),
                      "u_v [m/s^2]": uv}))
assert abs(map_controls(np.array([0.0, vp.a_idle]), vp)[1]) < 1e-12
assert abs(vp.rate_limit(0.1) - 0.05) < 1e-12
assert rate_limit_steering(np.array(1.0), np.array(0.0), 0.05) == 0.05

# %% [markdown]
# ## Forward Euler: the paper's experiment 1, first steps
# In `exp1_states_seed0.csv`, $v(0.1) = u_v^\max \cdot 0.1$ while $x(0.1) = 0$: the position
# update used the old speed (0). Semi-implicit or exact integration would move the car.

# %%
paper = pd.read_csv(PAPER_DATA / "exp1_states_seed0.csv")
z1 = step(np.zeros(4), np.array([0.0, 1.0]), vp, 0.1)  # full throttle from rest
z2 = step(z1, np.array([0.0, 1.0]), vp, 0.1)
display(pd.DataFrame({"t": [0.1, 0.2], "x ours": [z1[0], z2[0]], "x paper": paper.x_m[1:3],
                      "v ours [km/h]": [z1[3] * 3.6, z2[3] * 3.6],
                      "v paper [km/h]": paper.v_kmh[1:3]}))
assert abs(z1[3] * 3.6 - paper.v_kmh[1]) < 1e-4 and paper.x_m[1] == 0.0 and z1[0] == 0.0
assert abs(z2[3] * 3.6 - paper.v_kmh[2]) < 1e-4  # a[1] = 1 again in the paper's second step
# x(0.2) = 0.1 v(0.1) cos(...): the paper's 0.0375 m is the Euler step with its (unknown) steering
print(f"Euler x(0.2) with a[0] = 0: {z2[0]:.4f} m; the paper: {paper.x_m[2]:.4f} m "
      f"(= 0.1 s x v(0.1) = {0.1 * z1[3]:.4f} m times cos of the slip/heading)")
assert abs(paper.x_m[2] - 0.1 * z1[3]) < 0.002

# %% [markdown]
# ## The steering-rate limit, in the paper's own controls (experiment 5)
# $|a_t[0] - a_{t-1}[0]| \le \dot\delta_\max T_s / \delta_\max = 0.05$; $a[1]$ has none.
#
# `figures/paper_exp5_controls.png` shows **the paper's** controls only (no run of ours): those
# of its seed 0 in experiment 5 with 3 waypoints, NN-[5,2,2] (`data/paper/exp5_3wp_controls_seed0.csv`).

# %%
ctrl = pd.read_csv(PAPER_DATA / "exp5_3wp_controls_seed0.csv")
print(f"max |Δa[0]| = {ctrl.a0.diff().abs().max():.4f}, max |Δa[1]| = "
      f"{ctrl.a1.diff().abs().max():.2f}")
assert ctrl.a0.diff().abs().max() <= 0.05 + 1e-5 and ctrl.a1.diff().abs().max() > 1.0
fig = plotting.controls_panel(None, ctrl, paper_label="paper, seed 0",
                              title="Experiment 5 (3 waypoints), NN-[5,2,2]: the paper's controls")
plotting.savefig(fig, "paper_exp5_controls", FIG_DIR)
display(fig)
