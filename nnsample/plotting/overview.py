"""The overview's figures (notebook 00): the paper's Fig. 1 as boxes and arrows
(:func:`closed_loop_diagram`) and one control step of a closed loop (:func:`snapshot_figure`: the
path so far, a fan of sampled candidates' predictions, the winner's), drawn from the
:class:`~nnsample.experiments.closed_loop.Snapshot` that
:func:`nnsample.experiments.closed_loop.snapshot` records.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrowPatch, Polygon, Rectangle

from nnsample.experiments.closed_loop import Snapshot
from nnsample.nn.rollout import COLLIDED, REACHED
from nnsample.plotting.core import (
    AUX_COLOR,
    EV_CMAP,
    draw_arrow,
    draw_chassis,
    draw_road,
    extent,
    metre_ticks,
    moving_obstacles,
    obstacle_box,
    scenario_xy,
    waypoint_labels,
)
from nnsample.world.model import chassis_world


def closed_loop_diagram(ax: Axes | None = None) -> Figure:
    """The paper's Fig. 1: route selection -> Navi -> Filter -> s_t -> C -> a_t -> vehicle, with the
    measurements fed back to Navi and Filter."""
    if ax is None:
        fig = Figure(figsize=(7.0, 2.6), layout="constrained")
        ax = fig.subplots()
    fig = ax.get_figure()
    boxes = {"Navi": (1.2, 0.72), "Filter": (1.2, -0.15), "C": (3.1, -0.15),
             "vehicle": (4.9, -0.15)}
    sizes = {"Navi": (0.9, 0.5), "Filter": (0.9, 0.6), "C": (0.9, 0.6), "vehicle": (1.0, 0.7)}
    for name, (cx, cy) in boxes.items():
        w, h = sizes[name]
        ax.add_patch(Rectangle((cx - w / 2, cy - h / 2), w, h, fc="white", ec="black",
                               lw=2.0 if name == "C" else 1.0))
        ax.text(cx, cy, name, ha="center", va="center",
                fontweight="bold" if name == "C" else "normal")

    def arrow(pts: Sequence[tuple[float, float]]) -> None:
        xs, ys = zip(*pts, strict=True)
        ax.plot(xs[:-1], ys[:-1], color="black", lw=1.0)
        ax.add_patch(FancyArrowPatch(pts[-2], pts[-1], arrowstyle="-|>", mutation_scale=10,
                                     color="black", lw=1.0, shrinkA=0, shrinkB=0))

    arrow([(-0.05, 0.72), (0.75, 0.72)])
    ax.text(-0.6, 0.72, "human route\nselection", ha="center", va="center", fontsize=8)
    arrow([(1.2, 0.47), (1.2, 0.15)])
    arrow([(1.65, -0.15), (2.65, -0.15)])
    ax.text(2.15, -0.05, r"$s_t$", ha="center", va="bottom")
    arrow([(3.55, -0.15), (4.4, -0.15)])
    ax.text(3.97, -0.05, r"$a_t$", ha="center", va="bottom")
    arrow([(5.4, -0.15), (5.9, -0.15), (5.9, -0.75), (-0.05, -0.75), (-0.05, 0.02), (0.75, 0.02)])
    arrow([(-0.05, -0.32), (0.75, -0.32)])
    ax.text(2.95, -0.95, "extero- & proprioceptive measurements", ha="center", fontsize=8)
    ax.text(3.1, -0.58, "TSHC over θ of X(s, θ)", ha="center", fontsize=7, style="italic")
    ax.set_xlim(-1.3, 6.1)
    ax.set_ylim(-1.1, 1.1)
    ax.set_aspect("equal")
    ax.axis("off")
    return fig


def snapshot_figure(snap: Snapshot, limits: Sequence[float] | None = None,
                    figsize: tuple[float, float] | None = None) -> Figure:
    """The closed-loop idea at one control step: the path driven so far (chassis every 0.5 s,
    darker later), the current pose (filled), a fan of sampled candidates' predictions over the
    horizon (those of restart ``snap.restart``, around its incumbent; grey: collision-free,
    red: collide, green, on top: reach the active waypoint; each drawn up to where its rollout
    stopped), the winner theta*'s prediction (bold), the mission, the
    obstacle points the planner perceives at that step and moving obstacles at that instant."""
    sc, cfg = snap.scenario, snap.config
    t_now = snap.step * cfg.ts
    ex = snap.executed
    w = snap.winner.traj[0]
    if limits is None:
        frames = [ex[["x", "y"]].to_numpy(), w[:, :2][np.isfinite(w[:, 0])]]
        frames += scenario_xy(sc)
        limits = extent(frames, pad=3.0)
    x0, x1, y0, y1 = limits
    if figsize is None:
        width = 9.0
        figsize = (width, min(max(0.9 * width * (y1 - y0) / (x1 - x0) + 1.6, 3.2), 9.0))
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.subplots()
    draw_road(ax, sc)
    handles = []
    for k, g in enumerate(moving_obstacles(sc)):
        ax.add_patch(Polygon(obstacle_box(g, t_now), closed=True, fc="none", ec="red", lw=1.0))
        if k == 0:
            handles.append(Rectangle((0, 0), 1, 1, fc="none", ec="red", lw=1.0,
                                     label="moving obstacle now (its points extrapolated at "
                                           "constant velocity)"))
    pts = snap.obstacles
    if len(pts):
        ax.plot(pts[:, 0], pts[:, 1], "o", color="darkred", ms=3, zorder=4)
        handles.append(Line2D([], [], ls="none", marker="o", color="darkred", ms=3,
                              label=f"the {len(pts)} obstacle points perceived now"))
    status = np.asarray(snap.fan.status)
    groups = [(~np.isin(status, [REACHED, COLLIDED]), "0.45", "are collision-free but miss it"),
              (status == COLLIDED, "tab:red",
               "collide or break the virtual velocity constraint (drawn up to the stop)"
               if cfg.v_virtual > 0 else "collide (drawn up to the contact)"),
              (status == REACHED, "tab:green", "reach the active waypoint")]
    for sel, color, lab in groups:
        segs = [tr[np.isfinite(tr[:, 0]), :2] for tr in snap.fan.traj[sel]]
        ax.add_collection(LineCollection(segs, colors=color, linewidths=0.5, alpha=0.4,
                                         zorder=2))
        handles.append(Line2D([], [], color=color, lw=1.0, label=f"candidates that {lab}: "
                              f"{int(sel.sum())}"))
    ax.plot(w[:, 0], w[:, 1], color="tab:blue", lw=2.2, zorder=6)
    handles.append(Line2D([], [], color="tab:blue", lw=2.2,
                          label="the winner θ*'s prediction (its first control is applied)"))
    ev = matplotlib.colormaps[EV_CMAP]
    t = ex["t"].to_numpy()
    stride = max(int(round(0.5 / cfg.ts)), 1)
    for i in range(0, len(ex) - 1, stride):
        draw_chassis(ax, (ex["x"].iloc[i], ex["y"].iloc[i], ex["phi"].iloc[i]), sc,
                     ev(0.3 + 0.5 * float(t[i]) / max(float(t[-1]), 1e-9)), lw=0.5)
    ax.plot(ex["x"], ex["y"], color="navy", lw=1.4, zorder=5)
    handles.append(Line2D([], [], color="navy", lw=1.4, label="driven so far (closed loop)"))
    poly = chassis_world(snap.z[:3], sc.vehicle)
    ax.add_patch(Polygon(poly, closed=True, fc="navy", alpha=0.3, ec="navy", lw=1.2, zorder=5))
    m = sc.mission
    for i, (wp, lab) in enumerate(zip(m.waypoints, waypoint_labels(m), strict=True)):
        color = AUX_COLOR if lab is None else "red"
        draw_arrow(ax, wp[0], wp[1], wp[2], color, length=2.0, label=lab)
        if i == snap.goal_index:
            ax.plot(wp[0], wp[1], "o", ms=11, mfc="none", mec=color, mew=1.2, zorder=6)
    draw_arrow(ax, m.start[0], m.start[1], m.start[2], "green", length=2.0, label="start")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    metre_ticks(ax)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{sc.name}, seed {snap.seed}: the control step at t = {t_now:.1f} s\n"
                 f"{len(status)} of the {cfg.n} candidates of restart {snap.restart} (of "
                 f"{cfg.n_restarts}; the first is its incumbent), each rolled out over "
                 f"H = {cfg.horizon} steps; circled: the active waypoint",
                 fontsize=8)
    fig.legend(handles=handles, fontsize=7, loc="outside lower center", ncol=2, frameon=False)
    return fig
