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
# # Collision checks (eq. 3)
#
# The chassis (3.8 m × 2 m, front edge 1.8 m ahead of the CoG, rear edge 2.0 m behind) is a
# convex polygon; a point $p_j$ collides when $A(\varphi)(p_j - [x, y]) < b(\varphi)$ holds row by
# row (strictly: a point on the edge does not collide). $A(\varphi) = N R(\varphi)^T$ with the
# edge normals $N$; $b$ does not depend on $\varphi$.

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

from nnsample import notebook, plotting, scenarios

ctx = notebook.setup("03_collision_checks", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR = ctx.fig_dir
print(ctx.banner())


# %%
import shapely

from nnsample.collision import A_b, collides, extrapolate, halfplanes
from nnsample.model import VehicleParams, chassis_world

vp = VehicleParams()
hp = halfplanes(vp.chassis)
A, b = A_b(np.radians(30), hp)
display(pd.DataFrame(np.column_stack([A, b]), columns=["A[:,0]", "A[:,1]", "b"]))

# %% [markdown]
# ## A picture, and agreement with shapely on random points

# %%
rng = np.random.default_rng(0)
pose = np.array([1.0, -0.5, np.radians(30)])
pts = rng.uniform(-5, 5, size=(20000, 2))
inside = collides(pose, pts, hp)
poly = shapely.Polygon(chassis_world(pose, vp))
ref = shapely.contains_properly(poly, shapely.points(pts))
print(f"{inside.sum()} of {len(pts)} points inside; disagreements with shapely: "
      f"{int((inside != ref).sum())}")
assert (inside == ref).all()
from matplotlib.figure import Figure

fig = Figure(figsize=(5, 4), layout="constrained")
plotting.halfplane_panel(fig.subplots(), pose, pts[:3000], inside[:3000], scenarios.get("exp1"))
plotting.savefig(fig, "collision_check", FIG_DIR)
display(fig)

# %% [markdown]
# Points exactly on an edge do not collide:

# %%
edge_pts = chassis_world(np.array([0.0, 0.0, 0.0]), vp)  # the vertices themselves
assert not collides(np.zeros(3), edge_pts, hp).any()
assert collides(np.zeros(3), np.array([[0.0, 0.0], [1.79, 0.99]]), hp).all()

# %% [markdown]
# ## Moving obstacles: constant-velocity extrapolation over the horizon
# The oncoming car of experiment 3 (20 km/h, heading π): its points move
# $h T_s \cdot 20/3.6$ m towards the EV in $h$ steps, extrapolated once per control step.

# %%
sc = scenarios.get("exp3-explicit")
p0 = sc.obstacle_points
h = np.arange(0, 201, 50)
ext = extrapolate(p0, h, 0.1)  # (len(h), 4, 2)
display(pd.DataFrame({"h": h, "x of front point [m]": ext[:, 0, 0]}))
assert np.allclose(ext[:, 0, 0], p0[0, 0] - h * 0.1 * 20 / 3.6)
assert np.allclose(ext[-1], sc.points_at(20.0)[:, :2])  # agrees with the scenario's truth
