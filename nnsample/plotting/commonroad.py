"""The CommonRoad scenes (notebook 16): lanelets, goal region, the obstacles' real shapes and
each planner's seeds (:func:`commonroad_figure`), and the points perceived per control step
(:func:`point_counts_figure`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

from nnsample.plotting.core import (
    draw_arrow,
    draw_chassis,
    extent,
    metre_ticks,
    plt_figure,
)
from nnsample.world.mission import Scenario

CR_STYLES = {"NN sampler": dict(color="tab:blue", lw=1.0), "MPPI": dict(color="tab:orange", lw=1.0,
                                                                        ls="--"),
             # the benchmark's variants (notebook 19)
             "nn": dict(color="tab:blue", lw=1.0), "nn-margin-0.3": dict(color="tab:cyan", lw=1.0),
             "reactive": dict(color="tab:brown", lw=1.0, ls="-.")}


def commonroad_figure(scenario: Scenario, runs: dict[str, pd.DataFrame], title: str = "",
                      margin: float = 4.0, note: str = "", width: float = 8.0) -> Figure:
    """A CommonRoad scene (a scenario with a ``world``): its lanelets, the goal region, the
    obstacles' real shapes at t = 0 (solid) and at the end of the goal's time interval (dotted)
    with their recorded paths, the start and waypoint arrows, and each planner's seeds
    (``runs``: label -> trajectories with a ``seed`` column), the chassis at each seed's end.
    The limits hold the start, the goal and every seed's path, ``margin`` m around (equal
    aspect; the figure's height follows their ratio, so a long straight road is a strip);
    ``note`` is a line under the title (e.g. that two scenes' paths are identical, and why)."""
    from nnsample.world.commonroad import shapely_of

    world = scenario.world
    m = scenario.mission
    poses = np.vstack([m.start[None, :3], m.waypoints[:, :3]])
    tips = poses[:, :2] + 3.5 * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
    xy = [poses[:, :2], tips] + [traj[["x", "y"]].to_numpy() for traj in runs.values()]
    x0, x1, y0, y1 = extent(xy, pad=margin)
    # the axes' height at equal aspect (about 0.9 in of the width go to the y label and ticks),
    # plus the title, the x label and ticks
    height = min(max((width - 0.9) * (y1 - y0) / (x1 - x0) + 1.0 + 0.2 * bool(note), 2.0), 8.0)
    fig, ax = plt_figure(figsize=(width, height))
    for lan in world.cr.lanelet_network.lanelets:
        v = lan.polygon.vertices
        ax.add_patch(Polygon(v, closed=True, fc="0.93", ec="0.75", lw=0.4, zorder=0))
    goal = world.problem.goal.state_list[0]
    if getattr(goal, "position", None) is not None:
        g = shapely_of(goal.position)
        for part in getattr(g, "geoms", [g]):
            ax.add_patch(Polygon(np.asarray(part.exterior.coords), closed=True, fc="#d9f0d3",
                                 ec="green", lw=0.6, alpha=0.6, zorder=1))
    t_end = scenario.time_limit_s
    for o in world.obstacles:
        if o.dynamic:
            ax.plot(o.xy[:, 0], o.xy[:, 1], color="red", lw=0.6, alpha=0.6, zorder=2)
        for t, ls in ((0.0, "-"), (t_end, ":")):
            sh = o.shape_at(world.step_of(t))
            if sh is None:
                continue
            geom = shapely_of(sh)
            for part in getattr(geom, "geoms", [geom]):
                ax.add_patch(Polygon(np.asarray(part.exterior.coords), closed=True,
                                     fc="darkred" if not o.dynamic else "none", ec="darkred",
                                     ls=ls, lw=0.8, zorder=3))
        ax.annotate(str(o.obstacle_id), o.xy[0], fontsize=6, color="darkred", zorder=6)
    for label, traj in runs.items():
        style = CR_STYLES.get(label, dict(color="black", lw=1.0))
        for _seed, df in traj.groupby("seed"):
            ax.plot(df["x"], df["y"], zorder=4, **style)
            last = df.iloc[-1]
            draw_chassis(ax, (last["x"], last["y"], last["phi"]), scenario, style["color"], lw=0.6)
    draw_arrow(ax, m.start[0], m.start[1], m.start[2], "green", label="start")
    wp = m.waypoints[0]
    draw_arrow(ax, wp[0], wp[1], wp[2], "red", label="goal")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    metre_ticks(ax)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    handles = [Line2D([], [], label=k, **CR_STYLES.get(k, {})) for k in runs]
    handles += [Line2D([], [], color="darkred", lw=0.8, label="obstacle at t = 0"),
                Line2D([], [], color="darkred", lw=0.8, ls=":", label=f"at t = {t_end:g} s")]
    ax.legend(handles=handles, fontsize=6, loc="best")
    ax.set_title((title or scenario.name) + (f"\n{note}" if note else ""), fontsize=8)
    return fig


def point_counts_figure(counts: pd.DataFrame) -> Figure:
    """Perceived points per control step (``counts``: scene, t, obstacle_points, road_points,
    total), one panel per scene."""
    scenes = list(dict.fromkeys(counts["scene"]))
    fig, axes = plt_figure(figsize=(3.0 * len(scenes) + 0.6, 2.6), ncols=len(scenes))
    axes = np.atleast_1d(axes)
    for ax, name in zip(axes, scenes, strict=True):
        c = counts[counts["scene"] == name]
        for col, color in (("obstacle_points", "darkred"), ("road_points", "0.4"),
                           ("total", "black")):
            ax.step(c["t"], c[col], where="post", color=color, lw=1.0, label=col.replace("_", " "))
        ax.set_xlabel("t [s]")
        ax.set_ylim(bottom=0)
        ax.set_title(name.replace("commonroad-", ""), fontsize=8)
    axes[0].set_ylabel("points perceived per step")
    axes[0].legend(fontsize=6)
    return fig
