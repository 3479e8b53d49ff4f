"""The figures of experiments 1 to 5 (notebooks 05-09; notebook 01 draws the paper's controls
with :func:`controls_panel`), in the paper's layout.

* :func:`planar_grid` -- one small panel per seed, the chassis every 0.5 s, darker later (blue: the
  EV; red: moving obstacles, e.g. experiment 3's oncoming car, at the same instants); shared
  limits, or each panel its own (``limits="own"``); x/y labels on the outer panels;
* :func:`overlay` -- all seeds on one axes, the paper's digitised curves beside them;
* :func:`states_panel` / :func:`controls_panel` -- x, y, phi, v (or a[0], a[1]) of one seed over t,
  with the paper's seed-0 curve (headings unwrapped, :func:`unwrap_deg`, or both wrapped to one
  range, :func:`wrap_deg`); each curve's legend names whose it is ("ours, seed k", "paper");
* :func:`trend_figure` -- experiment 2's |y|max per network, ours beside the paper's Table III;
* :func:`experiment_figure` -- mission panel, planar grid and states (or controls) side by side.
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure, SubFigure
from matplotlib.patches import Polygon

from nnsample.common.units import to_kmh
from nnsample.plotting.core import (
    AUX_COLOR,
    EV_CMAP,
    OBST_CMAP,
    OURS_STYLE,
    PAPER_STYLE,
    draw_chassis,
    draw_road,
    draw_static_points,
    extent,
    label_outer_xy,
    metre_ticks,
    mission_panel,
    moving_obstacles,
    obstacle_box,
    plt_figure,
    scenario_xy,
)
from nnsample.world.mission import Scenario


def _waypoint_marks(ax: Axes, scenario: Scenario, ms: float = 4, mew: float = 1.0,
                    auxiliary: bool = True) -> None:
    """The waypoints as crosses: red, auxiliary setpoints in :data:`AUX_COLOR` (left out with
    ``auxiliary=False``: the paper never gives its own)."""
    aux = set(scenario.mission.auxiliary)
    for i, wp in enumerate(scenario.mission.waypoints):
        if i in aux and not auxiliary:
            continue
        ax.plot(wp[0], wp[1], "x", color=AUX_COLOR if i in aux else "red", ms=ms, mew=mew)


def _seed_panel(ax: Axes, df: pd.DataFrame, scenario: Scenario, every_s: float = 0.5,
                ts: float = 0.1) -> None:
    draw_road(ax, scenario)
    draw_static_points(ax, scenario)
    t = df["t"].to_numpy()
    stride = max(int(round(every_s / ts)), 1)
    idx = np.arange(0, len(df), stride)
    if idx[-1] != len(df) - 1:
        idx = np.append(idx, len(df) - 1)
    t_end = max(float(t[-1]), 1e-9)
    ev, ob = matplotlib.colormaps[EV_CMAP], matplotlib.colormaps[OBST_CMAP]
    groups = moving_obstacles(scenario)
    for i in idx:
        shade = 0.3 + 0.7 * float(t[i]) / t_end
        row = df.iloc[i]
        draw_chassis(ax, (row["x"], row["y"], row["phi"]), scenario, ev(shade))
        for g in groups:
            ax.add_patch(Polygon(obstacle_box(g, float(t[i])), closed=True, fc="none",
                                 ec=ob(shade), lw=0.6))
    ax.plot(df["x"], df["y"], color="navy", lw=0.7)
    _waypoint_marks(ax, scenario)


def _fit_aspect(lim: tuple[float, float, float, float], aspect: float
                ) -> tuple[float, float, float, float]:
    """``lim`` (x0, x1, y0, y1) widened about its centre to height / width = ``aspect``."""
    x0, x1, y0, y1 = lim
    w, h = x1 - x0, y1 - y0
    if h < aspect * w:
        c, h = 0.5 * (y0 + y1), aspect * w
        y0, y1 = c - 0.5 * h, c + 0.5 * h
    else:
        c, w = 0.5 * (x0 + x1), h / aspect
        x0, x1 = c - 0.5 * w, c + 0.5 * w
    return x0, x1, y0, y1


def planar_grid(trajectories_df: pd.DataFrame, scenario: Scenario, ncols: int = 5,
                every_s: float = 0.5, fig: Figure | SubFigure | None = None,
                summary_df: pd.DataFrame | None = None, panel_width: float | None = None,
                limits: str = "shared", aspect: str = "equal", title: str = "",
                marks: dict[int, str] | None = None) -> Figure | SubFigure:
    """One panel per seed (the paper's "planar grid"): chassis every ``every_s`` seconds, darker
    later; moving obstacles in red at the same instants.  ``limits="shared"``: every panel has
    the same limits (the scenario and all seeds); ``"own"``: each panel fits its own seed's
    trajectory and the mission (widened to one common height/width ratio), for seeds of very
    different extents (experiment 1).  ``aspect="equal"`` draws metres alike on both axes;
    ``"stretched"`` (shared limits only) fits y to the seeds' lateral extent plus the chassis, so
    that deviations of a few decimetres on a 50 m straight show (experiment 2; the chassis is
    then drawn stretched, y = 0 dotted).  x [m] / y [m] on the outer panels; ``title`` above the
    grid.  With ``summary_df``, each title marks a seed that failed or collided; ``marks``
    (seed -> words, e.g. its manoeuvre) are added to the seeds' titles, in green for a 3-point
    turn."""
    if limits not in ("shared", "own"):
        raise ValueError(f"limits must be 'shared' or 'own', got {limits!r}")
    if aspect not in ("equal", "stretched") or (aspect == "stretched" and limits != "shared"):
        raise ValueError("aspect must be 'equal' or (with shared limits) 'stretched', got "
                         f"{aspect!r}")
    seeds = sorted(trajectories_df["seed"].unique())
    ncols = max(1, min(ncols, len(seeds)))
    nrows = math.ceil(len(seeds) / ncols)
    frames = [trajectories_df[["x", "y"]].to_numpy()] + scenario_xy(scenario)
    shared = extent(frames, pad=2.5)
    ratio = (shared[3] - shared[2]) / (shared[1] - shared[0])  # panel height / width
    if aspect == "stretched":
        chassis = np.asarray(scenario.vehicle.chassis)
        half = (float(np.abs(trajectories_df["y"].to_numpy()).max())
                + float(np.abs(chassis[:, 1]).max()) + 0.3)
        shared = (shared[0], shared[1], -half, half)
        ratio = 0.22
    if limits == "shared":
        lims = {s: shared for s in seeds}
    else:
        m = scenario.mission
        own = {s: extent([trajectories_df.loc[trajectories_df["seed"] == s, ["x", "y"]]
                          .to_numpy(), m.start[None, :2], m.waypoints[:, :2]], pad=2.5)
               for s in seeds}
        ratio = float(np.median([(e[3] - e[2]) / (e[1] - e[0]) for e in own.values()]))
        lims = {s: _fit_aspect(e, ratio) for s, e in own.items()}
    if fig is None:
        w = panel_width or (2.3 if ncols >= 4 else 11.0 / ncols)
        fig = Figure(figsize=(w * ncols + 0.3, max(w * ratio, 0.5) * nrows + 0.45 * nrows + 0.3
                              + (0.25 if title else 0.0)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=limits == "shared",
                                      sharey=limits == "shared", squeeze=False)).ravel()
    status = {}
    if summary_df is not None:
        for r in summary_df.itertuples(index=False):
            bad = []
            if not bool(r.success):
                bad.append("not solved")
            if int(r.collisions) > 0:
                bad.append(f"{int(r.collisions)} collisions")
            status[int(r.seed)] = ", ".join(bad)
    marks = marks or {}
    for ax, s in zip(axes, seeds, strict=False):
        _seed_panel(ax, trajectories_df[trajectories_df["seed"] == s], scenario, every_s)
        x0, x1, y0, y1 = lims[s]
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        if aspect == "equal":
            ax.set_aspect("equal")
            metre_ticks(ax)
        else:
            ax.axhline(0.0, color="0.5", lw=0.5, ls=":", zorder=0)
        note = status.get(int(s), "")
        mark = marks.get(int(s), "")
        ax.set_title(f"seed {s}" + (f": {mark}" if mark else "") + (f" ({note})" if note else ""),
                     fontsize=7, color="red" if note else
                     ("darkgreen" if mark.startswith("3-point") else "black"),
                     fontweight="bold" if mark.startswith("3-point") else "normal")
        ax.tick_params(labelsize=6)
    label_outer_xy(axes, len(seeds), ncols)
    for ax in axes[len(seeds):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def overlay(trajectories_df: pd.DataFrame, paper_df: pd.DataFrame | None = None,
            scenario: Scenario | None = None, title: str = "",
            xlim: tuple[float, float] | None = None,
            ylim: tuple[float, float] | None = None) -> Figure:
    """All seeds' planar trajectories on one axes (one colour per seed); with ``paper_df``
    (columns ``seed, x_m, y_m``) the paper's trajectories beside ours, on a second axes, with
    the mission's own waypoints only (our auxiliary setpoints are ours: the paper never gives
    its own).  ``title`` names the experiment and network; ``xlim``/``ylim`` e.g. the paper's."""
    ncol = 1 if paper_df is None else 2
    fig = Figure(figsize=(5.5 * ncol, 3.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, ncol, sharex=True, sharey=True, squeeze=False)).ravel()
    cmap = matplotlib.colormaps["rainbow"]

    def draw(ax: Axes, df: pd.DataFrame, xc: str, yc: str, name: str, aux: bool) -> None:
        seeds = sorted(df["seed"].unique())
        for k, s in enumerate(seeds):
            d = df[df["seed"] == s]
            ax.plot(d[xc], d[yc], color=cmap(k / max(len(seeds) - 1, 1)), lw=1.0,
                    label=f"seed {s}")
        if scenario is not None:
            draw_road(ax, scenario)
            draw_static_points(ax, scenario)
            _waypoint_marks(ax, scenario, ms=5, auxiliary=aux)
        ax.set_title(f"{name}, {len(seeds)} seeds", fontsize=9)
        ax.set_xlabel("x [m]")
        ax.grid(alpha=0.3)

    draw(axes[0], trajectories_df, "x", "y", f"ours: {title}".strip(": "), True)
    axes[0].set_ylabel("y [m]")
    if paper_df is not None:
        draw(axes[1], paper_df, "x_m", "y_m", f"paper: {title}".strip(": "), False)
    if xlim is not None:
        axes[0].set_xlim(*xlim)
    if ylim is not None:
        axes[0].set_ylim(*ylim)
    axes[0].legend(fontsize=5, ncol=2, loc="best")
    if scenario is not None and scenario.mission.auxiliary:
        axes[0].plot([], [], "x", color=AUX_COLOR, label="our auxiliary setpoint")
        axes[0].legend(fontsize=5, ncol=2, loc="best")
    return fig


def _one_seed(steps_df: pd.DataFrame, seed: int | None = None) -> tuple[pd.DataFrame, int | None]:
    """The records of ``seed`` (the lowest seed if None) and that seed (None without a column)."""
    if "seed" not in steps_df:
        return steps_df, seed
    k = int(steps_df["seed"].min()) if seed is None else int(seed)
    df = steps_df[steps_df["seed"] == k]
    if df.empty:
        raise ValueError(f"no records of seed {k}")
    return df, k


def unwrap_deg(phi_deg: Any) -> np.ndarray:
    """A heading in degrees made continuous: jumps of more than 180 deg between samples undone
    (``np.unwrap`` with a period of 360)."""
    a = np.asarray(phi_deg, dtype=float)
    return np.unwrap(a, period=360.0) if len(a) else a


def wrap_deg(phi_deg: Any, low: float = -90.0) -> np.ndarray:
    """A heading in degrees wrapped to ``[low, low + 360)``: the same heading reads the same."""
    return (np.asarray(phi_deg, dtype=float) - low) % 360.0 + low


def _broken(t: Any, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` with a NaN between samples that jump by more than 180 (a wrapped heading
    crossing its cut), so the line breaks instead of crossing the panel."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    cut = np.flatnonzero(np.abs(np.diff(y)) > 180.0) + 1
    return np.insert(t, cut, np.nan), np.insert(y, cut, np.nan)


def states_panel(steps_df: pd.DataFrame, paper_states_df: pd.DataFrame | None = None,
                 fig: Figure | SubFigure | None = None, seed: int | None = None,
                 phi_wrap: float | None = None, ours_label: str | None = None,
                 paper_label: str = "paper, seed 0", no_paper_note: str = "",
                 title: str = "") -> Figure | SubFigure:
    """x [m], y [m], phi [deg], v [km/h] against t of one seed (``seed``, the lowest if None),
    with the paper's curve (columns ``t_s, x_m, y_m, phi_deg, v_kmh``) dashed.  Headings: both
    unwrapped (:func:`unwrap_deg`; the paper's CSV wraps its phi to [0, 360) deg), or with
    ``phi_wrap`` both wrapped to ``[phi_wrap, phi_wrap + 360)`` (:func:`wrap_deg`), so that the
    same heading reads the same on both curves.  The legend names each curve ("ours, seed k" or
    ``ours_label``; ``paper_label``); without the paper's curve, ``no_paper_note`` says why."""
    df, k = _one_seed(steps_df, seed)
    fig = fig or Figure(figsize=(4.0, 5.0), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    ours_style = {**OURS_STYLE, "label": ours_label or ("ours" if k is None else f"ours, seed {k}")}
    phi = np.degrees(df["phi"].to_numpy(float))
    ours = [df["x"], df["y"], unwrap_deg(phi) if phi_wrap is None else wrap_deg(phi, phi_wrap),
            to_kmh(df["v"])]
    cols = ["x_m", "y_m", "phi_deg", "v_kmh"]
    phi_label = ("φ [deg]" if phi_wrap is None
                 else f"φ [deg] in [{phi_wrap:g}°, {phi_wrap + 360:g}°)")
    for ax, y, col, lab in zip(axes, ours, cols, ["x [m]", "y [m]", phi_label, "v [km/h]"],
                               strict=True):
        if col == "phi_deg" and phi_wrap is not None:
            ax.plot(*_broken(df["t"], y), **ours_style)
        else:
            ax.plot(df["t"], y, **ours_style)
        if paper_states_df is not None:
            py = paper_states_df[col].to_numpy(float)
            pt = paper_states_df["t_s"]
            if col == "phi_deg" and phi_wrap is not None:
                ax.plot(*_broken(pt, wrap_deg(py, phi_wrap)), **{**PAPER_STYLE, "label": paper_label})
            else:
                ax.plot(pt, unwrap_deg(py) if col == "phi_deg" else py,
                        **{**PAPER_STYLE, "label": paper_label})
        ax.axhline(0.0, color="0.6", lw=0.5, ls=":")
        ax.set_ylabel(lab, fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("t [s]")
    if paper_states_df is None and no_paper_note:
        axes[0].plot([], [], " ", label=no_paper_note)
    axes[0].legend(fontsize=6)
    if title:
        fig.suptitle(title, fontsize=8)
    return fig


def controls_panel(steps_df: pd.DataFrame | None, paper_controls_df: pd.DataFrame | None = None,
                   fig: Figure | SubFigure | None = None, seed: int | None = None,
                   paper_label: str = "paper, seed 0", title: str = "") -> Figure | SubFigure:
    """a[0] (steering) and a[1] (acceleration), both normalised to [-1, 1], against t of one seed
    (``seed``, the lowest if None; ``steps_df=None`` draws the paper's alone), with the paper's
    curve (``t_s, a0, a1``) dashed; the legend names each curve ("ours, seed k",
    ``paper_label``), ``title`` above."""
    fig = fig or Figure(figsize=(4.0, 3.0), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    df, k = (None, None) if steps_df is None else _one_seed(steps_df.dropna(subset=["a0", "a1"]),
                                                             seed)
    labels = {"a0": "a[0], steering [-]", "a1": "a[1], accel. [-]"}
    for ax, col in zip(axes, ["a0", "a1"], strict=True):
        if df is not None:
            ax.step(df["t"], df[col], where="post",
                    **{**OURS_STYLE, "label": "ours" if k is None else f"ours, seed {k}"})
        if paper_controls_df is not None:
            ax.step(paper_controls_df["t_s"], paper_controls_df[col], where="post",
                    **{**PAPER_STYLE, "label": paper_label})
        ax.set_ylim(-1.1, 1.1)
        ax.set_ylabel(labels[col], fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("t [s]")
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def experiment_figure(trajectories_df: pd.DataFrame, scenario: Scenario, side: str = "states",
                      paper_side_df: pd.DataFrame | None = None, ncols: int = 5,
                      summary_df: pd.DataFrame | None = None, grid_limits: str = "shared",
                      side_seed: int | None = None, title: str = "",
                      grid_marks: dict[int, str] | None = None, side_title: str = "",
                      **side_kw: Any) -> Figure:
    """The paper's layout: mission panel | planar grid of all seeds | states (or controls) of
    one seed (``side_seed``, the lowest if None) with the paper's curve of its top-left seed.
    ``grid_limits``/``grid_marks``: see :func:`planar_grid` (``limits``, ``marks``); ``title``
    above the whole figure, ``side_title`` above the right panel; ``side_kw`` go to
    :func:`states_panel` (e.g. ``phi_wrap``, ``paper_label``, ``no_paper_note``)."""
    if side not in ("states", "controls"):
        raise ValueError(f"side must be 'states' or 'controls', got {side!r}")
    seeds = sorted(trajectories_df["seed"].unique())
    ncols = max(1, min(ncols, len(seeds)))
    fig = Figure(figsize=(3.0 + 2.0 * ncols + 3.4, 4.6 + (0.3 if title else 0.0)),
                 layout="constrained")
    left, centre, right = fig.subfigures(1, 3, width_ratios=[3.0, 2.0 * ncols, 3.4])
    mission_panel(left.subplots(), scenario)
    planar_grid(trajectories_df, scenario, ncols=ncols, fig=centre, summary_df=summary_df,
                limits=grid_limits, marks=grid_marks)
    if side == "states":
        states_panel(trajectories_df, paper_side_df, fig=right, seed=side_seed, title=side_title,
                     **side_kw)
    else:
        controls_panel(trajectories_df, paper_side_df, fig=right, seed=side_seed,
                       title=side_title, **side_kw)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def trend_figure(rows: pd.DataFrame, quantity: str = "|y|max [m]", title: str = "") -> Figure:
    """One quantity per row of a table (``rows``: columns ``label``, ``ours``, ``paper``, and
    optionally ``ours_lo``/``ours_hi`` for a per-seed range), ours (blue diamonds) beside the
    paper's (black circles) on one y scale, a row per x position in the table's order."""
    fig, ax = plt_figure(figsize=(5.6, 3.2))
    x = np.arange(len(rows), dtype=float)
    if {"ours_lo", "ours_hi"} <= set(rows.columns):
        ax.vlines(x - 0.08, rows["ours_lo"], rows["ours_hi"], color="tab:blue", lw=3, alpha=0.35,
                  label="ours, range over the seeds' own max")
    ax.plot(x - 0.08, rows["ours"], "D", color="tab:blue", mec="white", ms=7,
            label="ours, max over all seeds")
    ax.plot(x + 0.08, rows["paper"], "o", color="black", ms=6, label="paper (Table III)")
    for xx, o, p in zip(x, rows["ours"], rows["paper"], strict=True):
        ax.annotate(f"{o:.2f}", (xx - 0.08, o), xytext=(-6, 0), textcoords="offset points",
                    ha="right", va="center", fontsize=7, color="tab:blue")
        ax.annotate(f"{p:.2f}", (xx + 0.08, p), xytext=(6, 0), textcoords="offset points",
                    ha="left", va="center", fontsize=7)
    ax.set_xticks(x, list(rows["label"]), fontsize=8)
    ax.set_xlim(-0.5, len(rows) - 0.5)
    top = float(np.nanmax(np.r_[rows["ours"], rows["paper"],
                                rows["ours_hi"] if "ours_hi" in rows else []]))
    ax.set_ylim(0.0, 1.15 * top)
    ax.set_ylabel(quantity)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    if title:
        ax.set_title(title, fontsize=9)
    return fig
