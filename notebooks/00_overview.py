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
# # The method on one page
#
# Plessen's planner parameterises the controller C of the closed loop below by a small neural
# network $a = \mathcal{X}(s, \theta)$ (NN-[5,2,2]: 18 parameters, tanh) and, at **every** control
# step ($T_s = 0.1$ s), samples its parameters online:
#
# 1. perceive the state $z_t = [x, y, \varphi, v]$ and the obstacle points (4-D: position,
#    heading, speed; extrapolated at constant velocity over the horizon);
# 2. TSHC: $N_\text{restarts} = 15$ batches of $n = 20480$ candidates
#    $\theta + \sigma\,\varepsilon$ around the incumbent, each rolled out over $H = 200$ steps of
#    the kinematic bicycle with the features of eq. (2) fed back into the network, the steering
#    rate limit applied, and every chassis pose checked against every obstacle point (eq. 3);
# 3. rank the rollouts (reaching the goal within tolerance first, earlier is better; otherwise
#    collision-free and closest) and keep the best $\theta^\star$;
# 4. apply $a_t = \mathcal{X}(s_t, \theta^\star)$, step the vehicle, advance the waypoint when it
#    is reached.
#
# Notebooks 01–04 take each piece apart; 05–09 regenerate the paper's five experiments; 11
# compares every printed number with ours.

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

NOTEBOOK = "00_overview"  # quick-mode runs go to OUT/runs/<notebook>: no clash between notebooks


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
fig = plotting.closed_loop_diagram()
plotting.savefig(fig, "closed_loop", FIG_DIR)
display(fig)

# %% [markdown]
# One run of experiment 1 (turn in place: $[0,0,0,0] \to [0,0,\pi,0]$), drawn in the paper's
# layout. Full mode: the committed results, all seeds; quick mode: one seed at n = 512.

# %%
scenario = scenarios.get("exp1")
summary, traj, meta = results("exp1", seeds=1)
print(problems(summary))
fig = plotting.experiment_figure(traj, scenario, side="states",
                                 paper_side_df=pd.read_csv(PAPER_DATA / "exp1_states_seed0.csv"),
                                 summary_df=summary)
plotting.savefig(fig, "overview_exp1", FIG_DIR)
display(fig)

# %%
if QUICK:
    assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
