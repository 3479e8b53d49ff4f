"""The motion primitives' figures (notebook 14): the task set with the encoded entries'
open-loop paths (:func:`primitive_tasks_figure`), hill climbing's incumbent per iteration
(:func:`primitive_training_figure`) and the N_restarts sweep (:func:`primitive_sweep_figure`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from nnsample.common.units import to_kmh
from nnsample.plotting.core import (
    draw_arrow,
    extent,
)


def primitive_tasks_figure(tasks: Sequence[Any], paths: dict[str, pd.DataFrame] | None = None,
                           ncols: int = 6, title: str = "") -> Figure:
    """One small panel per task of :mod:`nnsample.nn.primitives` in its EV-aligned frame: the
    start (green arrow), the goal (red arrow), the task's points, the road bounds, and (``paths``:
    task name -> :func:`nnsample.nn.primitives.open_loop` records) the encoded entry's open-loop
    path, blue when it reaches the goal, grey otherwise; ξ [m] / η [m] on the outer panels,
    ``title`` above."""
    n = len(tasks)
    nrows = int(math.ceil(n / ncols))
    fig = Figure(figsize=(2.0 * ncols, 1.75 * nrows + 0.3), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False).ravel())
    for i, (ax, task) in enumerate(zip(axes, tasks, strict=False)):
        g = task.goal_array
        pts = np.asarray(task.points).reshape(-1, 4)
        xy = [np.array([[0.0, 0.0], g[:2]])] + ([pts[:, :2]] if len(pts) else [])
        path = (paths or {}).get(task.name)
        if path is not None:
            xy.append(path[["x", "y"]].to_numpy())
            ok = path.attrs.get("reached", False)
            ax.plot(path["x"], path["y"], color="tab:blue" if ok else "0.6", lw=1.0, zorder=3)
        if len(pts):
            ax.scatter(pts[:, 0], pts[:, 1], s=3, color="black", zorder=2)
        if task.road is not None:
            for x0, y0, x1, y1 in task.road:
                ax.plot([x0, x1], [y0, y1], color="0.4", lw=0.8)
        lim = extent(xy, pad=2.5)
        ax.set_xlim(lim[0], lim[1])
        ax.set_ylim(lim[2], lim[3])
        span = max(lim[1] - lim[0], lim[3] - lim[2])
        draw_arrow(ax, 0.0, 0.0, 0.0, "tab:green", length=0.12 * span)
        draw_arrow(ax, g[0], g[1], g[2], "tab:red", length=0.12 * span)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{task.name}\n{to_kmh(task.v0):.0f} -> {to_kmh(g[3]):.0f} km/h", fontsize=6)
        ax.tick_params(labelsize=5)
        if i % ncols == 0:
            ax.set_ylabel("η [m]", fontsize=6, labelpad=1)
        if i + ncols >= n:
            ax.set_xlabel("ξ [m]", fontsize=6, labelpad=1)
    for ax in axes[n:]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=8)
    return fig


def primitive_training_figure(curve: pd.DataFrame) -> Figure:
    """Hill climbing's incumbent per iteration (``training.csv``): tasks reached (of the
    network's tasks) and the summed least distance of the others, one line per network and
    variant."""
    fig = Figure(figsize=(8.0, 3.0), layout="constrained")
    ax0, ax1 = fig.subplots(1, 2)
    for (variant, entry), g in curve.groupby(["variant", "entry"], sort=False):
        ls = "-" if variant == "library" else "--"
        lab = f"{variant}: {entry} ({int(g['tasks'].iloc[0])} tasks)"
        ax0.plot(g["iteration"], g["reached"] / g["tasks"], ls=ls, lw=1.2, label=lab)
        ax1.plot(g["iteration"], g["distance"], ls=ls, lw=1.2, label=lab)
    ax0.set_xlabel("iteration")
    ax0.set_ylabel("share of tasks reached")
    ax0.set_ylim(-0.05, 1.05)
    ax1.set_xlabel("iteration")
    ax1.set_ylabel("sum of least distances (not reached)")
    ax1.set_yscale("symlog", linthresh=1e-3)
    ax0.legend(fontsize=6)
    for ax in (ax0, ax1):
        ax.tick_params(labelsize=7)
    return fig


def primitive_sweep_figure(table: pd.DataFrame) -> Figure:
    """The N_restarts sweep (``sweep.csv``): seeds solved, mean tau_a and rollout-steps per
    control step against N_restarts, one line per experiment, without (dashed) and with
    (solid) the primitive warm start."""
    fig = Figure(figsize=(10.0, 3.2), layout="constrained")
    axes = fig.subplots(1, 3)
    cols = [("solved", "seeds solved"), ("tau_a_mean_s", "mean tau_a [s]"),
            ("work_mean", "rollout-steps per control step")]
    colors = {e: f"C{i}" for i, e in enumerate(dict.fromkeys(table["experiment"]))}
    for ax, (col, label) in zip(axes, cols, strict=True):
        for (e, m), g in table.groupby(["experiment", "primitives"], sort=False):
            g = g.sort_values("n_restarts")
            ax.plot(g["n_restarts"], g[col], marker="o" if m != "off" else "x", ms=3,
                    ls="-" if m != "off" else "--", color=colors[e], lw=1.0,
                    label=f"{e} ({'primitives' if m != 'off' else 'paper warm start'})")
        ax.set_xscale("log")
        ax.set_xticks(sorted(table["n_restarts"].unique()))
        ax.set_xticklabels([str(v) for v in sorted(table["n_restarts"].unique())])
        ax.set_xlabel("N_restarts")
        ax.set_ylabel(label)
        ax.tick_params(labelsize=7)
        if col != "solved":
            ax.set_yscale("log")
        else:  # a count of seeds: whole numbers only
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0].legend(fontsize=5, ncol=1)
    return fig
