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
# # 17 · 100 seeds: how sure are the paper's 10-seed numbers?
#
# The paper runs 10 seeds per experiment and prints aggregates over them: $v^\min$ is the
# minimum over all seeds' speeds, $\bar v$ the mean over all their speed records, $\bar P$ the
# mean of the seeds' path lengths, $|y|_\max$ the maximum over the seeds, and counts such as
# "solved for all 10" or "a 3-point turn in 9 of 10". With 10 seeds, each of these carries wide
# uncertainty. Here experiment 1, the four rows of Table III, experiment 3 (a, b) and
# experiment 5 (3 waypoints) are run with 100 seeds at the paper's hyperparameters
# (`python -m nnsample run NAME --seeds 100 --out data/seeds100`), and for every number the paper
# prints:
#
# * the **per-seed distribution** of the value it reduces (per-seed minimum, mean and maximum
#   speed, path length, $|y|_\max$, mean $\tau_a$, time to goal), with the paper's value marked;
# * the **bootstrap 95 % interval of the 10-seed statistic**: 10 seeds drawn with replacement
#   from our 100, the statistic computed as the paper computes it (e.g. the minimum of the 10
#   seeds' minima), repeated; the paper's value is *inside* when it lies in the central 95 % of
#   these draws. For a mean, also the interval of our 100-seed mean. The paper's time to goal
#   and control shares are those of the one seed it shows, so their interval is the central
#   95 % of our per-seed values;
# * for a **seed count** (solved, 3-point turns) the rate with its Wilson 95 % interval, ours
#   over 100 seeds and the paper's over 10.
#
# The statistics are `nnsample.studies.fidelity.stats` (the score's own), per seed and over all seeds;
# the reductions and the bootstrap are `nnsample.studies.statistics`. $\tau_a$ was measured on other
# hardware (the paper: i7-7700K + Titan V; ours: the machine each run names), so its interval is
# shown but not compared.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Both modes read the committed 100-seed runs `data/seeds100/<scenario>/` (a
# scenario whose folder holds no `summary.csv` yet is reported and skipped; experiment 1 must be
# there). Full mode draws 10 000 bootstrap resamples and writes `figures/statistics_*.png` and
# `data/seeds100/statistics.csv`; quick mode (`NNSAMPLE_QUICK=1`, CI) draws 1 000 and writes
# the same files under `NNSAMPLE_OUT` (a temporary folder if unset), never into tracked files.
# The draws come from `numpy.random.default_rng([0, k])`, k the scenario's index in
# `nnsample.studies.statistics.SCENARIOS`, so the table is the same on every run.
#
# **Which default.** `data/seeds100/<scenario>/` holds the 100-seed runs of **today's default**
# (stage 8b of notebook 18's study: ties within an arrival bin to the shorter path, σ up to 10,
# κ = 2/s) for all eight scenarios, each run from a clean clone (38662c4, 222a4a0 or 013157c,
# the same planner code; the table of runs below gives each one's commit); their seeds 0–9 are
# state for state the committed 10-seed runs `data/<scenario>/` (checked below). The stage-3
# default's 100-seed runs, which this notebook read before (ties to the index, σ up to 1; commits
# e4b3eb8 and 0d66524, the Intel Xeon), are kept in `data/seeds100/stage3/`; it reads one only
# where today's folder has no finished run (none now; the table of runs names the folder and
# default of each). For
# experiment 1, today's default made a 3-point turn in 46 of 100 seeds, the stage-6 default (κ =
# 1/s) 62 of 100 (`data/seeds100/stage6/exp1`, notebook 05, fast math) and the stage-3 default 30
# of 100 (all computed below). $\tau_a$ is the recording machine's on the day: the same seeds 0–9
# took 0.90–1.85 times the committed runs' $\tau_a$ for the same work (`docs/performance.md`).
# The table of runs below says, for each scenario, the folder read and which default its
# `run.json` holds (`nnsample.studies.statistics.which_default`: its planner settings compared
# with those of `data/<scenario>/` and `data/default-stage3/<scenario>/`),
# and each figure's title repeats it.

# %%
import numpy as np
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.common.paths import STAGE3_RUNS
from nnsample.experiments import store
from nnsample.studies import fidelity
from nnsample.studies import statistics as seedstats

ctx = notebook.setup("17_statistics", QUICK, OUT)
FIG_DIR, TAB_DIR = ctx.fig_dir, ctx.tab_dir
SEEDS100 = ctx.repo / "data" / "seeds100"
N_BOOT = 1_000 if QUICK else 10_000
print(ctx.banner())
print(f"reading {SEEDS100}; {N_BOOT} bootstrap resamples per scenario, seed {seedstats.BOOT_SEED}")

# %% [markdown]
# ## The runs
#
# One line per scenario: the seeds read (checked against what its `run.json` asked for), the
# commit and machine it ran on, how many seeds solved the mission without collision, and
# whether its seeds 0–9 are record for record the stage-3 default's committed 10-seed run
# `data/default-stage3/<scenario>/`.

# %%
runs, folders, lines = {}, {}, []
for name in seedstats.SCENARIOS:
    r, where = seedstats.load_hundred(name, SEEDS100)  # today's default, else the stage-3 one
    folder = str(where.relative_to(ctx.repo))
    if where != SEEDS100:  # not yet rerun with today's default
        print(f"{name}: no finished 100-seed run of today's default under {SEEDS100 / name}: "
              f"{'skipped' if r is None else 'the stage-3 default run in ' + folder + ' instead'}")
    if r is None:
        continue
    s, t, meta = r
    folders[name] = folder
    assert len(s) == int(meta["settings"]["seeds"]) == t["seed"].nunique()
    assert meta["settings"]["quick"] is False  # the paper's hyperparameters
    runs[name] = r
    default = seedstats.which_default(meta, name)
    # the committed 10-seed run of the default the 100 seeds were run with
    ref = ctx.repo / "data" / name if default.startswith("today") else STAGE3_RUNS / name
    same = (seedstats.same_first_seeds(t, store.load_run(ref).trajectories)
            if (ref / "summary.csv").exists() else None)
    clean = int((s["success"].astype(bool) & (s["collisions"] == 0)).sum())
    lines.append(dict(scenario=name, seeds=len(s), default=default, folder=f"{folder}/{name}",
                      commit=meta.get("git_commit"),
                      machine=notebook.machine(meta), solved_clean=clean,
                      seeds_0_9_as_committed=same))
assert "exp1" in runs, f"no 100-seed run of exp1 under {SEEDS100}"
assert all(line["seeds_0_9_as_committed"] is not False for line in lines), lines  # same default
display(pd.DataFrame(lines))
exp1_runs = {f"{folders['exp1']}/exp1": runs["exp1"]}  # experiment 1, also with older defaults
for sub in ("stage6", "stage3"):
    exp1_runs.setdefault(f"data/seeds100/{sub}/exp1", seedstats.load(SEEDS100 / sub / "exp1"))
for label, r in exp1_runs.items():
    if r is not None:
        st = fidelity.stats(r[0], r[1])
        print(f"{label}: {seedstats.which_default(r[2], 'exp1')}, {len(r[0])} seeds: "
              f"3-point turns {st['three_point_turns']}, mean path {st['P_mean_m']:.1f} m")

# %% [markdown]
# ## Each printed number beside the distribution of its 10-seed statistic
#
# `ours` is the statistic over all our seeds, `ours_seeds0_9` over seeds 0–9 alone;
# `boot_lo`–`boot_hi` the 95 % interval of the paper's statistic over 10 of our seeds;
# `inside` whether the paper's value lies in it; `tail` the share of draws at or beyond the
# paper's value (on its side of their median: small means the paper's value is rare among our
# 10-seed draws); `mean_lo`–`mean_hi` the interval of our 100-seed mean; for seed counts
# `rate` and `wilson_lo`–`wilson_hi` ours, `paper_rate` and `paper_wilson_*` the paper's.

# %%
parts, per_seed, boots = [], {}, {}
for name, (s, t, _meta) in runs.items():
    rows, ps, b = seedstats.scenario_table(name, s, t, n_boot=N_BOOT)
    parts.append(rows)
    per_seed[name], boots[name] = ps, b
    st = fidelity.stats(s, t)
    every = np.arange(len(ps))
    for q in rows["quantity"]:  # the per-seed rows reduce to the score's own statistic
        if seedstats.QUANTITIES[q].paper_seeds > 1 and q != "solved":
            assert np.isclose(float(seedstats.reduce(ps, q, every)), st[q]), (name, q)
    ours_solved = rows.set_index("quantity").loc["solved", "ours"]
    assert (ours_solved == len(ps)) == fidelity.solved(st) and ours_solved <= st["solved"]
table = seedstats.table(parts)
(TAB_DIR / "seeds100").mkdir(parents=True, exist_ok=True)
path = ctx.save_table(table, "seeds100/statistics.csv")
print(f"{len(table)} rows written to {path}")
with pd.option_context("display.max_columns", 30, "display.width", 250):
    display(table.drop(columns=["statistic", "n_boot"]).round(4))

# %% [markdown]
# ## Per-seed distributions
#
# One figure per scenario (`figures/statistics_<scenario>.png`; its title names the scenario and
# the default, folder and commit our runs were made with), one panel per printed number:
# our per-seed values of what it reduces (grey, one dot per seed), the 95 % interval of the
# paper's statistic over 10 of our seeds (blue bar) with our 100-seed value (diamond), and the
# paper's value (dashed). For a minimum or maximum, the 100-seed value lies at the end of the
# 10-seed interval: 100 seeds reach further into the tails than 10.

# %%
for name, ps in per_seed.items():
    rows = table[(table["scenario"] == name) & table["rate"].isna()]
    columns = {q: seedstats.QUANTITIES[q].column for q in rows["quantity"]}
    made = seedstats.provenance(runs[name][2], name, folders[name])
    fig = plotting.seed_statistics_figure(
        rows, ps, columns, title=f"{name}: our {len(ps)} seeds beside the paper's 10; ours: {made}")
    plotting.savefig(fig, f"statistics_{name}", FIG_DIR)
    display(fig)

# %% [markdown]
# ## Seed counts with Wilson intervals
#
# `figures/statistics_rates.png`: the share of seeds that solved the mission (every scenario)
# and of 3-point turns (experiment 1), ours over 100 seeds (blue) and the paper's over 10 (grey),
# each with its Wilson 95 % interval; its title names the defaults, folders and commits of our
# runs (a scenario still read from `data/seeds100/stage3/` shows the stage-3 default's rate; for
# experiment 1 today's default made 46 of 100 3-point turns, the stage-6 default 62, the stage-3
# default 30).

# %%
rates = table[table["rate"].notna()].reset_index(drop=True)
defaults = sorted({seedstats.which_default(runs[n][2], n) for n in runs})
commits = sorted({str(runs[n][2].get("git_commit")) for n in runs})
fig = plotting.rates_figure(rates, title=f"seed counts, ours: {' / '.join(defaults)} "
                                         f"({', '.join(sorted(set(folders.values())))}, "
                                         f"commits {', '.join(commits)})")
plotting.savefig(fig, "statistics_rates", FIG_DIR)
display(fig)

# %% [markdown]
# ## What the numbers show
#
# Computed from the table above (`nnsample.studies.statistics.findings`): per scenario, the
# paper's numbers outside the 95 % interval of their 10-seed statistic, those inside, the seed
# counts and the means whose 100-seed interval excludes the paper's value; then the numbers
# outside (with the interval and the tail share: for a one-seed number the share of our seeds,
# else of the draws, at or beyond the paper's value) and the seed counts with their Wilson
# intervals.

# %%
FINDINGS = seedstats.findings(table)  # one row per scenario, then (all)
LISTS = ["outside_quantities", "inside_quantities", "rates", "mean_excludes_paper"]
with pd.option_context("display.max_columns", 30, "display.width", 250, "display.max_colwidth", 400):
    display(FINDINGS.drop(columns=LISTS))  # how many of the comparable numbers lie outside
    display(FINDINGS[FINDINGS["scenario"] != "(all)"].set_index("scenario")[LISTS]
            .map(", ".join))  # which
    # the numbers outside their 10-seed interval, and the seed counts
    display(table[table["inside"] == "no"][["scenario", "quantity", "paper", "paper_seeds", "ours",
                                            "n_seeds", "boot_lo", "boot_hi", "tail", "n_boot"]]
            .round(4))
    display(table[table["rate"].notna()][["scenario", "quantity", "ours", "n_seeds", "rate",
                                          "wilson_lo", "wilson_hi", "paper", "paper_seeds",
                                          "paper_rate", "paper_wilson_lo", "paper_wilson_hi"]]
            .round(3))

# %% [markdown]
# Checks (both modes): every interval is ordered and holds our value where it must (a 10-seed
# interval of a mean, minimum or maximum holds our value over all seeds, that of a count our
# rate times 10; the interval
# of a 100-seed mean holds that mean), the Wilson bounds lie in [0, 1] around the rate, the
# draws are reproducible, and the table has one row per printed number of every scenario read.

# %%
multi = table[table["paper_seeds"] > 1]
scaled = np.where(multi["rate"].notna(), multi["rate"] * multi["paper_seeds"], multi["ours"])  # counts
assert (table["boot_lo"] <= table["boot_hi"]).all()
assert ((multi["boot_lo"] <= scaled + 1e-9) & (scaled <= multi["boot_hi"] + 1e-9)).all()
means = table[table["mean_lo"].notna()]
assert ((means["mean_lo"] <= means["ours"]) & (means["ours"] <= means["mean_hi"])).all()
assert ((0 <= rates["wilson_lo"]) & (rates["wilson_lo"] <= rates["rate"])
        & (rates["rate"] <= rates["wilson_hi"]) & (rates["wilson_hi"] <= 1)).all()
assert ((0 <= rates["paper_wilson_lo"]) & (rates["paper_wilson_hi"] <= 1)).all()
assert (multi["n_boot"] == N_BOOT).all() and (table["n_seeds"] >= 1).all()
assert table["inside"].isin(["yes", "no", "not comparable"]).all()
for name in runs:
    assert (table["scenario"] == name).sum() == len(seedstats.paper_values(name))
again, _ps, _b = seedstats.scenario_table("exp1", *runs["exp1"][:2], n_boot=N_BOOT)
pd.testing.assert_frame_equal(again.reindex(columns=table.columns),
                              table[table["scenario"] == "exp1"].reset_index(drop=True),
                              check_dtype=False)
assert (FIG_DIR / "statistics_exp1.png").exists() and (FIG_DIR / "statistics_rates.png").exists()
