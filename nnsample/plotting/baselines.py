"""The peers' figures: the RRT baselines (notebook 10: :func:`rrt_paths_figure` beside the NN
sampler's closed loops, :func:`rrt_kinodynamic_figure` success and planning time per experiment)
and MPPI (notebook 13: :func:`mppi_tuning_figure` CMA-ES's traces, :func:`trajectories_figure`
the planners' closed-loop paths over the mission).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nnsample.plotting.core import (
    AUX_COLOR,
    label_outer_xy,
    metre_ticks,
    mission_panel,
)
from nnsample.world.mission import Scenario


def rrt_paths_figure(name: str, summary: pd.DataFrame, paths: pd.DataFrame, scenario: Scenario,
                     combinations: Sequence[tuple[str, str]], nn: pd.DataFrame | None = None,
                     nn_success: Any = None, ncols: int = 4) -> Figure:
    """One panel per (planner, space) of ``combinations`` (their ``paths``, one colour per seed;
    failed runs' approximate paths dotted grey) and, with ``nn`` (columns ``seed, x, y``), the NN
    sampler's closed loops in a last panel (``nn_success``: seed -> solved).  All panels share
    limits that fit every path drawn, the NN sampler's included, and the mission."""
    panels = list(combinations) + ([("NN sampler", "closed loop")] if nn is not None else [])
    nrows = math.ceil(len(panels) / ncols)
    m = scenario.mission
    frames = [paths[["x", "y"]].to_numpy(float), m.waypoints[:, :2], m.start[None, :2]]
    if len(scenario.obstacle_points):
        frames.append(scenario.obstacle_points[:, :2])
    if nn is not None:
        frames.append(nn[["x", "y"]].to_numpy(float))
    xy = np.vstack(frames)
    xy = xy[np.isfinite(xy).all(axis=1)]
    x0, y0 = xy.min(0) - 2.5
    x1, y1 = xy.max(0) + 2.5
    fig = Figure(figsize=(3.0 * ncols, 3.0 * nrows * (y1 - y0) / (x1 - x0) + 0.6 * nrows),
                 layout="constrained")
    axes = fig.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False).ravel()
    cmap = matplotlib.colormaps["rainbow"]
    for ax, (planner, space) in zip(axes, panels, strict=False):
        if planner == "NN sampler":
            df, ok = nn, (nn_success if nn_success is not None else {})
        else:
            df = paths[(paths.planner == planner) & (paths.space == space)]
            s = summary[(summary.planner == planner) & (summary.space == space)]
            ok = s.set_index("seed")["success"]
        seeds = sorted(df["seed"].unique())
        for k, seed in enumerate(seeds):
            d = df[df.seed == seed]
            good = bool(ok.get(seed, False))
            ax.plot(d["x"], d["y"], lw=0.8 if good else 0.6, ls="-" if good else ":",
                    color=cmap(k / max(len(seeds) - 1, 1)) if good else "0.55")
        p = scenario.obstacle_points
        if len(p):
            ax.plot(p[:, 0], p[:, 1], "o", color="darkred", ms=2.5)
        aux = set(m.auxiliary)
        for i, wp in enumerate(m.waypoints):
            ax.annotate("", (wp[0] + 1.5 * math.cos(wp[2]), wp[1] + 1.5 * math.sin(wp[2])),
                        (wp[0], wp[1]), arrowprops=dict(arrowstyle="-|>", lw=1.2,
                                                        color=AUX_COLOR if i in aux else "red"))
        st = m.start
        ax.annotate("", (st[0] + 1.5 * math.cos(st[2]), st[1] + 1.5 * math.sin(st[2])),
                    (st[0], st[1]), arrowprops=dict(arrowstyle="-|>", color="green", lw=1.2))
        n_ok = int(np.sum([bool(ok.get(s_, False)) for s_ in seeds]))
        ax.set_title(f"{planner} / {space}: {n_ok}/{len(seeds)} solved", fontsize=8)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        metre_ticks(ax)
        ax.tick_params(labelsize=6)
    label_outer_xy(axes, len(panels), ncols)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(f"{name}: RRT paths (rear axle planned, CoG drawn; dotted grey: failed, "
                 "approximate) beside the NN sampler", fontsize=9)
    return fig


def rrt_kinodynamic_figure(tables: dict[str, pd.DataFrame], planners: Sequence[str],
                           budget_s: float | None = None) -> Figure:
    """Per experiment (the keys of ``tables``, :func:`nnsample.baselines.rrt.aggregate` frames
    with the NN sampler's row where present): the success rate of each kinodynamic planner
    (``planners``, on space ``"control"``) and of the NN sampler (0: marked "0"), and the median
    planning time of the successful runs (none solved: marked "-"), against the budget per
    segment ``budget_s`` (CPU seconds, a dashed line)."""
    exps = list(tables)
    names = [(p, "control") for p in planners] + [("NN sampler", "closed loop")]
    fig = Figure(figsize=(8.0, 3.3), layout="constrained")
    ax_s, ax_t = fig.subplots(1, 2)
    width = 0.8 / len(names)
    cmap = matplotlib.colormaps["tab10"]
    x = np.arange(len(exps))
    for k, (planner, space) in enumerate(names):
        rate, tmed = [], []
        for e in exps:
            t = tables[e]
            r = t[(t.planner == planner) & (t.space == space)]
            rate.append(float(r.success_rate.iloc[0]) if len(r) else math.nan)
            tmed.append(float(r.plan_time_s_median.iloc[0]) if len(r) else math.nan)
        if all(math.isnan(v) for v in rate):
            continue
        label = planner if space == "control" else "NN sampler (closed loop)"
        off = x + (k - (len(names) - 1) / 2) * width
        ax_s.bar(off, np.nan_to_num(rate), width, color=cmap(k), label=label)
        for xo, v in zip(off, rate, strict=True):
            if v == 0.0:
                ax_s.text(xo, 0.0, "0", ha="center", va="bottom", fontsize=7, color=cmap(k))
        if space == "control":
            ax_t.bar(off, np.nan_to_num(tmed), width, color=cmap(k))
            for xo, v in zip(off, tmed, strict=True):
                if math.isnan(v):
                    ax_t.text(xo, 0.0, "-", ha="center", va="bottom", fontsize=8, color=cmap(k))
    for ax in (ax_s, ax_t):
        ax.set_xticks(x, exps, fontsize=8)
        ax.tick_params(labelsize=7)
    ax_s.set_ylim(0, 1.05)
    ax_s.set_ylabel("success rate", fontsize=8)
    ax_s.set_title("solved within the budget (verified)", fontsize=9)
    ax_t.set_ylabel("median planning time of successes (wall s)", fontsize=8)
    ax_t.set_title("planning time (this machine; -: none solved)", fontsize=9)
    if budget_s is not None and math.isfinite(budget_s):
        ax_t.axhline(budget_s, color="0.4", ls="--", lw=0.8)
        ax_t.text(x[-1] + 0.45, budget_s, f"budget per segment\n{budget_s:.2f} CPU s",
                  ha="right", va="bottom", fontsize=7, color="0.3")
        ax_t.set_ylim(0, 1.3 * budget_s)
    fig.legend(*ax_s.get_legend_handles_labels(), loc="outside lower center", ncol=len(names),
               fontsize=7, frameon=False)
    return fig


def mppi_tuning_figure(trace: pd.DataFrame) -> Figure:
    """MPPI's tuning traces (notebook 13): the objective of every setting CMA-ES evaluated, in
    order, per experiment (one panel each), coloured by variant; the running best as a line."""
    names = list(dict.fromkeys(trace["experiment"]))
    fig = Figure(figsize=(2.4 * max(1, len(names)), 2.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, max(1, len(names)), squeeze=False)[0])
    colors = {"mppi": "tab:red", "smppi": "tab:green", "kmppi": "tab:purple"}
    for ax, name in zip(axes, names, strict=False):
        g = trace[trace["experiment"] == name]
        per = g.groupby(["variant", "evaluation"], sort=False)["objective"].mean().reset_index()
        per["i"] = np.arange(len(per))
        for var, h in per.groupby("variant", sort=False):
            ax.scatter(h["i"], h["objective"], s=8, color=colors.get(var, "k"), label=var)
        ax.plot(per["i"], per["objective"].cummin(), color="k", lw=0.8)
        ax.set_title(name, fontsize=8)
        ax.set_xlabel("setting evaluated", fontsize=7)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("objective (s, lower is better)", fontsize=7)
    axes[0].legend(fontsize=6)
    return fig


#: colour and line style of each MPPI budget in :func:`trajectories_figure` (notebook 13): red
#: dashed and purple dotted, told apart by both (red and orange dashed were hard to tell apart)
MPPI_BUDGET_STYLES = {"equal-steps": ("tab:red", "--"), "equal-time": ("tab:purple", ":")}


def trajectories_figure(scenario: Scenario, runs: Sequence[tuple[str, pd.DataFrame, str, str]],
                        title: str) -> Figure:
    """Planners' closed-loop paths over the mission: ``runs`` = (label, trajectories with a
    ``seed`` column, colour, line style), every seed drawn, one legend entry per run."""
    fig = Figure(figsize=(6.5, 5.0), layout="constrained")
    ax = fig.subplots()
    mission_panel(ax, scenario)
    for label, traj, color, ls in runs:
        for k, g in traj.groupby("seed"):
            ax.plot(g["x"], g["y"], color=color, lw=0.9, alpha=0.8, ls=ls,
                    label=label if k == traj["seed"].min() else None)
    ax.set_aspect("equal", adjustable="datalim")
    ax.relim()
    ax.autoscale()
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="best")
    return fig
