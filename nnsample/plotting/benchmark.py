"""The CommonRoad benchmark (notebook 19): each planner's outcome classes over the scenes
(:func:`outcomes_figure`), the SM1 cost of its solved runs (:func:`costs_figure`) and its least
clearance to the obstacles (:func:`clearance_figure`)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from nnsample.plotting.core import plt_figure
from nnsample.studies.commonroad_benchmark import stored

#: a colour per outcome class (nnsample.studies.commonroad_benchmark.OUTCOMES)
OUTCOME_COLORS = {"solved": "tab:green", "infeasible": "khaki", "goal not reached": "tab:orange",
                  "off the road": "tab:purple", "collision": "tab:red", "crashed": "black",
                  "not set up": "0.6"}
VARIANT_COLORS = {"nn": "tab:blue", "nn-margin-0.3": "tab:cyan", "reactive": "tab:brown"}


def _color(label: str, i: int) -> str:
    return VARIANT_COLORS.get(label, f"C{i}")


def outcomes_figure(table: pd.DataFrame, title: str) -> Figure:
    """Runs per planner variant (rows of ``table``, from ``outcomes``) split by outcome class,
    as horizontal stacked bars."""
    fig, ax = plt_figure(figsize=(7.0, 0.7 * len(table) + 1.4))
    left = np.zeros(len(table))
    y = np.arange(len(table))
    for cls in table.columns:
        n = table[cls].to_numpy(float)
        ax.barh(y, n, left=left, color=OUTCOME_COLORS.get(cls, "0.8"), edgecolor="white",
                label=cls, height=0.6)
        for yi, (l0, ni) in enumerate(zip(left, n, strict=True)):
            if ni > 0:
                ax.text(l0 + ni / 2, yi, f"{int(ni)}", ha="center", va="center", fontsize=7)
        left += n
    ax.set_yticks(y, list(table.index))
    ax.invert_yaxis()
    ax.set_xlabel("runs (scenes x seeds)")
    ax.legend(fontsize=7, ncols=3, loc="upper center", bbox_to_anchor=(0.5, -0.35), frameon=False)
    ax.set_title(title, fontsize=8)
    return fig


def costs_figure(results: pd.DataFrame, title: str, cost: str = "cost_SM1") -> Figure:
    """The cost (``cost``, CommonRoad's cost function evaluator) of each variant's solved runs,
    one dot per run over a box of their quartiles."""
    solved = results[results["solved"].astype(bool)]
    labels = list(dict.fromkeys(results["variant"]))
    fig, ax = plt_figure(figsize=(6.0, 3.0))
    for i, label in enumerate(labels):
        c = solved.loc[solved["variant"] == label, cost].dropna().to_numpy(float)
        if len(c):
            ax.boxplot([c], positions=[i], widths=0.5, showfliers=False)
            jitter = (np.arange(len(c)) % 7 - 3) * 0.04
            ax.scatter(i + jitter, c, s=8, color=_color(label, i), zorder=3)
        ax.text(i, 1.02, f"{len(c)} solved", transform=ax.get_xaxis_transform(), ha="center",
                fontsize=7)
    ax.set_xticks(range(len(labels)), labels)
    ax.set_ylabel(f"{cost.removeprefix('cost_')} cost of the solved runs [-]")
    ax.set_title(title, fontsize=8, pad=14)
    return fig


def clearance_figure(results: pd.DataFrame, title: str, margin_m: float = 0.3) -> Figure:
    """The share of each variant's runs whose least clearance to an obstacle's shape (the
    drivability checker's) is at most d, against d; the margin variant's margin dotted."""
    ran = stored(results)
    fig, ax = plt_figure(figsize=(6.0, 3.0))
    for i, (label, g) in enumerate(ran.groupby("variant", sort=False)):
        d = np.sort(g["min_clearance_m"].to_numpy(float))
        d = d[np.isfinite(d)]
        if len(d):
            ax.step(np.r_[0.0, d], np.r_[0.0, np.arange(1, len(d) + 1) / len(d)], where="post",
                    color=_color(label, i), label=f"{label} ({len(d)} runs)")
    ax.axvline(margin_m, color="0.3", ls=":", lw=1.0, label=f"margin {margin_m:g} m")
    ax.set_xlim(0.0, 3.0)
    ax.set_ylim(0.0, 1.0)
    ax.set_xlabel("least clearance to an obstacle's shape over the run, d [m]")
    ax.set_ylabel("share of runs with clearance <= d")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(title, fontsize=8)
    return fig
