"""Ours beside the paper's numbers: the table of every number it prints (:func:`compare`,
:data:`nnsample.studies.paper.PAPER`; notebooks 05-09 and 11 through
:func:`nnsample.notebook.compare_run`) and the many-seed statistics (notebook 17:
:func:`seed_statistics_figure` per-seed values and the bootstrap interval of each 10-seed
statistic beside the paper's, :func:`rates_figure` seed counts with Wilson intervals).
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Iterable
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nnsample.plotting.core import (
    PAPER_STYLE,
    plt_figure,
)
from nnsample.studies.paper import MACHINE as PAPER_MACHINE

COUNT_KEYS = ("solved", "three_point_turns")


def compare(ours: dict[str, Any], paper: dict[str, float], ours_machine: str = "ours",
            keys: Iterable[str] | None = None, paper_seeds: int = 10) -> pd.DataFrame:
    """One row per number the paper prints: paper, ours, ours - paper; tau as a ratio ours/paper
    (both machines named); seed counts as fractions of the seeds run (``ours["seeds"]``)."""
    rows = []
    for k in keys or paper:
        if k not in paper:
            continue
        p, o = paper[k], ours.get(k, math.nan)
        o = float(o) if o is not None else math.nan
        if k in COUNT_KEYS:
            p, o = p / paper_seeds, o / max(int(ours.get("seeds", paper_seeds)), 1)
            rows.append(dict(quantity=f"{k} (fraction of seeds)", paper=p, ours=o,
                             difference=o - p, compared_as="ours - paper"))
        elif k.startswith("tau"):
            rows.append(dict(quantity=k, paper=p, ours=o, difference=o / p,
                             compared_as=f"ratio ours/paper ({ours_machine} / {PAPER_MACHINE})"))
        else:
            rows.append(dict(quantity=k, paper=p, ours=o, difference=o - p,
                             compared_as="ours - paper"))
    return pd.DataFrame(rows)


_QUANTITY_LABELS = {"v_min_kmh": "v_min [km/h]", "v_mean_kmh": "v_mean [km/h]",
                    "v_max_kmh": "v_max [km/h]", "P_min_m": "P_min [m]", "P_mean_m": "P_mean [m]",
                    "P_max_m": "P_max [m]", "y_abs_max_m": "|y|max [m]",
                    "tau_a_mean_s": "mean tau_a [s]", "seed0_time_s": "time to goal [s]",
                    "a1_saturated_share": "share |a[1]| >= 0.99",
                    "a0_saturated_share": "share |a[0]| >= 0.99"}


def seed_statistics_figure(rows: pd.DataFrame, per_seed: pd.DataFrame, columns: dict[str, str],
                           title: str = "", ncols: int = 3) -> Figure:
    """One panel per printed quantity of one scenario (``rows``: its rows of
    :func:`nnsample.studies.statistics.table` without the seed counts): the per-seed values of the
    column it reduces (``columns[quantity]`` of ``per_seed``; grey dots, jittered by a fixed
    seed), the 95 % interval of the paper's statistic over its seeds drawn from ours (blue bar)
    with our all-seed value (blue diamond) and the paper's value (black dashed line)."""
    n = len(rows)
    nrows = max(math.ceil(n / ncols), 1)
    fig = Figure(figsize=(3.3 * ncols, 1.55 * nrows + 0.5), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    jitter = np.random.default_rng(0).uniform(-0.18, 0.18, len(per_seed))
    for ax, r in zip(axes, rows.itertuples(), strict=False):
        x = per_seed[columns[r.quantity]].to_numpy(float)
        ax.scatter(x, 1.0 + jitter, s=7, color="0.45", alpha=0.6, lw=0, label="per seed")
        one = int(r.paper_seeds) == 1
        ax.plot([r.boot_lo, r.boot_hi], [0.0, 0.0], color="tab:blue", lw=4, solid_capstyle="butt",
                label="one seed, 95 %" if one else f"{int(r.paper_seeds)}-seed statistic, 95 %")
        ax.plot([r.ours], [0.0], "D", color="tab:blue", mec="white", ms=5,
                label=f"ours, {'seed 0' if r.quantity.startswith('seed0') else f'{int(r.n_seeds)} seeds'}")
        ax.axvline(r.paper, **{**PAPER_STYLE, "label": "paper"})
        ax.set_yticks([0.0, 1.0], ["1 seed" if one else f"{int(r.paper_seeds)} seeds", "per seed"],
                      fontsize=7)
        ax.set_ylim(-0.6, 1.5)
        lo = np.nanmin(np.r_[x, r.boot_lo, r.paper])
        hi = np.nanmax(np.r_[x, r.boot_hi, r.paper])
        pad = 0.06 * (hi - lo) if hi > lo else 1.0
        ax.set_xlim(lo - pad, hi + pad)
        ax.tick_params(axis="x", labelsize=7)
        verdict = {"yes": "paper inside", "no": "paper outside"}.get(r.inside, r.inside)
        ax.set_title(f"{_QUANTITY_LABELS.get(r.quantity, r.quantity)}: {verdict}", fontsize=8)
    for ax in axes[n:]:
        ax.set_axis_off()
    legend: dict[str, Any] = {}
    for ax in axes[:n]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(lab, h)
    if legend:
        fig.legend(list(legend.values()), list(legend), fontsize=7, loc="outside lower center",
                   ncol=min(len(legend), 6), frameon=False)
    if title:
        fig.suptitle(textwrap.fill(title, 130), fontsize=9)
    return fig


def rates_figure(rates: pd.DataFrame, title: str = "") -> Figure:
    """Success rates (``rates``: the seed-count rows of :func:`nnsample.studies.statistics.table`): ours
    over all seeds and the paper's over its 10, each with its Wilson 95 % interval; ``title``
    above (e.g. which planner default made our runs)."""
    fig, ax = plt_figure(figsize=(6.5, 0.42 * max(len(rates), 1) + 1.0))
    y = np.arange(len(rates))[::-1].astype(float)
    for yy, r in zip(y, rates.itertuples(), strict=True):
        ax.plot([r.wilson_lo, r.wilson_hi], [yy + 0.12] * 2, color="tab:blue", lw=3,
                solid_capstyle="butt", label=f"ours, {int(r.n_seeds)} seeds" if yy == y[0] else None)
        ax.plot([r.rate], [yy + 0.12], "D", color="tab:blue", mec="white", ms=5)
        ax.plot([r.paper_wilson_lo, r.paper_wilson_hi], [yy - 0.12] * 2, color="0.5", lw=3,
                solid_capstyle="butt",
                label=f"paper, {int(r.paper_seeds)} seeds" if yy == y[0] else None)
        ax.plot([r.paper_rate], [yy - 0.12], "o", color="black", ms=4)
    ax.set_yticks(y, [f"{r.scenario}: {r.quantity.replace('_', ' ')}" for r in rates.itertuples()],
                  fontsize=7)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.6, len(rates) - 0.4)
    ax.set_xlabel("share of seeds (Wilson 95 % interval)")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    if title:  # wrapped: a title naming several folders and commits must not run off the figure
        ax.set_title(textwrap.fill(title, 95), fontsize=8)
    return fig
