"""The feature vector's figure (notebook 02): a replica of the paper's Fig. 2 (:func:`frame_figure`).

The paper's Fig. 2 is a TikZ sketch: the world axes x, y at the origin; a rectangular vehicle
(red) with its centre of gravity, heading phi (against the dashed x direction) and speed v; the
EV-aligned axes xi (forward) and eta (left) at the centre of gravity; a goal setpoint zeta^goal (a
blue arrow: position and heading) ahead-left of the vehicle; obstacle points (green dots: a small
cluster ahead and two rows parallel to the vehicle, left and right); and a grey "range field", a
rectangle aligned with the vehicle reaching about one car length behind it and three ahead.

:func:`frame_figure` draws the same scene from project objects: the vehicle is the scenario's
chassis (:class:`nnsample.world.model.VehicleParams`) at ``mission.start``, the goal is
``mission.waypoints[0]``, the deviations ``xi^goal - xi`` and ``eta^goal - eta`` (drawn as the two
legs from the centre of gravity to the goal, in the EV frame) and the feature vector come from
:mod:`nnsample.world.features`, and the obstacle points are the 4-D points the planner perceives
from that pose (``Scenario.perceive``: the scenario's points with their heading and speed, and the
road-bound points of :class:`nnsample.world.mission.RoadPerception`).  The range field is where
the planner perceives road-bound points from that pose: along the vehicle from
``RoadPerception.behind`` behind it to ``spacing (points_per_bound - 1) - behind`` ahead of it
(1.0 m and 12.3 m by default), across the road between its bounds (the paper gives its range
field no size).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Arc, FancyArrowPatch, Polygon

from nnsample.plotting.core import draw_road, metre_ticks
from nnsample.world.features import deviations, feature_vector
from nnsample.world.mission import Scenario
from nnsample.world.model import chassis_world, vehicle_to_world, world_to_vehicle

#: gids of the two deviation legs (``Line2D``), so that a notebook can read back what was drawn
DEV_XI_GID = "dev_xi"
DEV_ETA_GID = "dev_eta"
RANGE_GID = "range_field"
POINT_COLOR = "darkgreen"
GOAL_COLOR = "tab:blue"
EV_COLOR = "red"


def range_field(scenario: Scenario, pose: np.ndarray, pad: float = 0.5) -> np.ndarray:
    """``[xi0, xi1, eta0, eta1]`` (EV frame, m): where the planner perceives road-bound points from
    ``pose``; along the vehicle the :class:`~nnsample.world.mission.RoadPerception` window, across
    it the perceived road points ``pad`` m wide (without road bounds: twice the chassis width)."""
    rp = scenario.perception
    xi0, xi1 = -rp.behind, -rp.behind + rp.spacing * (rp.points_per_bound - 1)
    road = scenario.road_points(pose)
    if len(road):
        eta = world_to_vehicle(pose, road[:, :2])[:, 1]
        eta0, eta1 = float(eta.min()) - pad, float(eta.max()) + pad
    else:
        half = float(np.abs(np.asarray(scenario.vehicle.chassis)[:, 1]).max())
        eta0, eta1 = -2.0 * half, 2.0 * half
    return np.array([xi0, xi1, eta0, eta1])


def _arrow(ax, p0, p1, color, lw=2.0, scale=12, z=6, ls="-"):
    ax.add_patch(FancyArrowPatch(tuple(p0), tuple(p1), arrowstyle="-|>", mutation_scale=scale,
                                 lw=lw, color=color, zorder=z, shrinkA=0, shrinkB=0, ls=ls))


def frame_figure(scenario: Scenario, a0_prev: float = 0.0, t: float = 0.0,
                 arrow_s: float = 0.15, figsize: tuple[float, float] = (8.0, 5.6)) -> Figure:
    """A replica of the paper's Fig. 2 for ``scenario``: vehicle at ``mission.start``, goal
    ``mission.waypoints[0]``, the points perceived at time ``t`` (speed arrows show ``arrow_s``
    seconds of motion), the range field (:func:`range_field`), the deviations and the feature
    vector ``s_t`` (eq. 2, previous steering ``a0_prev``) of :mod:`nnsample.world.features`."""
    z = np.asarray(scenario.mission.start, float)
    goal = np.asarray(scenario.mission.waypoints[0], float)
    dev = deviations(z, goal)
    s = feature_vector(z, goal, a0_prev)
    x, y, phi, v = z
    e_xi = np.array([math.cos(phi), math.sin(phi)])
    e_eta = np.array([-math.sin(phi), math.cos(phi)])
    cog = z[:2]

    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.subplots()
    # range field: an EV-aligned rectangle, as the paper's
    f = range_field(scenario, z)
    corners = vehicle_to_world(z, np.array([[f[0], f[2]], [f[1], f[2]], [f[1], f[3]],
                                            [f[0], f[3]]]))
    ax.add_patch(Polygon(corners, closed=True, fc="0.93", ec="0.5", lw=1.0, zorder=0,
                         gid=RANGE_GID))
    lab = vehicle_to_world(z, np.array([f[0] + 0.2, f[2] - 0.15]))
    ax.text(lab[0], lab[1], f"range field (road points perceived: ξ ∈ [{f[0]:.1f}, {f[1]:.1f}] m)",
            color="0.35", fontsize=7, ha="left", va="top", rotation=math.degrees(phi),
            rotation_mode="anchor", zorder=1)
    draw_road(ax, scenario)
    for line in ax.lines:  # the full bounds faintly: only the points in the field are perceived
        line.set(color="0.75", lw=0.8, ls=":")

    # world frame at the origin
    for d, name in (((1.0, 0.0), "x"), ((0.0, 1.0), "y")):
        _arrow(ax, (0.0, 0.0), (2.0 * d[0], 2.0 * d[1]), "black", lw=1.2, scale=9)
        ax.text(2.3 * d[0] - 0.15 * d[1], 2.3 * d[1] - 0.15 * d[0], name, fontsize=9,
                ha="center", va="center")

    # obstacle points (4-D): position dots, heading and speed as arrows
    pts = scenario.perceive(z, t)
    ax.plot(pts[:, 0], pts[:, 1], "o", color=POINT_COLOR, ms=4, zorder=4)
    for px, py, ph, sp in pts:
        if sp != 0.0:
            _arrow(ax, (px, py), (px + arrow_s * sp * math.cos(ph), py + arrow_s * sp * math.sin(ph)),
                   POINT_COLOR, lw=1.0, scale=8, z=4)
    moving = pts[pts[:, 3] != 0.0]
    if len(moving):
        top = moving[int(np.argmax(moving[:, 1]))]
        ax.annotate(f"obstacle points data\n(x, y, heading {math.degrees(moving[0, 2]):.0f}°, "
                    f"speed {moving[0, 3]:.1f} m/s)", (top[0], top[1]), xytext=(0, 16),
                    textcoords="offset points", color=POINT_COLOR, fontsize=7, ha="center",
                    va="bottom", bbox=dict(fc="white", ec="none", alpha=0.8, pad=1.0))
    static = pts[pts[:, 3] == 0.0]
    if len(static):  # label the foremost point of the rightmost bound
        q = world_to_vehicle(z, static[:, :2])
        right = np.isclose(q[:, 1], q[:, 1].min(), atol=0.5)
        low = static[np.flatnonzero(right)[int(np.argmax(q[right, 0]))]]
        ax.annotate("road points (speed 0)", (low[0], low[1]), xytext=(-4, 6),
                    textcoords="offset points", color=POINT_COLOR, fontsize=7, ha="right",
                    va="bottom")

    # the vehicle: chassis, CoG, heading phi against the x direction, EV-aligned axes xi, eta
    ax.add_patch(Polygon(chassis_world(z, scenario.vehicle), closed=True, fc=(1.0, 0.0, 0.0, 0.2),
                         ec="black", lw=1.0, zorder=3))
    ax.plot([x], [y], "o", color=EV_COLOR, ms=4, zorder=7)
    ax.plot([x, x + 3.5], [y, y], color="0.5", ls="--", lw=0.8, zorder=2)
    ax.add_patch(Arc((x, y), 5.0, 5.0, theta1=min(0.0, math.degrees(phi)),
                     theta2=max(0.0, math.degrees(phi)), color="black", lw=0.9, zorder=5))
    ax.text(x + 2.95 * math.cos(phi / 2), y + 2.95 * math.sin(phi / 2), "φ", fontsize=10,
            ha="center", va="center")
    _arrow(ax, cog, cog + 3.0 * e_xi, EV_COLOR, lw=2.4)
    _arrow(ax, cog, cog + 2.0 * e_eta, EV_COLOR, lw=2.4)
    tip = cog + 3.0 * e_xi + 0.55 * e_eta
    ax.text(tip[0], tip[1], "ξ", color=EV_COLOR, fontsize=11, ha="center", va="center")
    tip = cog + 2.3 * e_eta - 0.4 * e_xi
    ax.text(tip[0], tip[1], "η", color=EV_COLOR, fontsize=11, ha="center", va="center")
    tip = cog + 2.1 * e_xi + 0.45 * e_eta
    ax.text(tip[0], tip[1], "v", fontsize=10, ha="center", va="center")

    # the goal setpoint and its deviations in the EV frame: xi leg, then eta leg
    corner = cog + dev[0] * e_xi
    end = corner + dev[1] * e_eta
    ax.plot([cog[0], corner[0]], [cog[1], corner[1]], color=GOAL_COLOR, ls="--", lw=1.2,
            zorder=5, gid=DEV_XI_GID)
    ax.plot([corner[0], end[0]], [corner[1], end[1]], color=GOAL_COLOR, ls="--", lw=1.2,
            zorder=5, gid=DEV_ETA_GID)
    m = cog + 0.7 * dev[0] * e_xi + 0.2 * e_eta
    ax.text(m[0], m[1], f"ξ$^{{goal}}$ − ξ = {dev[0]:.2f} m", color=GOAL_COLOR, fontsize=8,
            ha="center", va="bottom", rotation=math.degrees(phi), rotation_mode="anchor")
    m = corner + 0.5 * dev[1] * e_eta + 0.5 * e_xi
    ax.text(m[0], m[1], f"η$^{{goal}}$ − η = {dev[1]:.2f} m", color=GOAL_COLOR, fontsize=8,
            ha="left", va="center")
    ax.plot([goal[0]], [goal[1]], "o", color="black", ms=4, zorder=7)
    _arrow(ax, goal[:2], goal[:2] + 2.5 * np.array([math.cos(goal[2]), math.sin(goal[2])]),
           GOAL_COLOR, lw=2.4)
    ax.annotate(f"ζ$^{{goal}}$ = ({goal[0]:.1f} m, {goal[1]:.1f} m, "
                f"{math.degrees(goal[2]):.0f}°, {goal[3]:.1f} m/s)", (goal[0], goal[1]),
                xytext=(-8, 4), textcoords="offset points", color=GOAL_COLOR, fontsize=8,
                ha="right", va="bottom")

    # the numbers: deviations and the feature vector of eq. (2)
    ax.text(0.99, 0.02,
            f"z = (x, y, φ, v) = ({x:.1f} m, {y:.1f} m, {math.degrees(phi):.0f}°, {v:.1f} m/s)\n"
            f"features.deviations(z, ζ$^{{goal}}$):\n"
            f"ξ$^{{goal}}$ − ξ = {dev[0]:.3f} m,  η$^{{goal}}$ − η = {dev[1]:.3f} m\n"
            f"φ$^{{goal}}$ − φ = {math.degrees(dev[2]):.1f}°,  v$^{{goal}}$ − v = {dev[3]:.2f} m/s\n"
            f"s$_t$ (eq. 2, a$_{{t-1}}$[0] = {a0_prev:g}) = [" + ", ".join(f"{q:.3f}" for q in s)
            + "]", transform=ax.transAxes, fontsize=7, ha="right", va="bottom",
            bbox=dict(boxstyle="round", fc="white", ec="0.6", lw=0.6), zorder=8)

    xy = np.vstack([corners, pts[:, :2], [[0.0, 0.0]], goal[None, :2],
                    chassis_world(z, scenario.vehicle)])
    x0, y0 = xy.min(0) - 1.5
    x1, y1 = xy.max(0) + 1.5
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0 - 2.0, y1 + 1.0)
    ax.set_aspect("equal", adjustable="box")
    metre_ticks(ax)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Replica of the paper's Fig. 2: world frame x, y; EV-aligned frame ξ, η; goal "
                 "setpoint ζ$^{goal}$;\nobstacle points in the range field around the vehicle "
                 "(red, the project's chassis)", fontsize=9)
    return fig
