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
# # 13 · MPPI: sampling control sequences instead of network parameters
#
# The paper samples 18 numbers per candidate (the parameters of NN-[5,2,2]) and compares itself
# with RRT only. MPPI (Williams et al. 2017), the standard sampling-based MPC of today, samples the
# control sequence itself: 2 × H numbers per candidate. This notebook compares the NN sampler with
# the best MPPI the maintained library `pytorch-mppi` (0.9.1, CPU torch) gives here, tuned with the
# library's own tuner, behind the same planning contract and closed loop
# (`nnsample.baselines.mppi`). Its NN side is today's default (stage 8b of notebook 18's study,
# `data/<scenario>/`). MPPI was tuned while the stage-3 default was the NN side (the tuner's time
# cap, twice the NN sampler's mean time to complete, is that default's). Both budgets were
# recalibrated at 38662c4 against today's $\bar\tau_a$ (the committed runs of 57c7564, after the
# exact work reduction of issue 28) and the whole protocol rerun. On that day MPPI's step cost
# about half what it had at the previous calibration (experiment 1, K = 4096, the first 30 steps:
# 0.039 s against 0.072 s), on a machine of the same CPU model with torch on its AVX2 kernels
# both times (`nnsample` pins `ATEN_CPU_CAPABILITY`); why, we have not isolated. So the
# equal-steps work came out doubled (it is the largest that fits the protocol's time on the
# machine; it does not depend on the NN sampler):
#
# * the same plant (`nnsample.world.model.step`, float64 forward Euler at T_s = 0.1 s), the same
#   perception (`scenario.perceive`), waypoint switching (`features.reached`) and time limits;
# * MPPI's prediction model is the same bicycle in batched torch; its control is
#   u = [ρ, a1] ∈ [−1, 1]² with ρ the **steering rate** in units of the limit
#   (a0_h = clip(a0_{h−1} + 0.05 ρ_h, −1, 1)), so every sample respects the rate limit and bounds;
# * the perceived obstacle points are extrapolated at constant velocity over the horizon once per
#   step and checked against the chassis at every h and between the samples (the swept check);
# * cost: running w_goal · d_h · (1 − reached_h) + 10⁵ · collided_h, terminal w_T · d_H ·
#   (1 − reached_H), with d the normalised squared EV-aligned deviations whose heading and speed
#   terms carry the weights w_heading and w_speed, plus w_rate · Σ (ρ_h² + Δa1_h²);
#   *reached* (within the tolerances, collision-free) and *collided* are absorbing flags;
# * applied: the controller's updated nominal action (SMPPI: its action sequence); if its rollout
#   collides, the lowest-cost collision-free sample; if none is collision-free, the NN loop's
#   fallback (hold steering, brake), flagged.
#
# **Tuning** (`python -m nnsample mppi tune`, `nnsample.experiments.mppi.autotuning`): per experiment,
# CMA-ES (`pytorch_mppi.autotune.CMAESOpt`, the `cma` package) over the horizon, λ, the noise
# variance of each control (`SigmaParameter`), and the weights w_goal, w_heading, w_speed, w_rate;
# then SMPPI (plus its action-difference weight) and KMPPI (plus its kernel width and number of
# control points) from the MPPI optimum; the best of the three per experiment is the peer. Per
# experiment, because each mission has its own scale (a turn in place, a 50 m straight, a long
# lot) and the comparison asks for the best MPPI on each; experiment 5 with two waypoints takes
# the settings tuned on experiment 5 with three (the same lot, obstacles and vehicle:
# `autotuning.SHARED`). An evaluation is closed loops on
# the calibration seeds 100 and 101 (the comparison uses 0–9) at a fixed work per control step
# (K · H = 102 400 rollout-steps, so a longer horizon costs samples), the time limit capped at
# twice the NN sampler's mean time to complete. Objective of a run (s): the time to complete; a
# run that does not complete costs the cap × (1 + share of waypoints missed + final normalised
# distance, clipped at 1); each collision adds the cap.
#
# **Budgets** (`python -m nnsample mppi calibrate`): *equal-time* per experiment is the largest K
# (multiple of 32) whose tuned MPPI control step, timed over a whole mission, costs at most the NN
# sampler's τ̄_a (its committed runs', on the same CPU model); *equal-steps* is one work K · H for every experiment, the
# largest of 102 400 · 2^j whose estimated protocol half fits 25 minutes here
# (`budget.PROTOCOL_HALF_S`; estimated from the steps per run of the picked setting's tuning runs;
# the NN sampler's nominal 20480 · 15 · 200 rollout-steps per step are out of reach of this CPU).
#
# The first peer (H = 200, λ and σ_ρ from a 4-point grid, MPPI only) is kept as the "before"
# table (`data/mppi/comparison_untuned.csv`, notebook 13 at 8f6284b).

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Full mode reads the committed tuning (`data/mppi/tuning/`), the committed MPPI
# runs `data/mppi/<budget>/<scenario>/` (made by `python -m nnsample mppi protocol`, 10 seeds,
# per-seed files, resumable) and the NN sampler's `data/<scenario>/`; it writes figures to
# `figures/mppi_*` and `data/mppi/comparison.csv`. Quick mode (`NNSAMPLE_QUICK=1`, CI) runs the
# whole path at a tiny budget (the tuner on one seed and 1 s of mission at K = 32, the calibration,
# the protocol at 2 seeds and 2 s) and writes everything under `NNSAMPLE_OUT`, never into tracked
# files.

# %%
import numpy as np
import pandas as pd
import torch
from IPython.display import display

import nnsample as ns
from nnsample import notebook, plotting
from nnsample.experiments import mppi as mppi_exp
from nnsample.experiments.mppi import autotuning, protocol
from nnsample.studies import mppi_comparison as comparison
from nnsample.world import scenarios

torch.set_num_threads(1)

ctx = notebook.setup("13_mppi_comparison", QUICK, OUT)
REPO, BASE, FIG_DIR = ctx.repo, ctx.base, ctx.fig_dir
MPPI_DIR = (BASE / "data" / "mppi") if QUICK else (REPO / "data" / "mppi")
TUNE_DIR = MPPI_DIR / "tuning"
EXPERIMENTS = list(mppi_exp.EXPERIMENTS)
BUDGETS = ["equal-steps", "equal-time"]
QUICK_SEEDS = 2
QUICK_TUNED = ["exp2-nn522"]  # quick mode tunes one experiment; the others take its pick

print(f"QUICK={QUICK}  repo={REPO}  outputs under {BASE}  torch {torch.__version__}, "
      f"{torch.get_num_threads()} thread(s)")

# %% [markdown]
# ## Tuning: CMA-ES through `pytorch_mppi.autotune`
# Every setting evaluated (two seeds each) is a row pair of `data/mppi/tuning/trace_<exp>.csv`;
# `tuned.csv` holds the best setting of each variant per experiment (`picked`: the best of the
# three), `budget.csv` what the tuning cost.

# %%
if QUICK:
    tuned = autotuning.tune_all(TUNE_DIR, QUICK_TUNED, quick=True,
                                problems=protocol.quick_problems(QUICK_TUNED))
    rows = [tuned] + [tuned[tuned["picked"]].assign(experiment=n) for n in EXPERIMENTS
                      if n not in QUICK_TUNED]
    tuned = pd.concat(rows, ignore_index=True)
    tuned.to_csv(TUNE_DIR / "tuned.csv", index=False)
else:
    tuned = pd.read_csv(TUNE_DIR / "tuned.csv")
trace = pd.concat([pd.read_csv(f) for f in sorted(TUNE_DIR.glob("trace_*.csv"))],
                  ignore_index=True)
spent = pd.read_csv(TUNE_DIR / "budget.csv")
display(tuned.round(4))
picked = tuned[tuned["picked"].astype(bool)].set_index("experiment")
assert set(picked.index) == set(EXPERIMENTS) and picked.index.is_unique
for _name, g in tuned.groupby("experiment"):  # the pick is the best variant's best setting
    assert g.loc[g["picked"].astype(bool), "objective"].iloc[0] == g["objective"].min()
# the tuner never made a setting worse than where it started (the start is evaluated first)
for (name, var), g in trace.groupby(["experiment", "variant"], sort=False):
    first = g[g["evaluation"] == g["evaluation"].min()]["objective"].mean()
    best = tuned[(tuned["experiment"] == name) & (tuned["variant"] == var)]["objective"]
    assert best.iloc[0] <= first + 1e-9, (name, var)
display(spent)
fig = plotting.mppi_tuning_figure(trace)
plotting.savefig(fig, "mppi_tuning", FIG_DIR)
display(fig)

# %% [markdown]
# **Tuning budget against the NN sampler's.** The NN sampler's defaults were chosen by the
# fidelity study (notebook 18, `data/fidelity_study.csv`): its readings, seeds and closed loops are
# counted below from that table beside MPPI's (settings evaluated, closed loops, CPU seconds, from
# the traces' `cpu_s`).

# %%
fid = pd.read_csv(REPO / "data" / "fidelity_study.csv")
fid = fid[fid["experiment"] != "(claims)"]
budget_cmp = pd.DataFrame([
    dict(planner="NN sampler (fidelity study)", settings=int(fid["reading"].nunique()),
         closed_loops=int(fid["seeds"].sum()), cpu_s=np.nan),
    dict(planner="MPPI (CMA-ES, all experiments)", settings=int(spent["settings"].sum()),
         closed_loops=int(spent["closed_loops"].sum()), cpu_s=float(spent["cpu_s"].sum()))])
display(budget_cmp)

# %% [markdown]
# ## Budget calibration: what one control step costs here
# `protocol.calibrate_tuned` takes the NN sampler's τ̄_a from its committed runs (all ten seeds,
# whole missions, weighted by their steps; recorded on this CPU): those of the stage-6 default as
# first recorded (`nn_source`: 5ebae4e for experiments 1 and 2, 6928f99 for 4 and 5, fast math),
# since replaced, so the NN row of the results table below (today's runs, the plain mean over
# seeds) is not the τ̄_a the budgets aimed at. It times the tuned MPPI on the first 30 control
# steps of each experiment at three K for a fit a + b K (the equal-steps estimate and a first
# guess), then over whole missions (seed 0) from that guess, scaling or interpolating K between
# the whole-mission measurements. Whole missions, because MPPI's step is not linear in K and costs more near
# obstacles (more samples pass its nearest-point filter): the first calibration (the fit alone,
# against the NN's seed 0) gave experiment 5 with three waypoints K = 17184, whose closed loops
# then cost 0.73 s per step against the 0.29 s aimed at (seed 0 of that run, stopped and not
# kept; `calibration.csv` holds the whole-mission measurements that replaced it). Equal-time's K is the largest K measured
# over a whole mission whose step costs at most the NN's τ̄_a. The 1-minute load average is
# stored beside each row (the machine is shared).

# %%
if QUICK:
    budgets = protocol.calibrate_tuned(MPPI_DIR, EXPERIMENTS, quick=True)
else:
    budgets = pd.read_csv(TUNE_DIR / "budgets.csv")
calib = pd.read_csv(TUNE_DIR / "calibration.csv")
display(calib.round(4))
display(budgets.round(4))
assert (calib["tau_a_mean_s"] > 0).all()
if not QUICK:  # equal-time's K: the largest measured K whose step costs at most the NN's tau_a
    for r in budgets.itertuples():
        m = calib[(calib["experiment"] == r.experiment) & (calib["source"] == "whole mission")]
        within = m.loc[m["tau_a_mean_s"] <= r.nn_tau_a_s, "K"]
        assert r.equal_time_K == (within.max() if len(within) else 32), r.experiment
    assert budgets["equal_steps_work"].nunique() == 1

# %% [markdown]
# ## Results: both planners, same missions
# `comparison.mppi_results` reads each protocol run (`store.load_run`) and checks that it is the
# run the tuned settings and the calibrated budget define; `comparison.nn_results` reads the NN
# sampler's committed run on the seeds MPPI ran, a mission counting as solved only within MPPI's
# time limit (the same for both planners), or runs it fresh at n = 512 where none is committed.
# `figures/mppi_<experiment>.png`: every seed's closed-loop path of the NN sampler (blue, solid)
# and of MPPI at each budget (equal steps: red dashed; equal time: purple dotted,
# `plotting.MPPI_BUDGET_STYLES`) over the mission.

# %%
NN_LABEL = comparison.NN_LABEL
if QUICK:  # the protocol at a tiny budget: 2 seeds, 2 s, the quick budgets above
    protocol.run_protocol(MPPI_DIR, EXPERIMENTS, quick=True)
MPPI = {(name, budget): r for name in EXPERIMENTS for budget in BUDGETS
        if (r := comparison.mppi_results(MPPI_DIR, name, budget)) is not None}

table, settings = [], {}
for name in EXPERIMENTS:
    sc = scenarios.get(name)
    results = {b: MPPI[(name, b)] for b in BUDGETS if (name, b) in MPPI}
    if not results:
        print(f"{name}: no MPPI results")
        continue
    seeds = sorted(set().union(*(set(r[0]["seed"]) for r in results.values())))
    cap = min(r[2]["settings"]["time_limit_s"] for r in results.values())
    nn_sum, nn_traj, nn_tag = comparison.nn_results(name, seeds, cap, REPO / "data", fresh=QUICK)
    table.append(dict(experiment=name, **comparison.planner_row(f"{NN_LABEL} ({nn_tag})", nn_sum,
                                                                nn_traj)))
    drawn = [(f"{NN_LABEL} ({nn_tag})", nn_traj, "tab:blue", "-")]
    for budget, (s, tr, meta) in results.items():
        K = meta["settings"]["K"]
        settings[(name, budget)] = dict(K=K, seeds=len(s), time_limit_s=meta["settings"]
                                        ["time_limit_s"], threads=meta["threads"])
        c = meta["settings"]["config"]
        tag = f"MPPI {budget} ({c['variant'].upper()}, K={K}, H={c['horizon']})"
        table.append(dict(experiment=name, **comparison.planner_row(tag, s, tr)))
        drawn.append((tag, tr, *plotting.MPPI_BUDGET_STYLES[budget]))
    fig = plotting.trajectories_figure(sc, drawn, f"{name}: closed-loop trajectories, all seeds")
    plotting.savefig(fig, f"mppi_{name}", FIG_DIR)
    display(fig)

table = pd.DataFrame(table)
pd.set_option("display.width", 160)
display(table.round(3))
display(pd.DataFrame(settings).T)
want = QUICK_SEEDS if QUICK else 10
incomplete = [f"{n} / {b}: {settings.get((n, b), {}).get('seeds', 0)} of {want} seeds"
              for n in EXPERIMENTS for b in BUDGETS
              if settings.get((n, b), {}).get("seeds", 0) < want]
print("protocol cells (experiment / budget) not complete:", incomplete or "none")
(BASE / "data" / "mppi").mkdir(parents=True, exist_ok=True)
table.to_csv(MPPI_DIR / "comparison.csv", index=False)  # data/mppi/ in full mode

# %% [markdown]
# **Tuned settings** of each committed run (from its run.json), and **before / after**: the first
# peer's table (`data/mppi/comparison_untuned.csv`: H = 200, the 4-point sweep, MPPI only) beside
# this one, per experiment and budget.

# %%
tuned_rows = []
for name, budget in settings:
    c = MPPI[(name, budget)].meta["settings"]["config"]
    tuned_rows.append(dict(experiment=name, budget=budget, **{f: c[f] for f in (
        "variant", "K", "horizon", "lambda_", "sigma_rate", "sigma_a1", "w_goal", "w_heading",
        "w_speed", "w_rate", "w_action_seq", "support_pts", "kernel_sigma")}))
display(pd.DataFrame(tuned_rows))

budget_of = comparison.budget_of
old_table = pd.read_csv(REPO / "data" / "mppi" / "comparison_untuned.csv")
before_after = pd.merge(
    old_table.assign(budget=old_table["planner"].map(budget_of)),
    table.assign(budget=table["planner"].map(budget_of)), on=["experiment", "budget"],
    suffixes=("_before", "_after"))
cols = ["experiment", "budget"] + [f"{k}_{w}" for k in ("success_rate", "time_to_complete_s",
                                                       "path_len_m", "smoothness_per_m")
                                   for w in ("before", "after")]
display(before_after[cols].round(3))
if not QUICK:
    ver = pd.read_csv(MPPI_DIR / "verification.csv")
    ver = ver[ver["scenario"].isin(EXPERIMENTS)]
    print("verification (python -m nnsample verify):", int(ver["ok"].sum()), "of", len(ver),
          "MPPI seeds clean; not clean:",
          ver.loc[~ver["ok"].astype(bool), ["budget", "scenario", "seed", "problems"]]
          .to_dict("records") or "none")

# %% [markdown]
# ## Where each method wins (computed from the table)
# `comparison.wins`, one row per experiment and MPPI budget: the higher success rate wins; at
# equal success, fewer collisions, then the shorter time to complete; smoothness (Σ|Δa| per
# metre) and τ̄_a are reported beside it, both planners' (`_nn`, `_mppi`).

# %%
WINS = comparison.wins(table)  # one row per experiment and MPPI budget
display(WINS[["experiment", "budget", "winner", "smoother"]
             + [f"{m}_{p}" for m in comparison.WIN_MEASURES for p in ("nn", "mppi")]].round(3))

# %% [markdown]
# **What the committed numbers show** (asserted below in full mode; the NN runs are today's
# default's at 57c7564, IEEE float32; MPPI's protocol reran at 38662c4 with the budgets
# recalibrated against them): every run of both planners completed its mission without collision
# (10 of 10 seeds per cell). The tuned MPPI wins experiment 2 at both budgets: the same success,
# a shorter time to complete (2.9 s at both budgets against the NN sampler's 3.4 s). The NN
# sampler wins experiments 1, 4 and 5 (both missions) at both budgets: the same success, a
# shorter time to complete (experiment 1: 9.3 s against 11.0 s at equal time and 11.1 s at equal
# steps; experiment 5 with three waypoints: 8.8 s against 14.9 s and 11.0 s). MPPI drove the
# shorter paths on experiments 1 and 4 (21 and 22 m against 26 m; 83 and 84 m against 89 m). The
# NN sampler's controls are the smoother (Σ|Δa| per metre) everywhere except on experiment 2,
# where today's default's speed is close to bang-bang, as the paper's is (0.23 per metre against
# MPPI's 0.07 and 0.10), and on experiment 5 with three waypoints at equal steps, where MPPI's
# 19 040 samples per step (its largest budget here) drove 1.93 per metre against the NN sampler's
# 2.03. Before this recalibration (the budgets of the stage-6 default, K = 9536 at equal steps)
# MPPI had been the rougher there too (2.19).
#
# With the stage-6 default as the NN side (κ = 1/s, its runs at d814e82), MPPI had won experiment
# 1 as well (the NN sampler's 12.8 s against 10.4 s and 11.4 s). With the stage-3 default
# (the comparison as committed at aab887a, its NN runs in `data/default-stage3/`), the NN sampler
# had won experiment 1 (9.9 s), as today's does, and been the smoother on experiment 2: since stage 6
# the default ranks arrivals within a 2 s bin by path length, so it no longer races to the goal.

# %%
if not QUICK:
    wins = dict(zip(zip(WINS["experiment"], WINS["budget"], strict=True), WINS["winner"],
                    strict=True))
    assert (table["success_rate"] == 1.0).all() and (table["collisions"] == 0).all()
    assert all(w == ("MPPI" if n == "exp2-nn522" else "NN") for (n, _), w in wins.items()), wins
    smoother_mppi = set()  # (experiment, budget) where MPPI's controls are the smoother
    for name, g in table.groupby("experiment"):
        nn, ms = g.iloc[0], g.iloc[1:]
        smoother_mppi |= {(name, budget_of(r.planner)) for r in ms.itertuples()
                          if r.smoothness_per_m < nn.smoothness_per_m}
        if name == "exp4":
            assert (ms["path_len_m"] < nn.path_len_m).all()
    assert smoother_mppi == {("exp2-nn522", "equal-steps"), ("exp2-nn522", "equal-time"),
                             ("exp5-3wp", "equal-steps")}, smoother_mppi

# %% [markdown]
# Caveats, stated: every MPPI control step runs on one CPU thread of a shared 2-core machine
# (the NN sampler on two Taichi threads); equal-time's K rests on the calibration above (the NN's
# τ̄_a from its committed runs, MPPI's over one whole mission at each K, on the same CPU model but
# not at the same time: this machine's speed drifts by ±30 %; the load is stored beside each
# row); the τ̄_a column is what each run measured while it ran, not a like-for-like timing (at
# 38662c4 equal time's MPPI runs cost 0.24, 0.15, 0.14, 0.15 and 0.20 s per step on experiments
# 1, 2, 4 and 5 against the NN sampler's 0.19, 0.13, 0.16, 0.16 and 0.24 s: over ten seeds a
# mission costs other than the calibration's seed 0). MPPI
# was tuned per experiment on seeds 100–101 for the earliest arrival; the NN sampler's defaults
# were chosen by the fidelity study on experiments 1 and 2 against the paper's numbers, and it is
# not a minimum-time planner (arrivals ranked in 2 s bins, then by path length), so a shorter
# time to complete is what MPPI was tuned for and the NN sampler was not.

# %%
if QUICK:  # real properties at tiny K
    assert len(table) == (1 + len(BUDGETS)) * len(EXPERIMENTS)
    for name in EXPERIMENTS:
        for budget in BUDGETS:
            tr = MPPI[(name, budget)].trajectories
            for _, g in tr.groupby("seed"):
                assert np.all(np.abs(np.diff(g["a0"].dropna())) <= 0.05 + 1e-9)
                assert g["a1"].dropna().abs().max() <= 1.0
    s2, t2, _m2 = MPPI[("exp2-nn522", "equal-time")]
    assert (s2["collisions"] == 0).all()
    assert all(np.all(np.diff(g["x"]) > 0) for _, g in t2.groupby("seed"))
