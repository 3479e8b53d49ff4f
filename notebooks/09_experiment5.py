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
# # 09 · Experiment 5: reverse parking among static obstacle points
#
# Start $[0, 2, 0, 0]$, 20 static obstacle points (`data/paper/exp5_obstacle_points.csv`, read
# off the paper's figure). (a) `exp5-3wp`: waypoints (5, 2, 0), auxiliary (0, 0, π/2),
# (0, −5, π/2); (b) `exp5-2wp`: auxiliary (0, 0, π/2), (0, −5, π/2). The paper: 10/10 in both;
# (a) $\bar\tau_a = 0.088$ s, v −17.3/−1.2/16.2 km/h, P 13.8/14.3/15.2 m; (b) 0.088 s,
# −16.4/−1.5/19.1 km/h, 12.5/15.7/17.8 m; the steering saturates in value and rate.
#
# Choices where the paper is silent: the waypoint speeds are 0; a run ends unsolved after 60 s.
# The paper hides the auxiliary waypoint (0, 0, π/2) and numbers only the others ("1", "2" in
# (a), "1" in (b)); we number them the same way and draw the auxiliary one unnumbered, in orange
# (`Mission.auxiliary` of `nnsample.world.scenarios.exp5_3wp` / `exp5_2wp`).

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
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.world import scenarios

ctx = notebook.setup("09_experiment5", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR, PAPER_DATA = ctx.fig_dir, scenarios.DATA_PAPER
results, problems = ctx.results, notebook.problems
print(ctx.banner())


# %%
NAMES = ["exp5-3wp", "exp5-2wp"]
for name in NAMES:
    m = scenarios.get(name).mission
    print(f"{name}: waypoint labels {plotting.waypoint_labels(m)} (None: auxiliary, unnumbered)")
assert plotting.waypoint_labels(scenarios.get("exp5-3wp").mission) == ["1", None, "2"]
assert plotting.waypoint_labels(scenarios.get("exp5-2wp").mission) == [None, "1"]
runs = {name: results(name, seeds=2) for name in NAMES}
paper_controls = {name: pd.read_csv(PAPER_DATA / f"exp5_{name[5:]}_controls_seed0.csv")
                  for name in NAMES}
tables = []
for name, (summary, traj, meta) in runs.items():
    print(f"{name}: {problems(summary)}")
    fig = plotting.experiment_figure(
        traj, scenarios.get(name), side="controls", paper_side_df=paper_controls[name],
        summary_df=summary, title=f"Experiment 5 ({name[5]} waypoints), NN-[5,2,2]: our "
                                  f"{len(summary)} seeds; controls of our lowest seed and the "
                                  "paper's seed 0")
    plotting.savefig(fig, name.replace("-", "_"), FIG_DIR)
    display(fig)
    _agg, t = notebook.compare_run(name, summary, traj, meta)
    t.insert(0, "scenario", name)
    tables.append(t)
table = pd.concat(tables, ignore_index=True)
ctx.save_table(table, "exp5_vs_paper.csv")
display(table)

# %% [markdown]
# The steering-rate limit in the paper's own controls and in ours: $|\Delta a[0]| \le 0.05$.

# %%
for name, (summary, traj, _meta) in runs.items():
    ours = traj.dropna(subset=["a0"]).groupby("seed")["a0"].diff().abs().max()
    paper = paper_controls[name]["a0"].diff().abs().max()
    print(f"{name}: max |Δa[0]| ours {ours:.4f}, paper {paper:.4f}; "
          f"|a[0]| reaches 1: ours {bool((traj['a0'].abs() > 0.999).any())}")
    assert ours <= 0.05 + 1e-9 and paper <= 0.05 + 1e-5
    if QUICK:
        assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
