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
# # The paper's numbers beside ours
#
# Every number the paper prints for its five experiments (FACTS.md; `nnsample.plotting.PAPER`),
# ours beside it with the difference, and each of its claims checked on our runs. $\tau_a$ is
# compared as a ratio ours/paper, with both machines named (the paper: i7-7700K + Titan V).
# Writes `data/paper_vs_ours.csv` (quick mode: under `NNSAMPLE_OUT`). Quick mode runs one seed
# per scenario at n = 512 (the larger networks of experiment 2 on the NumPy twin at n = 256), so
# its verdicts are about that run only.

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

import nnsample as ns
from nnsample import metrics, notebook, plotting

ctx = notebook.setup("11_paper_vs_ours", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
TAB_DIR = ctx.tab_dir
results, machine = ctx.results, notebook.machine
print(ctx.banner())


# %%
QUICK_SETTINGS = {"exp2-nn5102": (1, ns.PlannerConfig(n=256, backend="numpy")),
                  "exp2-nn510102": (1, ns.PlannerConfig(n=256, backend="numpy"))}
runs = {name: results(name, *QUICK_SETTINGS.get(name, (1, None))) for name in plotting.PAPER}
from nnsample.network import n_params

aggs = {name: metrics.aggregate(s, t) for name, (s, t, _m) in runs.items()}
for name, (_s, _t, meta) in runs.items():
    aggs[name]["n_params"] = n_params(meta["settings"]["config"]["layers"])
tables = []
for name, (_s, _t, meta) in runs.items():
    t = plotting.compare(aggs[name], plotting.PAPER[name], machine(meta))
    t.insert(0, "experiment", name)
    t["paper_machine"], t["our_machine"] = plotting.PAPER_MACHINE, machine(meta)
    t["our_seeds"], t["our_n"] = aggs[name]["seeds"], meta["settings"]["config"]["n"]
    tables.append(t)
numbers = pd.concat(tables, ignore_index=True)

# %% [markdown]
# ## The claims

# %%
def solved_all(name: str) -> bool:
    a = aggs[name]
    return a["solved"] == a["seeds"] and a["collisions"] == 0


y = [aggs[n]["y_abs_max_m"] for n in ("exp2-nn522", "exp2-nn5102", "exp2-nn510102")]
claims = [
    ("exp1", "solved for all 10 seeds", solved_all("exp1"),
     f"{aggs['exp1']['solved']}/{aggs['exp1']['seeds']}"),
    ("exp1", "3-point turn in 9 of 10", aggs["exp1"]["three_point_turns"] / aggs["exp1"]["seeds"]
     >= 0.9, f"{aggs['exp1']['three_point_turns']}/{aggs['exp1']['seeds']}"),
    ("exp2", "larger NN, less wiggling (|y|max)", y[0] > y[1] > y[2],
     "/".join(f"{v:.3f}" for v in y)),
    ("exp3", "auxiliary setpoint is smoother", aggs["exp3-auxiliary"]["smoothness_per_m"]
     < aggs["exp3-explicit"]["smoothness_per_m"],
     f"smoothness_per_m aux {aggs['exp3-auxiliary']['smoothness_per_m']:.4f} vs explicit "
     f"{aggs['exp3-explicit']['smoothness_per_m']:.4f}"),
    ("exp4", "all 4 waypoints reached for all 10 seeds", solved_all("exp4"),
     f"{aggs['exp4']['solved']}/{aggs['exp4']['seeds']}"),
    ("exp5-3wp", "solved for all 10 seeds", solved_all("exp5-3wp"),
     f"{aggs['exp5-3wp']['solved']}/{aggs['exp5-3wp']['seeds']}"),
    ("exp5-2wp", "solved for all 10 seeds", solved_all("exp5-2wp"),
     f"{aggs['exp5-2wp']['solved']}/{aggs['exp5-2wp']['seeds']}"),
]
claims_df = pd.DataFrame(claims, columns=["experiment", "quantity", "holds", "ours"])
claims_df["kind"] = "claim"
numbers["kind"] = "number"
table = pd.concat([numbers, claims_df], ignore_index=True)
ctx.save_table(table, "paper_vs_ours.csv")
display(claims_df)
display(numbers)

# %%
assert len(numbers) == sum(len(v) for v in plotting.PAPER.values())
assert numbers["ours"].notna().all() and len(claims_df) == 7
assert (TAB_DIR / "paper_vs_ours.csv").exists()
