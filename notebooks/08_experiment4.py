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
# # Experiment 4: tracking four waypoints around a square
#
# Start $[0, 0, 0, 0]$; waypoints (10, 0, π/2), (10, 10, π), (0, 10, −π/2), (0, 0, 0), tracked in
# order, no obstacles, NN-[5,2,2]. The paper: all 4 reached in 10/10 seeds,
# $\bar\tau_a = 0.035$ s, v −37.1/1.2/35.0 km/h, P 74/90/110 m.
#
# Choices where the paper is silent (`nnsample.scenarios.exp4`): the waypoint speeds are 0; a run
# ends unsolved after 120 s; the next waypoint becomes active as soon as the current one is
# reached within tolerance.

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
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import display

import nnsample as ns
from nnsample import metrics, plotting, runner, scenarios

NOTEBOOK = "08_experiment4"  # quick-mode runs go to OUT/runs/<notebook>: no clash between notebooks


def find_repo() -> Path:
    if os.environ.get("NNSAMPLE_REPO"):
        return Path(os.environ["NNSAMPLE_REPO"])
    for p in [Path.cwd(), *Path.cwd().parents]:
        if (p / "pyproject.toml").exists():
            return p
    raise FileNotFoundError("no pyproject.toml above the working directory: set NNSAMPLE_REPO")


REPO = find_repo()
BASE = Path(OUT or tempfile.mkdtemp(prefix="nnsample-")) if QUICK else REPO
FIG_DIR, TAB_DIR = BASE / "figures", BASE / "data"
PAPER_DATA = scenarios.DATA_PAPER
info = ns.init(arch="cpu")


def results(name: str, seeds: int = 2, config: ns.PlannerConfig | None = None):
    """(summary, trajectories, run.json) of scenario ``name``: committed (full) or fresh (quick)."""
    if QUICK:
        d = runner.run_experiment(name, seeds=seeds, quick=True, config=config,
                                  out=BASE / "runs" / NOTEBOOK, progress=False, force=True)
    else:
        d = REPO / "data" / name
        if not (d / "summary.csv").exists():
            print(f"{d} holds no committed results: running 10 seeds at the paper's settings now")
            d = runner.run_experiment(name, seeds=10)
    return runner.load(d)


def machine(meta: dict) -> str:
    b = meta.get("backend") or {}
    return f"{b.get('arch', '?')}: {b.get('device') or meta['machine']['node']}"


def problems(summary: pd.DataFrame) -> str:
    """Seeds that did not solve the mission or collided, in words (computed)."""
    bad = summary[(~summary["success"].astype(bool)) | (summary["collisions"] > 0)]
    if bad.empty:
        return f"all {len(summary)} seeds solved the mission without collision"
    return "NOT all seeds succeeded:\n" + bad[["seed", "success", "collisions", "reason"]].to_string(
        index=False)


print(f"QUICK={QUICK}  repo={REPO}  outputs under {BASE}  backend={info.arch} ({info.device})")


# %%
NAME = "exp4"
scenario = scenarios.get(NAME)
summary, traj, meta = results(NAME, seeds=1)  # quick: one seed (a seed takes ~10-20 s here)
print(problems(summary))
display(summary[["seed", "success", "waypoints_reached", "sim_time_s", "reversals",
                 "path_len_m", "collisions", "tau_a_mean_s"]])

# %%
fig = plotting.experiment_figure(traj, scenario, side="states", summary_df=summary)
plotting.savefig(fig, "exp4", FIG_DIR)
display(fig)

# %%
agg = metrics.aggregate(summary, traj)
table = plotting.compare(agg, plotting.PAPER[NAME], machine(meta))
TAB_DIR.mkdir(parents=True, exist_ok=True)
table.to_csv(TAB_DIR / "exp4_vs_paper.csv", index=False)
print("waypoints reached per seed:", summary.set_index("seed")["waypoints_reached"].to_dict(),
      "of", len(scenario.mission.waypoints))
display(table)

# %%
if QUICK:
    assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
    assert (summary["waypoints_reached"] == 4).all()
    assert (summary["reversals"] > 0).all()  # forward and reverse driving, as in the paper
