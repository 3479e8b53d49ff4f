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
# # 03 · Collision checks (eq. 3)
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

from nnsample import notebook, plotting
from nnsample.world import scenarios

ctx = notebook.setup("03_collision_checks", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR = ctx.fig_dir
print(ctx.banner())


# %%
import shapely

from nnsample.world.collision import A_b, collides, extrapolate, halfplanes
from nnsample.world.model import VehicleParams, chassis_world

vp = VehicleParams()
hp = halfplanes(vp.chassis)
A, b = A_b(np.radians(30), hp)
display(pd.DataFrame(np.column_stack([A, b]), columns=["A[:,0]", "A[:,1]", "b"]))

# %% [markdown]
# ## A picture, and agreement with shapely on random points
#
# `figures/collision_check.png`: eq. (3) for the chassis at x = 1 m, y = −0.5 m, φ = 30°: its
# half-planes' edges (dashed) and 3 000 random points, those inside all half-planes (collisions)
# in red; x and y in metres.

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

# %% [markdown]
# ## Between the samples: the swept check (not in the paper)
# Eq. (3) is evaluated at the samples $hT_s$ only. The oncoming car of experiment 3 closes at
# 70 km/h, 1.9 m per step, and the chassis is 2 m wide: a point can be in front of the chassis at
# one sample and beside or behind it at the next, having passed through it. The independent
# verifier (`python -m nnsample verify`, shapely, poses interpolated every 5 cm) found exactly that
# in 6 of the first 100 committed runs. The planner therefore also checks the motion between the
# samples by default (`PlannerConfig.collision = "swept"`; `"samples"` is the paper's check):
# in the vehicle frame the point moves on $q(s) = R(-s\,\Delta\varphi)(Q_0 + s\,\Delta Q)$, which
# stays within $m = (\Delta\varphi^2 (r_c + D) + 2|\Delta\varphi| D)/8$ of the chord
# $q(0) \to q(1)$ ($r_c$ the chassis radius, $D$ the relative displacement); the chord is clipped
# against the half-planes inflated by $m$ (Cyrus–Beck). The margin is zero when driving straight
# and a few centimetres in tight turns. Below: a point that eq. (3) misses, and a check of the swept
# test against densely interpolated shapely geometry. `figures/collision_swept.png`: the chassis
# at sample h (blue) and h + 1 (green), the poses in between (dotted), and an oncoming point
# outside the chassis at both samples (red circle, then square) that passes through it in
# between; x and y in metres.

# %%
from matplotlib.figure import Figure as _Figure

from nnsample.world.collision import chassis_radius, collides_swept, swept_margin

radius = chassis_radius(vp.chassis)
pose0, pose1 = np.array([0.0, 0.0, 0.0]), np.array([1.4, 0.0, 0.05])
p0, p1 = np.array([[2.5, 0.5]]), np.array([[-0.9, 0.5]])  # closing at 34 m/s relative
print("eq. (3) at h:", bool(collides(pose0, p0, hp)[0]), " at h + 1:", bool(collides(pose1, p1, hp)[0]),
      " swept:", bool(collides_swept(pose0, pose1, p0, p1, hp, radius)[0]))
assert not collides(pose0, p0, hp).any() and not collides(pose1, p1, hp).any()
assert collides_swept(pose0, pose1, p0, p1, hp, radius).all()
fig = _Figure(figsize=(5.5, 3.2), layout="constrained")
plotting.swept_panel(fig.subplots(), pose0, pose1, p0, p1, scenarios.get("exp3-explicit"))
plotting.savefig(fig, "collision_swept", FIG_DIR)
display(fig)

# %%
# random pose pairs and moving points against shapely at 200 interpolated instants
n_try = 300 if QUICK else 3000
rng = np.random.default_rng(7)
missed = flagged_far = hits = 0
for _ in range(n_try):
    a = np.r_[rng.uniform(-2, 2, 2), rng.uniform(-3, 3)]
    d = np.r_[rng.uniform(-2.5, 2.5, 2), rng.uniform(-0.4, 0.4)]
    q0 = rng.uniform(-6, 6, 2)
    dq = rng.uniform(-3, 3, 2)
    ours = bool(collides_swept(a, a + d, q0[None], (q0 + dq)[None], hp, radius)[0])
    dmin, truth = np.inf, False
    for f in np.linspace(0, 1, 201):
        poly_f = shapely.Polygon(chassis_world(a + f * d, vp))
        pt = shapely.Point(*(q0 + f * dq))
        dmin = min(dmin, poly_f.distance(pt))
        truth |= poly_f.contains(pt) and poly_f.exterior.distance(pt) > 1e-7
    hits += truth
    missed += truth and not ours
    m = float(swept_margin(d[2], np.abs(d[:2]).sum() + np.abs(dq).sum(), radius))
    # a flagged point is within sqrt(2) m (the inflated corners) plus the chord's own deviation
    # (about m near the chassis) of it at some instant: bound 2.5 m, plus 5 cm sampling slack
    flagged_far += ours and dmin > 2.5 * m + 0.05
print(f"{n_try} random cases: {hits} true contacts, {missed} missed by the swept check, "
      f"{flagged_far} flagged although farther than 2.5 margins (+ 5 cm sampling slack)")
assert missed == 0 and flagged_far == 0 and hits > 0
