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
# # 02 · The feature vector (eq. 2) and the goal tolerance
#
# $s_{t+h} = [(\xi^g - \xi)/\Delta\xi,\ (\eta^g - \eta)/\Delta\eta,\ (\varphi^g - \varphi)/\Delta\varphi,
# \ (v^g - v)/\Delta v,\ a_{t-1+h}[0]]$: the goal's deviations in the EV-aligned frame ($\xi$
# forward, $\eta$ left), normalised by $\Delta = [30, 3.5, 2\pi, 120/3.6]$. The heading is
# continuous, so its error is wrapped to $(-\pi, \pi]$ (a choice the paper implies: experiment 1's
# heading runs past a full turn). A waypoint is reached when each deviation is within
# $\varepsilon = [1.0\,\text{m}, 0.25\,\text{m}, 10°, 5\,\text{km/h}]$ in that same frame.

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

from nnsample import notebook
from nnsample.world import scenarios

ctx = notebook.setup("02_feature_vector", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR = ctx.fig_dir
PAPER_DATA = scenarios.DATA_PAPER
print(ctx.banner())


# %%
from nnsample.world.features import Tolerances, deviations, feature_vector, reached, wrap_angle

z = np.array([2.0, 1.0, np.pi / 2, 3.0])
goal = np.array([0.0, 0.0, np.pi, 0.0])
print("deviations [xi, eta, phi, v]:", np.round(deviations(z, goal), 4))
print("s =", np.round(feature_vector(z, goal, 0.3), 4))
# goal 2 m behind-right of a car heading north: xi = -1 (behind), eta = +2 (left)
assert np.allclose(deviations(z, goal)[:2], [-1.0, 2.0])

# %% [markdown]
# ## The paper's Fig. 2, replicated from the project's objects
# `figures/paper_fig2_frame.png` redraws the paper's Fig. 2 (its TikZ sketch) from a real scenario:
# the world axes $x$, $y$ (metres) at the origin; the vehicle (red: the project's chassis,
# `VehicleParams().chassis`, 3.8 m × 2 m around the centre of gravity) at pose
# $z = (4\,\text{m}, 3\,\text{m}, 15°, 3\,\text{m/s})$, its heading $\varphi$ against the
# dashed $x$ direction and its speed $v$; the EV-aligned axes $\xi$ (forward) and $\eta$ (left) at
# the centre of gravity; a goal setpoint $\zeta^\text{goal}$ (blue: position and heading) and the
# two deviations $\xi^\text{goal} - \xi$, $\eta^\text{goal} - \eta$ drawn as legs in the EV
# frame, with the numbers that `features.deviations` and `features.feature_vector` (eq. 2) return;
# the 4-D obstacle points the planner perceives from that pose (`Scenario.perceive`: an oncoming
# car's 6 points with heading and speed arrows, 0.15 s of motion, and the static road-bound points);
# and the range field, an EV-aligned rectangle as in the paper. The paper gives the field no size;
# ours is where the project perceives road-bound points (`RoadPerception`: 8 points 1.9 m apart
# from 1 m behind the vehicle, so $\xi \in [-1, 12.3]$ m, across the road between its bounds; the
# scenario's own obstacle points are given to the planner wherever they are, and a CommonRoad
# scene perceives road points within 30 m). The cell checks that the legs drawn are the
# deviations the feature function returns, that they rebuild the goal, that rotating the world
# frame leaves $\xi$, $\eta$ (and the whole feature vector) unchanged, and that every perceived
# road point lies inside the range field drawn.

# %%
from matplotlib.lines import Line2D

from nnsample import plotting
from nnsample.world.mission import Mission, Scenario
from nnsample.world.model import vehicle_to_world, world_to_vehicle

ev = np.array([4.0, 3.0, np.radians(15.0), 3.0])  # the vehicle's pose z = [x, y, phi, v]
goal2 = np.array([11.0, 6.0, np.radians(70.0), 2.0])  # an exemplary goal setpoint
# a road along the vehicle (bounds 2.5 m right and 5 m left of it) and an oncoming car ahead-left
road = np.concatenate([vehicle_to_world(ev, [[-8.0, eta], [30.0, eta]]).ravel()
                       for eta in (-2.5, 5.0)]).reshape(2, 4)
car = vehicle_to_world(ev, [[a, b] for a in (10.2, 11.2, 12.2) for b in (3.0, 4.4)])
car = np.column_stack([car, np.full(6, ev[2] + np.pi), np.full(6, 4.0)])  # heading, speed 4 m/s
fig2 = Scenario("paper_fig2", Mission(ev, goal2), obstacle_points=car, road_bounds=road)

fig = plotting.frame_figure(fig2, a0_prev=0.0)
plotting.savefig(fig, "paper_fig2_frame", FIG_DIR)
display(fig)

dev2 = deviations(ev, goal2)
print("deviations [xi, eta, phi, v]:", np.round(dev2, 4))
print("s_t =", np.round(feature_vector(ev, goal2, 0.0), 4))
# the two legs drawn, read back from the figure, are the feature function's xi and eta
legs = {ln.get_gid(): ln.get_xydata() for ln in fig.axes[0].get_lines()
        if isinstance(ln, Line2D) and ln.get_gid() in ("dev_xi", "dev_eta")}
xi_leg = world_to_vehicle(ev, legs["dev_xi"][1]) - world_to_vehicle(ev, legs["dev_xi"][0])
eta_leg = world_to_vehicle(ev, legs["dev_eta"][1]) - world_to_vehicle(ev, legs["dev_eta"][0])
assert np.allclose(xi_leg, [dev2[0], 0.0]) and np.allclose(eta_leg, [0.0, dev2[1]])
assert np.allclose(legs["dev_eta"][1], goal2[:2])  # the legs end at the goal


def rotated(q: np.ndarray, alpha: float) -> np.ndarray:
    """The pose ``q = [x, y, phi, v]`` in a world frame rotated by ``-alpha`` about its origin."""
    c, s = np.cos(alpha), np.sin(alpha)
    return np.array([c * q[0] - s * q[1], s * q[0] + c * q[1], q[2] + alpha, q[3]])


# rotating the world frame (about its origin, by any angle) leaves xi, eta and s_t unchanged,
# while the world-frame differences x_goal - x, y_goal - y change
for alpha in np.radians([30.0, 90.0, -135.0, 200.0]):
    r_ev, r_goal = rotated(ev, alpha), rotated(goal2, alpha)
    assert np.allclose(deviations(r_ev, r_goal), dev2)
    assert np.allclose(feature_vector(r_ev, r_goal, 0.0), feature_vector(ev, goal2, 0.0))
    assert not np.allclose((r_goal - r_ev)[:2], (goal2 - ev)[:2])
# every road point the planner perceives from this pose lies in the range field drawn
fxi0, fxi1, feta0, feta1 = plotting.range_field(fig2, ev)
rp_ev = world_to_vehicle(ev, fig2.road_points(ev)[:, :2])
assert len(rp_ev) == 16
assert np.all((rp_ev[:, 0] >= fxi0 - 1e-9) & (rp_ev[:, 0] <= fxi1 + 1e-9))
assert np.all((rp_ev[:, 1] >= feta0) & (rp_ev[:, 1] <= feta1))
print(f"range field: xi in [{fxi0:.1f}, {fxi1:.1f}] m, eta in [{feta0:.1f}, {feta1:.1f}] m")

# %% [markdown]
# ## Wrapping

# %%
d = np.array([0.0, np.pi, -np.pi, 3 * np.pi, 2 * np.pi + 0.1, -2 * np.pi - 0.1])
display(pd.DataFrame({"Δφ [rad]": d, "wrapped": wrap_angle(d)}))
assert np.all(wrap_angle(d) <= np.pi) and np.all(wrap_angle(d) > -np.pi)
assert np.isclose(wrap_angle(3 * np.pi), np.pi) and np.isclose(wrap_angle(-np.pi), np.pi)

# %% [markdown]
# ## The paper's experiment 1 ends inside the tolerances, in the EV frame
# Its last recorded state (0.79, −0.30) m, 170°, −2.1 km/h has $|y| = 0.30 > 0.25$ in world
# coordinates, but in the EV-aligned frame the lateral deviation is only ≈ 0.16 m: the check is in
# the EV frame.

# %%
last = pd.read_csv(PAPER_DATA / "exp1_states_seed0.csv").iloc[-1]
z_end = np.array([last.x_m, last.y_m, np.radians(last.phi_deg), last.v_kmh / 3.6])
goal1 = scenarios.get("exp1").mission.waypoints[0]
dev = deviations(z_end, goal1)
tol = Tolerances()
display(pd.DataFrame({"deviation": ["ξ [m]", "η [m]", "φ [deg]", "v [km/h]"],
                      "value": [dev[0], dev[1], np.degrees(dev[2]), dev[3] * 3.6],
                      "tolerance": [tol.xi, tol.eta, np.degrees(tol.phi), tol.v * 3.6]}))
world_eta_ok = abs(goal1[1] - z_end[1]) <= tol.eta
print(f"reached (EV frame): {bool(reached(z_end, goal1))}; the same test in world axes would "
      f"pass |Δy| <= 0.25: {world_eta_ok}")
assert bool(reached(z_end, goal1)) and not world_eta_ok
