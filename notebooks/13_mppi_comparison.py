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
# # 13 MPPI: sampling control sequences instead of network parameters
#
# The paper samples 18 numbers per candidate (the parameters of NN-[5,2,2]) and compares itself
# with RRT only. MPPI (Williams et al. 2017), the standard sampling-based MPC of today, samples the
# control sequence itself: 2 × H = 400 numbers per candidate at H = 200. This notebook measures what
# the paper's dimensional argument buys, with the maintained library `pytorch-mppi` (0.9.1, CPU
# torch) behind the same planning contract and closed loop (`nnsample.baselines.mppi`):
#
# * the same plant (`nnsample.model.step`, float64 forward Euler at T_s = 0.1 s), the same
#   perception (`scenario.perceive`), waypoint switching (`features.reached`) and time limits;
# * MPPI's prediction model is the same bicycle in batched torch; its control is
#   u = [ρ, a1] ∈ [−1, 1]² with ρ the **steering rate** in units of the limit
#   (a0_h = clip(a0_{h−1} + 0.05 ρ_h, −1, 1)), so every sample respects the rate limit and bounds;
# * the perceived obstacle points are extrapolated at constant velocity over the horizon once per
#   step and checked against the chassis at every h;
# * cost: running w_goal · d_h · (1 − reached_h) + 10⁵ · collided_h, terminal w_T · d_H ·
#   (1 − reached_H), w_goal = 100, w_T = 1000, with d the squared norm of the normalised
#   EV-aligned deviations of the feature vector; *reached* (within the tolerances, collision-free)
#   and *collided* are absorbing flags of the rollout;
# * applied: MPPI's updated nominal U[0]; if its rollout collides, the lowest-cost collision-free
#   sample; if none is collision-free, the NN loop's fallback (hold steering, brake), flagged.
#
# **Budgets.** The NN sampler's nominal work is n · N_restarts · H = 20480 · 15 · 200 rollout-steps
# per control step, i.e. MPPI with K = 307200. The calibration below measures what one MPPI
# control step costs on this machine. *Equal-time* is set per experiment: the power of two K whose
# MPPI control step costs nearest the NN sampler's measured τ̄_a on that experiment. K = 307200 is
# far out of reach of this CPU (11–25 s per control step, extrapolated from the cost per
# rollout-step at K = 8192 below), so *equal-steps* is the largest K
# whose full protocol fitted the session's CPU time, K = 4096 (its share of the NN's rollout-steps
# is printed). On experiments 1 and 4 the two budgets give the same K, so one run serves both cells
# (`mppi.storage_budget`). Both, and every shortfall of the protocol, are stated in
# `data/mppi/<budget>/<scenario>/run.json` and printed below.
#
# **Cost evaluation.** `pytorch-mppi` calls the dynamics once per horizon step; the rollout costs
# (goal distance, reach and collision flags) are computed once per control step over the stored
# (K, H) rollouts in the terminal-cost hook, with a conservative nearest-point filter in front of
# the exact swept test (tested against the NumPy twin). The cost is the same function as the
# step-by-step definition above (tested), at a quarter of the first version's cost per step with
# obstacles.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Full mode reads the committed MPPI results `data/mppi/<budget>/<scenario>/` (made
# by `python -m nnsample run NAME --planner mppi --budget B`, 10 seeds, per-seed files, resumable)
# and the NN sampler's `data/<scenario>/`; it writes figures to `figures/mppi_*`. Quick mode
# (`NNSAMPLE_QUICK=1`, CI) runs a tiny K, 2 seeds and short time limits for both planners and
# writes everything under `NNSAMPLE_OUT` (a temporary folder if unset), never into tracked files.

# %%
import json
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from IPython.display import display

import nnsample as ns
from nnsample import metrics, notebook, plotting, runner, scenarios
from nnsample.baselines import mppi

torch.set_num_threads(1)

ctx = notebook.setup("13_mppi_comparison", QUICK, OUT)
REPO, BASE, FIG_DIR = ctx.repo, ctx.base, ctx.fig_dir
MPPI_DIR = (BASE / "data" / "mppi") if QUICK else (REPO / "data" / "mppi")
EXPERIMENTS = list(mppi.EXPERIMENTS)
# quick mode: both budgets would be the same tiny K, so only one is run
BUDGETS = ["equal-time"] if QUICK else ["equal-steps", "equal-time"]
QUICK_SEEDS, QUICK_LIMIT_S, QUICK_K = 2, 2.0, 64

print(f"QUICK={QUICK}  repo={REPO}  outputs under {BASE}  torch {torch.__version__}, "
      f"{torch.get_num_threads()} thread(s)")

# %% [markdown]
# ## Budget calibration: what one MPPI control step costs here
# Wall time of one control step against K at H = 200 on each experiment (the first step is
# discarded), measured with `mppi.calibrate` on the quiet 2-core machine; full mode shows the
# committed measurement (`data/mppi/calibration.csv`), quick mode re-measures two tiny K. Beside it,
# the NN sampler's τ̄_a from `python -m nnsample bench closed-loop` (paper hyperparameters, same
# machine, quiet). Full mode checks that `mppi.EQUAL_TIME_K` is the calibrated K nearest the NN's
# τ̄_a measured at the calibration's commit on every experiment (later, faster NN rows give MPPI
# more time than the NN takes, never less) (experiment 5 with 2 waypoints has the
# same obstacles and vehicle as with 3, and uses its calibration). Equal-steps' K = 4096 is 1.3 %
# of the NN sampler's nominal 307 200 rollouts per step.

# %%
if QUICK:
    calib = mppi.calibrate(Ks=(32, QUICK_K), steps=2)
else:
    calib = pd.read_csv(MPPI_DIR / "calibration.csv")
calib["share_of_nn_rollout_steps"] = calib["K"] / mppi.NN_NOMINAL_K
display(calib)
assert (calib["tau_a_mean_s"] > 0).all()
bench_file = REPO / "data" / "bench" / "closed_loop.csv"
if not QUICK and not bench_file.exists():
    raise FileNotFoundError(f"{bench_file} is missing: equal-time's K cannot be checked without "
                            "the NN sampler's measured tau_a (python -m nnsample bench closed-loop)")
if bench_file.exists():
    nn_tau = pd.read_csv(bench_file)
    nn_tau = nn_tau[nn_tau["early_exit"].astype(bool)]
    print("NN sampler (paper hyperparameters, Taichi CPU, 2 threads), this machine:")
    display(nn_tau[["experiment", "commit", "steps", "tau_a_mean_s", "tau_a_median_s",
                    "work_mean", "work_fraction"]])
    if not QUICK:  # equal-time's K: the calibrated power of two nearest the NN's tau_a, both
        # measured at the calibration's commit (the NN sampler got faster afterwards, which only
        # gives MPPI more time than the NN now takes: see the table above)
        at = nn_tau[nn_tau["commit"].astype(str).str.replace("+dirty", "", regex=False)
                    .isin(set(calib["commit"].astype(str)))]
        latest = at.groupby("experiment").tail(1).set_index("experiment")["tau_a_mean_s"]
        for name, K in mppi.EQUAL_TIME_K.items():
            ref = "exp5-3wp" if name == "exp5-2wp" else name  # same obstacles and vehicle
            c = calib[calib["scenario"] == ref]
            if c.empty or ref not in latest:
                raise ValueError(f"{name}: no MPPI calibration rows or NN tau_a for {ref!r} in "
                                 "data/mppi/calibration.csv / data/bench/closed_loop.csv")
            nearest = int(c.loc[(c["tau_a_mean_s"] - latest[ref]).abs().idxmin(), "K"])
            print(f"{name}: NN tau_a {latest[ref]:.3f} s -> equal-time K = {nearest}")
            assert nearest == K, (name, nearest, K)

# %% [markdown]
# **The NN default changed after this calibration** (the fidelity study of notebook 04: a
# virtual velocity constraint and arrival ranked in 2 s bins). The MPPI runs were not rerun for
# it: equal-time's K is pinned to the NN's τ̄_a at the calibration's commit, and the committed NN
# runs' τ̄_a, printed below beside that reference, is below it on every experiment (at 10 seeds,
# e379ffd: 0.13 s against 0.21 s on experiment 1, 0.024 s against 0.13 s on experiment 2), so
# "equal time" now gives MPPI 1.6–5.3x the time the NN takes per step: the comparison favours MPPI.
# The RRT baseline (notebook 10) has no per-step budget and is unaffected.

# %%
if not QUICK and bench_file.exists():
    now = {name: float(pd.read_csv(REPO / "data" / name / "summary.csv")["tau_a_mean_s"].mean())
           for name in mppi.EQUAL_TIME_K}
    cmp_tau = pd.DataFrame([dict(experiment=n, nn_tau_a_at_calibration_s=latest[
        "exp5-3wp" if n == "exp5-2wp" else n], nn_tau_a_committed_runs_s=t) for n, t in now.items()])
    cmp_tau["mppi_gets_at_least_nn_time"] = (cmp_tau["nn_tau_a_committed_runs_s"]
                                             <= cmp_tau["nn_tau_a_at_calibration_s"] * 1.10)
    display(cmp_tau)

# %% [markdown]
# ## Tuning sweep (experiments 1 and 5 only)
# Temperature λ ∈ {1, 10} and steering-rate noise σ_ρ ∈ {0.3, 1} (σ_a1 = 0.5) on experiment 1 and
# 5 (3 waypoints), seed 0, at K = 2048 (experiment 5's equal-time K) with the time limit capped at
# 30 s (`mppi.sweep`); the rule (`mppi.pick`): most missions solved, then fewest collisions, most
# waypoints reached, shortest total time, smallest final distance to the active waypoint.
# Experiments 2 and 4 and the other seeds are never used for tuning. The pick is `MPPIConfig`'s
# default, used for every committed run.
#
# Earlier sweeps are kept beside it, each with what it showed:
# * `sweep_w_goal_1.csv` (w_goal = 1, w_T = 10, collision penalty 10³, λ ∈ {0.1, 1}): MPPI's own
#   control-cost term λ Σ U Σ⁻¹ ε (order λ · 2H per sequence) outweighed the state cost, and on
#   experiment 5 the car drove 220–260 m in 20 s; the state-cost weights were then raised by 100 so
#   that the mission dominates;
# * `sweep_k256.csv` (K = 256, 15 s): did not discriminate, every setting failed both missions with
#   the same waypoint count;
# * `sweep_k1024.csv` (K = 1024, 30 s, the first cost evaluation step by step): picked σ_ρ = 0.3 on
#   experiment 5's waypoint count, with no mission solved. At K = 2048, σ_ρ = 1 solves experiment 1
#   and also reaches 2 of experiment 5's waypoints, so the pick moved to σ_ρ = 1.

# %%
if QUICK:
    sweep = mppi.sweep(MPPI_DIR / "sweep.csv", K=QUICK_K, time_limit_s=QUICK_LIMIT_S,
                       grid=dict(lambda_=(1.0, 10.0), sigma_rate=(1.0,)))
else:
    first = MPPI_DIR / "sweep_w_goal_1.csv"
    if first.exists():
        print("first sweep (w_goal = 1, w_T = 10, penalty 1e3):")
        display(pd.read_csv(first))
    sweep = pd.read_csv(MPPI_DIR / "sweep.csv")
display(sweep)
picked = mppi.pick(sweep)
print("picked:", picked)
keys = ["success", "collisions", "waypoints_reached", "sim_time_s"]
per_setting = sweep.groupby(["lambda_", "sigma_rate"])[keys].sum()
if len(per_setting.drop_duplicates()) == 1:
    print("the sweep did not discriminate: every setting scored the same on the rule "
          f"({per_setting.iloc[0].to_dict()}), so the pick is the grid's first setting")
assert picked["lambda_"] in set(sweep["lambda_"]) and picked["sigma_rate"] in set(sweep["sigma_rate"])
if not QUICK:  # the committed runs use the pick
    assert (mppi.MPPIConfig().lambda_, mppi.MPPIConfig().sigma_rate) == (picked["lambda_"],
                                                                         picked["sigma_rate"])

# %% [markdown]
# ## Results: both planners, same missions

# %%
NN_LABEL = "NN sampler"


def nn_results(name: str, seeds: list[int], cap_s: float) -> tuple[pd.DataFrame, pd.DataFrame, str]:
    """The NN sampler's committed results, or fresh n = 512 runs when there are none; a mission
    counts as solved only within MPPI's time limit ``cap_s`` (the same for both planners)."""
    d = REPO / "data" / name
    if not QUICK and (d / "summary.csv").exists() and (d / "trajectories.csv").exists():
        run = json.loads((d / "run.json").read_text()) if (d / "run.json").exists() else {}
        n = (run.get("settings", {}).get("config") or {}).get("n", "?")
        s = pd.read_csv(d / "summary.csv")
        s = s[s["seed"].isin(seeds)].reset_index(drop=True)  # the seeds MPPI ran
        s["success"] = s["success"].astype(bool) & (s["sim_time_s"] <= cap_s + 1e-9)
        tr = pd.read_csv(d / "trajectories.csv")
        return s, tr[tr["seed"].isin(seeds)], f"n={n}"
    sc = scenarios.get(name)
    sc = sc.with_(time_limit_s=min(sc.time_limit_s, cap_s))
    rows, trajs = [], []
    for k in seeds:
        r = ns.simulate(sc, ns.PlannerConfig(n=512), seed=k)
        rows.append(metrics.summarize(r))
        t = r.steps.copy()
        t.insert(0, "seed", k)
        trajs.append(t)
    return pd.DataFrame(rows), pd.concat(trajs, ignore_index=True), "n=512 (fresh)"


def mppi_results(name: str, budget: str) -> tuple[pd.DataFrame, pd.DataFrame, dict] | None:
    if QUICK:
        cfg = mppi.MPPIConfig(K=QUICK_K, budget=budget, **picked)
        runner.run_experiment(name, seeds=QUICK_SEEDS, quick=True, planner="mppi", config=cfg,
                              out=MPPI_DIR / mppi.storage_budget(budget, name, QUICK),
                              time_limit_s=QUICK_LIMIT_S, progress=False)
    d = MPPI_DIR / mppi.storage_budget(budget, name, QUICK) / name
    if not (d / "summary.csv").exists():
        return None
    meta = json.loads((d / "run.json").read_text())
    if not QUICK:  # the stored run is the one this code and these budgets define
        K = mppi.resolve_budget(budget, scenario=name)[1]
        cfg = meta["settings"]["config"]
        want = mppi.MPPIConfig(K=K)
        assert meta["settings"]["K"] == K, (name, budget, meta["settings"]["K"], K)
        assert (cfg["lambda_"], cfg["sigma_rate"], cfg["sigma_a1"], cfg["w_goal"]) == (
            want.lambda_, want.sigma_rate, want.sigma_a1, want.w_goal), (name, budget, cfg)
    return pd.read_csv(d / "summary.csv"), pd.read_csv(d / "trajectories.csv"), meta


def smoothness(summary: pd.DataFrame, traj: pd.DataFrame) -> pd.Series:
    if "smoothness_per_m" in summary:
        return summary["smoothness_per_m"]
    out = []
    for _, g in traj.groupby("seed"):
        plen = metrics.path_length(g["x"].to_numpy(), g["y"].to_numpy())
        out.append(metrics.jaggedness(g["a0"].to_numpy(), g["a1"].to_numpy(), plen))
    return pd.Series(out)


def row(planner: str, summary: pd.DataFrame, traj: pd.DataFrame) -> dict:
    ok = summary["success"].astype(bool)
    return dict(planner=planner, seeds=len(summary), success_rate=float(ok.mean()),
                path_len_m=float(summary["path_len_m"].mean()),
                time_to_complete_s=float(summary.loc[ok, "sim_time_s"].mean()) if ok.any()
                else np.nan,
                collisions=int(summary["collisions"].sum()),
                fallbacks=int(summary["fallbacks"].sum()),
                smoothness_per_m=float(smoothness(summary, traj).mean()),
                tau_a_mean_s=float(summary["tau_a_mean_s"].mean()))


table, settings = [], {}
for name in EXPERIMENTS:
    sc = scenarios.get(name)
    results = {}
    for budget in BUDGETS:
        r = mppi_results(name, budget)
        if r is not None:
            results[budget] = r
    if not results:
        print(f"{name}: no MPPI results")
        continue
    seeds = sorted(set().union(*(set(r[0]["seed"]) for r in results.values())))
    cap = min(r[2]["settings"]["time_limit_s"] for r in results.values())
    nn_sum, nn_traj, nn_tag = nn_results(name, seeds, cap)
    table.append(dict(experiment=name, **row(f"{NN_LABEL} ({nn_tag})", nn_sum, nn_traj)))
    colors = {"equal-steps": "tab:red", "equal-time": "tab:orange"}
    drawn = [(f"{NN_LABEL} ({nn_tag})", nn_traj, "tab:blue", "-")]
    for budget, (s, tr, meta) in results.items():
        K = meta["settings"]["K"]
        settings[(name, budget)] = dict(K=K, seeds=len(s), time_limit_s=meta["settings"]
                                        ["time_limit_s"], threads=meta["threads"])
        shared = mppi.storage_budget(budget, name, QUICK) != budget
        tag = f"MPPI {budget} (K={K}{'; the equal-time run' if shared else ''})"
        table.append(dict(experiment=name, **row(tag, s, tr)))
        if shared:  # the same run: drawn once, as equal-time
            continue
        drawn.append((f"MPPI {budget} (K={K})", tr, colors[budget], "--"))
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
# ## Where each method wins (computed from the table)
# Per experiment: higher success rate wins; at equal success, fewer collisions, then the shorter
# time to complete; smoothness (Σ|Δa| per metre) and τ̄_a are reported beside it.

# %%
lines = []
for name, g in table.groupby("experiment", sort=False):
    nn = g[g["planner"].str.startswith(NN_LABEL)].iloc[0]
    for _, m in g[g["planner"].str.startswith("MPPI")].iterrows():
        key_nn = (-nn.success_rate, nn.collisions, np.nan_to_num(nn.time_to_complete_s, nan=1e9))
        key_m = (-m.success_rate, m.collisions, np.nan_to_num(m.time_to_complete_s, nan=1e9))
        win = "NN sampler wins" if key_nn < key_m else ("MPPI wins" if key_m < key_nn else
                                                         "neither wins (tie)")
        smooth = "NN" if nn.smoothness_per_m < m.smoothness_per_m else "MPPI"
        lines.append(
            f"{name}, {m.planner}: {win} — success {nn.success_rate:.0%} (NN) vs "
            f"{m.success_rate:.0%} (MPPI), collisions {nn.collisions} vs {m.collisions}, time "
            f"to complete {nn.time_to_complete_s:.1f} s vs {m.time_to_complete_s:.1f} s, path "
            f"{nn.path_len_m:.1f} m vs {m.path_len_m:.1f} m; smoother: {smooth} "
            f"({nn.smoothness_per_m:.3f} vs {m.smoothness_per_m:.3f} per m); tau_a "
            f"{nn.tau_a_mean_s:.3f} s vs {m.tau_a_mean_s:.3f} s.")
print("\n".join(lines))

# %% [markdown]
# Caveats, stated: every MPPI control step here runs on one CPU thread of a shared 2-core
# machine, so K is orders of magnitude below the NN sampler's nominal 307200 (see the
# calibration); the seeds and time limits actually run are in the settings table above (the
# run.json files). The τ̄_a column is what each run measured while it ran, and the committed runs
# shared the machine with other jobs (the NN runs with other NN runs, the MPPI runs two at a time),
# so it is not a like-for-like timing: "equal time" rests on the quiet-machine calibration above.
# A different cost design (e.g. time-optimal or reach-set costs) could change MPPI's numbers; the
# cost used here expresses the same mission as the NN sampler's ranking (distance in the
# normalised feature deviations, collisions excluded, reaching within tolerance rewarded), tuned
# only on experiments 1 and 5.

# %%
if QUICK:  # real properties at tiny K
    assert len(table) == (1 + len(BUDGETS)) * len(EXPERIMENTS)
    for name in EXPERIMENTS:
        for budget in BUDGETS:
            tr = pd.read_csv(MPPI_DIR / budget / name / "trajectories.csv")
            for _, g in tr.groupby("seed"):
                assert np.all(np.abs(np.diff(g["a0"].dropna())) <= 0.05 + 1e-9)
                assert g["a1"].dropna().abs().max() <= 1.0
    s2 = pd.read_csv(MPPI_DIR / "equal-time" / "exp2-nn522" / "summary.csv")
    t2 = pd.read_csv(MPPI_DIR / "equal-time" / "exp2-nn522" / "trajectories.csv")
    assert (s2["collisions"] == 0).all()
    assert all(np.all(np.diff(g["x"]) > 0) for _, g in t2.groupby("seed"))
