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
# # 10 · RRT baselines with OMPL
#
# The paper argues (experiment 1 section) that RRT struggles where the NN sampler does not: the
# nearest-neighbour step needs a distance metric, a Euclidean metric ignores the car's kinematics,
# a Dubins metric forbids reverse driving and assumes instantaneous steering changes, and RRT paths
# are jagged.  It gives no numbers.  This notebook gives them, with OMPL 2.0.1
# (`pip install 'nnsample[rrt]'`), behind the NN sampler's planning contract
# (`nnsample.baselines.rrt.plan(scenario, planner, space, config, seed)`):
#
# * geometric **RRT, RRT\*, RRTConnect** on **SE(2)** (Euclidean metric), **Dubins** (forward only)
#   and **Reeds–Shepp** (forward and reverse), turning radius (l_f + l_r)/tan δ_max = 2.98 m (the
#   rear axle of the paper's bicycle moves exactly like a Dubins/Reeds–Shepp car);
# * three **kinodynamic planners** that propagate the paper's own model (kinematic bicycle,
#   forward Euler at T_s, a ∈ [−1, 1]², steering-rate limit 0.05 per step, a[0] carried in the
#   state) towards the paper's goal tolerances, with no model mismatch: OMPL's **control RRT** and
#   **KPIECE1** (`ompl.control`; KPIECE1's grid is the (x, y) projection of the SE(2) part), and
#   **SST** (OMPL 2.0.1's bindings give `ompl.control.SST` no constructor, so it is OMPL's
#   `SST.cpp` transcribed to Python over the same state space, propagator, validity check and
#   goal; its nearest-neighbour queries are NumPy brute force, so its iterations cost more);
# * one **time budget** for the three: the control RRT's original budget of 30 000 iterations per
#   waypoint segment, measured in CPU seconds of this process on this machine (`W`), and for each
#   planner the number of iterations it runs in `W` at its tuned settings
#   (`data/rrt/kinodynamic_budget.csv`, from `python -m nnsample rrt --tune`; tuned on seeds
#   100–102 of experiments 1 and 5-2wp, disjoint from the reported seeds 0–9).  The runs count
#   iterations, so they are seeded and reproducible; the calibration itself is a timing of this
#   machine and would give other iteration budgets elsewhere (CPU time rather than wall time,
#   because the machine is shared with other jobs). The budget is the control RRT's own and does
#   not depend on the NN sampler's cost per control step, so the fidelity study's new defaults
#   (stages 6 and 8b, notebook 18) left it unchanged and the RRT runs were not rerun; the NN rows
#   below are today's default's runs;
# * validity = the project's collision check (chassis polygon, the 20 obstacle points), budgets in
#   iterations, OMPL's RNG seeded with seed + 1 (SST: NumPy's with the seed): every number below
#   is reproducible.  Every result is verified afterwards: the collision check at every Euler
#   step and the tolerances at each waypoint.
#
# Measured: success within the paper's tolerances, planning time to the first solution (wall clock,
# this machine, Python validity callbacks included), path length, cusps, the largest curvature
# against tan δ_max/(l_f + l_r), the steering rate a geometric path implies at 5 km/h against
# δ̇_max (a control step covers 0.14 m; changes at cusps, where the car stops, are not counted), and
# for trajectories with controls the jaggedness Σ|Δa[0]| + |Δa[1]| per metre.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %%
import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import Markdown, display

import nnsample as ns
from nnsample import notebook, plotting
from nnsample.baselines import rrt
from nnsample.experiments import rrt as rrt_exp
from nnsample.experiments import store
from nnsample.studies import rrt_claims
from nnsample.world import scenarios

warnings.filterwarnings("ignore", category=RuntimeWarning)


ctx = notebook.setup("10_rrt_baseline", QUICK, OUT)
ROOT = ctx.repo
DATA, FIGS = ctx.tab_dir, ctx.fig_dir  # full mode: the repository's data/ and figures/
if QUICK:
    CONFIG = rrt.RRTConfig(iterations=1500, rrtstar_iterations=40, control_iterations=400,
                           sst_iterations=150, kpiece_iterations=400)
    SEEDS, NN_SEEDS = 2, 1
else:
    CONFIG = rrt.RRTConfig()
    SEEDS, NN_SEEDS = 10, 10
print("quick" if QUICK else "full", "mode; outputs under", DATA, "and", FIGS)
print(CONFIG)

# %% [markdown]
# ## RRT runs
# Full mode reads the committed results under `data/rrt/<experiment>/` (written by
# `python -m nnsample rrt --experiment E --seeds 10`; the kinodynamic runs by
# `python -m nnsample rrt --experiment E --seeds 10 --planners control`, merged into the same
# store) and computes them only when absent.  The store is the one every planner's runs use:
# `run.json`, one record per planner, space and seed (`seeds/<planner>-<space>/seed_K.csv`, the
# path; `seed_K.json`, its summary row) and `summary.csv` rebuilt from them; `store.load_run`
# reads the summary and the paths back (`rrt_exp.paths` splits each record's group into planner
# and space).

# %%
RESULTS = {}
for exp in rrt.EXPERIMENTS:
    d = DATA / "rrt" / exp
    if not QUICK and (d / "summary.csv").exists():
        run = store.load_run(d)
        summary, paths = run.summary, rrt_exp.paths(run)
        origin = f"read from {d.relative_to(ROOT)}"
    else:
        summary, paths = rrt_exp.run_experiment(exp, seeds=SEEDS, config=CONFIG, out_dir=DATA)
        origin = "computed now"
    stored = store.load_run(d)  # the store holds what was run (or read)
    assert len(stored.summary) == len(summary) and len(stored.trajectories) == len(paths)
    assert (stored.summary[["planner", "space", "seed"]].to_numpy()
            == summary[["planner", "space", "seed"]].to_numpy()).all()
    RESULTS[exp] = (summary, paths)
    print(exp, origin, len(summary), "runs")

# %% [markdown]
# ## The NN sampler's closed-loop runs
# Read from the committed runs `data/<scenario>/` (`store.load_run`) when present; in quick mode
# `nnsample.simulate(..., PlannerConfig(n=512))` runs here.

# %%
NN, NN_ORIGIN = {}, {}
for exp in rrt.EXPERIMENTS:
    f = ROOT / "data" / exp
    if not QUICK and (f / "summary.csv").exists():
        NN[exp] = store.load_run(f).trajectories
        NN_ORIGIN[exp] = f"read from {f.relative_to(ROOT)}"
    elif QUICK:
        ns.init(arch="cpu")
        frames = []
        for k in range(NN_SEEDS):
            r = ns.simulate(scenarios.get(exp), ns.PlannerConfig(n=512), seed=k)
            df = r.steps[["t", "x", "y", "phi", "v", "a0", "a1", "waypoint"]].copy()
            df.insert(0, "seed", k)
            frames.append(df)
        NN[exp] = pd.concat(frames, ignore_index=True)
        NN_ORIGIN[exp] = f"simulated now, n = 512, {NN_SEEDS} seed(s)"
    else:
        NN_ORIGIN[exp] = f"absent: {f.relative_to(ROOT)} holds no runs, no NN rows"
    print(exp, "NN sampler:", NN_ORIGIN[exp])
# the NN sampler's closed loops measured as the RRT rows are
NN_ROWS = {exp: rrt_claims.nn_rows(NN.get(exp), scenarios.get(exp)) for exp in rrt.EXPERIMENTS}


# %% [markdown]
# ## Paths: one panel per planner and space, the NN sampler's trajectories beside them
# The panels share limits fitted to every path drawn (the NN sampler's closed loops included,
# which swing wider than the RRT paths: the planner's search space is bounded, the closed loop
# is not).

# %%
COMBOS = list(rrt.COMBINATIONS)
for exp in rrt.EXPERIMENTS:
    summary, paths = RESULTS[exp]
    nn_ok = NN_ROWS[exp].set_index("seed")["success"] if exp in NN else None
    fig = plotting.rrt_paths_figure(exp, summary, paths, scenarios.get(exp), COMBOS,
                                    nn=NN.get(exp), nn_success=nn_ok)
    plotting.savefig(fig, f"rrt_{exp}", FIGS)
    display(fig)

# %% [markdown]
# ## The measurements
# Per planner and space: success rate over the seeds, and medians over the *successful* runs
# (cusps and the curvature ratio also as the worst run).  NN-sampler rows: its closed-loop runs,
# measured from its applied controls (curvature |tan(δ_max a[0])|/tan δ_max, steering rate
# max |Δa[0]|/0.05); the control RRT likewise; geometric paths from their geometry.

# %%
TABLES = {}
for exp in rrt.EXPERIMENTS:
    agg = TABLES[exp] = rrt_claims.table(RESULTS[exp][0], NN_ROWS[exp])
    cols = ["planner", "space", "runs", "success_rate", "plan_time_s_median", "path_len_m_median",
            "cusps_median", "cusps_max", "max_curvature_ratio_max",
            "max_steer_rate_ratio_median", "max_slip_deg_max", "jaggedness_median",
            "jaggedness_median_all_runs"]
    print(f"\n{exp}")
    display(agg[cols].round(4))

# %% [markdown]
# ## The kinodynamic planners at one time budget
# The budget and each planner's tuned settings (`data/rrt/kinodynamic_budget.csv`): `W` =
# `time_budget_cpu_s` is the median CPU time of the control RRT's 30 000 iterations at its
# original settings (propagation step T_s, controls held 1–10 steps) on the tuning segments that
# used the whole budget; each planner's `iterations` is `W` times its iterations per CPU second at
# its chosen settings on the tuning segments the time limit stopped.  The tuning (stage 1:
# propagation step and control duration; stage 2: SST's selection radius — pruning radius half
# of it, OMPL's ratio — and pruning, KPIECE1's cell size) ran every setting for `W` CPU seconds
# per segment and ranks by successes, then the fraction of waypoints reached, then planning time;
# its runs are in `data/rrt/kinodynamic_tuning.csv` (one row per run, summarised below).  Quick
# mode reads the same committed tables (its own runs use small budgets).

# %%
BUDGET_F = ROOT / "data" / "rrt" / "kinodynamic_budget.csv"
TUNING_F = ROOT / "data" / "rrt" / "kinodynamic_tuning.csv"
BUDGET = pd.read_csv(BUDGET_F) if BUDGET_F.exists() else None
W = float(BUDGET.time_budget_cpu_s.iloc[0]) if BUDGET is not None else math.nan
if BUDGET is not None:
    assert rrt_exp.config_from_budget(BUDGET) == rrt.RRTConfig(), "defaults differ from the budget"
    display(BUDGET.round(4))
if TUNING_F.exists():
    TUNING = pd.read_csv(TUNING_F)
    keys = ["stage", "planner", "propagation_steps", "min_steps", "max_steps",
            "sst_selection_radius", "sst_prune", "kpiece_cell_m"]
    display(TUNING.groupby(keys, dropna=False, sort=False).agg(
        runs=("success", "size"), successes=("success", "sum"),
        waypoints_reached=("waypoints_reached", "sum"),
        plan_time_s_median=("plan_time_s", "median")).reset_index().round(3))

KINO_COLS = ["planner", "space", "runs", "success_rate", "plan_time_s_median",
             "iterations_median", "path_len_m_median", "max_steer_rate_ratio_median",
             "max_steer_rate_ratio_max", "max_curvature_ratio_max", "jaggedness_median"]
for exp in rrt.EXPERIMENTS:
    t = TABLES[exp]
    print(f"\n{exp}: kinodynamic planners (and the NN sampler)")
    display(t[t.space.isin(["control", "closed loop"])][KINO_COLS].round(4))
fig = plotting.rrt_kinodynamic_figure(TABLES, rrt.KINODYNAMIC_PLANNERS, W)
plotting.savefig(fig, "rrt_kinodynamic", FIGS)
display(fig)

# %% [markdown]
# ## Checks on the numbers (they hold in quick mode too)

# %%
for summary, paths in RESULTS.values():
    assert list(summary.columns) == rrt.SUMMARY_COLUMNS
    dub = summary[(summary.space == "dubins")]
    assert (dub.cusps.fillna(0) == 0).all(), "a Dubins path reversed"
    feas = summary[summary.space.isin(["dubins", "reedsshepp"]) & summary.success.astype(bool)]
    assert (feas.max_curvature_ratio <= 1 + 1e-6).all(), "a Dubins/RS path exceeded 1/R"
    ctl = paths[(paths.space == "control")]
    assert set(ctl.planner) == set(rrt.KINODYNAMIC_PLANNERS)
    for (planner, _), g in ctl.groupby(["planner", "seed"]):
        a0 = np.concatenate([[0.0], g["a0"].dropna().to_numpy()])
        assert np.max(np.abs(np.diff(a0))) <= 0.05 + 1e-9, f"{planner} broke the rate limit"
    ctl_s = summary[summary.space == "control"]
    assert (ctl_s.max_curvature_ratio <= 1 + 1e-9).all()
    assert (ctl_s.max_steer_rate_ratio <= 1 + 1e-9).all()
    ok = ctl_s[ctl_s.success.astype(bool)]
    assert (ok.reason == "all waypoints reached").all() and (ok.iterations > 0).all()
print("checks passed")

# %% [markdown]
# ## Which of the paper's claims hold
# `nnsample.studies.rrt_claims.claims` judges each claim on the tables above (re-run the
# notebook and the verdicts follow the numbers): one row per claim, its verdict, the evidence in
# words and the numbers it rests on; rendered below as paragraphs.

# %%
CLAIMS = rrt_claims.claims(TABLES, CONFIG, budget_cpu_s=math.nan if QUICK else W,
                           nn_origin=NN_ORIGIN)
display(CLAIMS[["claim", "verdict"]])
display(Markdown("\n\n".join(f"**{r.claim} — {r.verdict}.** {r.evidence}"
                             for r in CLAIMS.itertuples())))
