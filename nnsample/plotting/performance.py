"""The performance figures (notebook 12): our mean tau_a per experiment beside the paper's
(:func:`tau_comparison`) and tau_a against each knob of ``bench scaling`` (:func:`scaling_figure`).
"""

from __future__ import annotations

import textwrap

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from nnsample.experiments.bench import NETS
from nnsample.plotting.core import (
    plt_figure,
)
from nnsample.studies.paper import MACHINE as PAPER_MACHINE


def tau_comparison(tau: pd.DataFrame) -> Figure:
    """Our mean tau_a per experiment beside the paper's (linear axis, each bar labelled with its
    value in seconds), both machines named; the real-time line at T_s = 0.1 s."""
    fig, ax = plt_figure(figsize=(8.0, 3.4))
    x = np.arange(len(tau))
    ours = tau["ours_machine"].iloc[0] if len(tau) else "ours"
    bars = [ax.bar(x - 0.2, tau["paper_tau_a_s"], 0.4, label=f"paper ({PAPER_MACHINE})",
                   color="0.6"),
            ax.bar(x + 0.2, tau["ours_tau_a_s"], 0.4, label=f"ours ({ours}, CPU)",
                   color="tab:blue")]
    for b in bars:
        for t in ax.bar_label(b, fmt="%.3f", fontsize=6, padding=1.5):
            t.set_bbox(dict(fc="white", ec="none", pad=0.6, alpha=0.85))
    ax.axhline(0.1, color="k", lw=0.8, ls="--", label="T_s = 0.1 s (real time)", zorder=0.5)
    ax.set_xticks(x, tau["experiment"], rotation=30, ha="right", fontsize=8)
    top = max(float(np.nanmax(tau[["paper_tau_a_s", "ours_tau_a_s"]].to_numpy(float)))
              if len(tau) else 0.1, 0.1)
    ax.set_ylim(0.0, 1.12 * top)
    ax.yaxis.set_major_locator(MaxNLocator(nbins="auto", steps=[1, 2, 5, 10]))
    ax.grid(axis="y", alpha=0.3)
    ax.set_ylabel("mean tau_a [s]")
    ax.legend(fontsize=7, loc="upper left")
    return fig


def scaling_figure(scaling: pd.DataFrame, title: str | None = None) -> Figure:
    """tau_a against each knob of ``bench scaling`` (n, H, obstacle points, network): one line
    per commit (sweeps of different commits are different code, never joined), the commits and
    devices named in the legend and the title."""
    knobs = [k for k in ("n", "horizon", "obstacles", "nn") if k in set(scaling["knob"])]
    width = max(3.3 * len(knobs), 5.5)
    fig, axes = plt_figure(figsize=(width, 3.6), ncols=len(knobs))
    axes = np.atleast_1d(axes)
    labels = {"n": "candidates n", "horizon": "horizon H [steps]", "obstacles": "obstacle points",
              "nn": "network"}
    commits = list(dict.fromkeys(scaling["commit"].astype(str))) if "commit" in scaling else [""]
    colours = dict(zip(commits, ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple",
                                 "tab:brown"] * 4, strict=False))
    for ax, knob in zip(axes, knobs, strict=False):
        s = scaling[scaling["knob"] == knob]
        for c in commits:
            sc = s[s["commit"].astype(str) == c] if "commit" in s else s
            if not len(sc):
                continue
            if knob != "nn":
                sc = sc.assign(_v=sc["value"].astype(float)).sort_values("_v")
            xs = (sc["value"].astype(str).map(
                lambda v: "NN-[" + ",".join(map(str, NETS[v])) + "]" if v in NETS else v)
                if knob == "nn" else sc["value"].astype(float))
            dev = sc["device"].iloc[0] if "device" in sc else ""
            ax.plot(xs, sc["tau_a_mean_s"], "o-", color=colours.get(c, "tab:blue"),
                    label=f"{c} ({dev})" if c else None)
        ax.set_xlabel(labels[knob])
        ax.set_ylabel("mean tau_a [s]")
        ax.grid(alpha=0.3)
        vals = s["value"].astype(float) if knob != "nn" else None
        if knob in ("n", "obstacles") and vals is not None and (vals > 0).all():
            ax.set_xscale("log")
            ticks = sorted(set(vals))
            ax.set_xticks(ticks, [f"{v:g}" for v in ticks], rotation=45, ha="right", fontsize=7)
            ax.minorticks_off()
        elif knob == "nn":
            ax.tick_params(axis="x", labelrotation=30, labelsize=7)
    if commits != [""]:
        axes[0].legend(fontsize=6, title="commit (device)", title_fontsize=6, loc="upper left")
    fig.suptitle(textwrap.fill(title or "bench scaling: mean tau_a over the first closed-loop "
                               "steps of experiment 2, one knob at a time (Taichi CPU)",
                               int(width * 13)), fontsize=9)
    return fig
