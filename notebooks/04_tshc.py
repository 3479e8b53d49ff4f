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
# # TSHC: the sampler, and every choice the paper leaves open
#
# Per control step, $N_\text{restarts}$ batches of $n$ candidates: candidate 0 is the incumbent,
# candidate $i$ is $\theta + \sigma_i \varepsilon_i$, $\varepsilon_i \sim N(0, I)$. The paper is
# silent on: how $\sigma$ is drawn (ours: log-uniform in [0.01, 1]); how candidates are ranked
# (ours: reach the goal first, earlier is better; else collision-free and closest; else collide
# later); the warm start (`last_reached`: the last $\theta^\star$ that reached the goal in
# prediction, the paper's words; or `last_best`); restarts (`chain`: restart $i$ starts from the
# result of $i-1$; or `independent`); and what is applied when no candidate is collision-free
# (ours: hold the steering and brake to standstill, flagged `fallback`). Each option is measured
# below on experiment 1 (quick: n = 512, 2 seeds; full mode: n = 2048, 3 seeds).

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
import numpy as np
import pandas as pd
from IPython.display import display

import nnsample as ns
from nnsample import metrics, notebook, scenarios

ctx = notebook.setup("04_tshc", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
TAB_DIR = ctx.tab_dir
print(ctx.banner())


# %%
from nnsample.closed_loop import simulate

N, SEEDS = (512, 2) if QUICK else (2048, 3)
base = ns.PlannerConfig(n=N)
options = {"default (log-uniform σ, last_reached, chain)": base,
           "σ fixed 0.1": base.with_(sigma_min=0.1, sigma_max=0.1),
           "warm start last_best": base.with_(warm_start="last_best"),
           "restarts independent": base.with_(restart_init="independent")}
sc = scenarios.get("exp1")
rows = []
for label, cfg in options.items():
    for seed in range(SEEDS):
        r = simulate(sc, cfg, seed=seed)
        m = metrics.summarize(r)
        rows.append(dict(option=label, seed=seed, success=m["success"],
                         time_to_goal_s=m["sim_time_s"], reversals=m["reversals"],
                         path_len_m=m["path_len_m"], fallbacks=m["fallbacks"]))
runs_df = pd.DataFrame(rows)
effect = runs_df.groupby("option", sort=False).agg(
    solved=("success", "sum"), time_to_goal_s=("time_to_goal_s", "mean"),
    reversals=("reversals", "mean"), path_len_m=("path_len_m", "mean"))
TAB_DIR.mkdir(parents=True, exist_ok=True)
effect.to_csv(TAB_DIR / "tshc_options.csv")
display(runs_df)
display(effect)

# %% [markdown]
# ## Ranking, on one batch
# The winner of a batch is the argmin of a packed int64 key (status, value, index); reached
# candidates beat collision-free ones, which beat colliding ones.

# %%
from nnsample.rollout import REACHED, STATUS_NAMES, rollout_numpy

cand = np.random.default_rng(0).normal(size=(256, base.n_params)).astype(np.float32)
res = rollout_numpy(cand, z0=np.zeros(4), a0_prev=0.0, goal=np.array([5.0, 0.0, 0.0, 0.0]),
                    obstacles=np.zeros((0, 4)), layers=base.layers, horizon=100,
                    vp=sc.vehicle, ts=0.1, tol=base.tolerances, norm=base.normalisation)
best = int(np.argmin(res.key))
counts = pd.Series([STATUS_NAMES[int(s)] for s in res.status]).value_counts()
print(counts.to_dict(), "-> winner", best, STATUS_NAMES[int(res.status[best])])
if (res.status == REACHED).any():
    assert res.status[best] == REACHED
    assert res.value[best] == res.value[res.status == REACHED].min()

# %% [markdown]
# ## Fallback: how often no candidate is collision-free (experiment 5, quick)

# %%
r5 = simulate(scenarios.get("exp5-3wp"), base, seed=0)
print(f"exp5-3wp seed 0: {int(r5.steps['fallback'].sum())} fallback steps of {len(r5.steps) - 1}, "
      f"solved {r5.success}")
assert runs_df.groupby("option", sort=False)["success"].sum().iloc[0] == SEEDS
