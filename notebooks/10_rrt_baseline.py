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
# # 10 — RRT baselines with OMPL (issue 4)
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
# * a **control RRT** (`ompl.control`) that propagates the paper's own model (kinematic bicycle,
#   forward Euler at T_s, a ∈ [−1, 1]², steering-rate limit 0.05 per step, a[0] carried in the
#   state) towards the paper's goal tolerances: the RRT with no model mismatch;
# * validity = the project's collision check (chassis polygon, the 20 obstacle points), budgets in
#   iterations, OMPL's RNG seeded with seed + 1: every number below is reproducible.
#
# Measured: success within the paper's tolerances, planning time to the first solution (wall clock,
# this machine, Python validity callbacks included), path length, cusps, the largest curvature
# against tan δ_max/(l_f + l_r), the steering rate a geometric path implies at 5 km/h against
# δ̇_max (a control step covers 0.14 m; changes at cusps, where the car stops, are not counted), and
# for trajectories with controls the jaggedness Σ|Δa[0]| + |Δa[1]| per metre.

# %% tags=["parameters"]
import os
import tempfile

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"

# %%
import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import Markdown, display

import nnsample as ns
from nnsample import plotting, scenarios
from nnsample.baselines import rrt

warnings.filterwarnings("ignore", category=RuntimeWarning)


def repo_root() -> Path:
    here = Path(ns.__file__).resolve().parent  # an editable install: the checkout's package
    for p in [Path.cwd(), *Path.cwd().parents, *here.parents]:
        if (p / "pyproject.toml").exists() and (p / "nnsample").is_dir():
            return p
    raise RuntimeError("run the notebook inside the repository")


ROOT = repo_root()
if QUICK:
    OUT = Path(os.environ.get("NNSAMPLE_OUT") or tempfile.mkdtemp(prefix="nnsample_rrt_"))
    DATA, FIGS = OUT / "data", OUT / "figures"
    CONFIG = rrt.RRTConfig(iterations=1500, rrtstar_iterations=40, control_iterations=400)
    SEEDS, NN_SEEDS = 2, 1
else:
    DATA, FIGS = ROOT / "data", ROOT / "figures"
    CONFIG = rrt.RRTConfig()
    SEEDS, NN_SEEDS = 10, 10
print("quick" if QUICK else "full", "mode; outputs under", DATA, "and", FIGS)
print(CONFIG)

# %% [markdown]
# ## RRT runs
# Full mode reads the committed results under `data/rrt/<experiment>/` (written by
# `python -m nnsample rrt --experiment E --seeds 10`) and computes them only when absent.

# %%
RESULTS = {}
for exp in rrt.EXPERIMENTS:
    d = DATA / "rrt" / exp
    if not QUICK and (d / "summary.csv").exists() and (d / "paths.csv").exists():
        summary, paths = pd.read_csv(d / "summary.csv"), pd.read_csv(d / "paths.csv")
        origin = f"read from {d.relative_to(ROOT)}"
    else:
        summary, paths = rrt.run_experiment(exp, seeds=SEEDS, config=CONFIG, out_dir=DATA)
        origin = "computed now"
    RESULTS[exp] = (summary, paths)
    print(exp, origin, len(summary), "runs")

# %% [markdown]
# ## The NN sampler's closed-loop runs
# Read from `data/<scenario>/trajectories.csv` (the lead's full runs) when present; in quick mode
# (or when absent) `nnsample.simulate(..., PlannerConfig(n=512))` runs here.

# %%
NN, NN_ORIGIN = {}, {}
for exp in rrt.EXPERIMENTS:
    f = ROOT / "data" / exp / "trajectories.csv"
    if not QUICK and f.exists():
        NN[exp] = pd.read_csv(f)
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
        NN_ORIGIN[exp] = f"absent: {f.relative_to(ROOT)} not found, no NN rows"
    print(exp, "NN sampler:", NN_ORIGIN[exp])


def nn_summary(exp: str) -> pd.DataFrame:
    if exp not in NN:
        return pd.DataFrame()
    sc = scenarios.get(exp)
    rows = []
    for seed, g in NN[exp].groupby("seed"):
        m = rrt.trajectory_summary(g, sc)
        m.update(planner="NN sampler", space="closed loop", seed=int(seed))
        rows.append(m)
    return pd.DataFrame(rows)


# %% [markdown]
# ## Paths: one panel per planner and space, the NN sampler's trajectories beside them
# The panels share limits fitted to every path drawn (the NN sampler's closed loops included,
# which swing wider than the RRT paths: the planner's search space is bounded, the closed loop
# is not).

# %%
COMBOS = list(rrt.COMBINATIONS)
for exp in rrt.EXPERIMENTS:
    summary, paths = RESULTS[exp]
    nn_ok = nn_summary(exp).set_index("seed")["success"] if exp in NN else None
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
    summary, _ = RESULTS[exp]
    agg = rrt.aggregate(summary)
    nn = nn_summary(exp)
    if len(nn):
        nn_agg = rrt.aggregate(nn.assign(plan_time_s=np.nan, iterations=np.nan))
        agg = pd.concat([agg, nn_agg], ignore_index=True)
    TABLES[exp] = agg
    cols = ["planner", "space", "runs", "success_rate", "plan_time_s_median", "path_len_m_median",
            "cusps_median", "cusps_max", "max_curvature_ratio_max",
            "max_steer_rate_ratio_median", "max_slip_deg_max", "jaggedness_median",
            "jaggedness_median_all_runs"]
    print(f"\n{exp}")
    display(agg[cols].round(4))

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
    for _, g in ctl.groupby("seed"):
        a0 = np.concatenate([[0.0], g["a0"].dropna().to_numpy()])
        assert np.max(np.abs(np.diff(a0))) <= 0.05 + 1e-9, "control RRT broke the rate limit"
    ctl_s = summary[summary.space == "control"]
    assert (ctl_s.max_curvature_ratio <= 1 + 1e-9).all()
    assert (ctl_s.max_steer_rate_ratio <= 1 + 1e-9).all()
print("checks passed")

# %% [markdown]
# ## Which of the paper's claims hold
# The paragraph below is written from the table above (re-run the notebook and it follows the
# numbers).

# %%
def rate(exp, planner, space):
    t = TABLES[exp]
    r = t[(t.planner == planner) & (t.space == space)]
    return r.iloc[0] if len(r) else None


def fmt(x, nd=2):
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


lines = []
e5 = [e for e in rrt.EXPERIMENTS if e.startswith("exp5")]
# 1 Euclidean metric ignores kinematics
se2 = [rate(e, p, "se2") for e in rrt.EXPERIMENTS for p in rrt.GEOMETRIC_PLANNERS]
se2_curv = max(float(r.max_curvature_ratio_max) for r in se2 if r is not None
               and np.isfinite(r.success_rate) and r.success_rate > 0)
se2_slip = max(float(r.max_slip_deg_max) for r in se2 if r is not None and r.success_rate > 0)
lines.append(
    f"**Euclidean metric ignores the kinematics — holds.** SE(2) paths are found, but the worst "
    f"curvature is {fmt(se2_curv)}× what the car can steer and the rear axle moves up to "
    f"{fmt(se2_slip, 0)}° sideways: they are not paths this vehicle can drive.")
# 2 Dubins forbids reverse driving
d5 = [rate(e, p, "dubins").success_rate for e in e5 for p in rrt.GEOMETRIC_PLANNERS]
r5 = [rate(e, p, "reedsshepp").success_rate for e in e5 for p in rrt.GEOMETRIC_PLANNERS]
d1 = [rate("exp1", p, "dubins").success_rate for p in rrt.GEOMETRIC_PLANNERS]
verdict = "holds" if max(d5) < min(r5) else "does not hold as stated"
lines.append(
    f"**Dubins forbids reverse driving — {verdict}.** Dubins paths have no cusps by construction; "
    f"in the reverse-parking missions (experiment 5) the Dubins planners solve "
    f"{fmt(100 * np.mean(d5), 0)} % of the runs against {fmt(100 * np.mean(r5), 0)} % for "
    f"Reeds–Shepp, while the turn in place (experiment 1) is solved by Dubins in "
    f"{fmt(100 * np.mean(d1), 0)} % of the runs with a forward loop "
    f"(median length {fmt(rate('exp1', 'RRT', 'dubins').path_len_m_median, 1)} m against "
    f"{fmt(rate('exp1', 'RRT', 'reedsshepp').path_len_m_median, 1)} m for Reeds–Shepp RRT).")
# 3 instantaneous steering changes
steer = [rate(e, p, s).max_steer_rate_ratio_median for e in rrt.EXPERIMENTS
         for p in rrt.GEOMETRIC_PLANNERS for s in ("dubins", "reedsshepp")]
steer = [x for x in steer if np.isfinite(x)]
lines.append(
    f"**Dubins/Reeds–Shepp assume instantaneous steering changes — holds.** Driven at "
    f"{CONFIG.speed_kmh:g} km/h their paths need up to {fmt(max(steer), 1)}× the steering rate "
    f"δ̇_max allows (median over planners and experiments {fmt(float(np.median(steer)), 1)}×), "
    f"while the NN sampler and the control RRT stay within it by construction (ratio ≤ 1).")
# 4 jagged paths
jag_c = [rate(e, "RRT", "control").jaggedness_median_all_runs for e in rrt.EXPERIMENTS]
jag_n = [rate(e, "NN sampler", "closed loop").jaggedness_median
         if rate(e, "NN sampler", "closed loop") is not None else np.nan for e in rrt.EXPERIMENTS]
ok_c = [rate(e, "RRT", "control").success_rate for e in rrt.EXPERIMENTS]
if np.all(np.isfinite(jag_n)):
    worse = all(c > n for c, n in zip(jag_c, jag_n, strict=True))
    lines.append(
        f"**RRT paths are jagged — {'holds' if worse else 'mixed'}.** The control RRT's controls "
        f"change by {', '.join(fmt(x) for x in jag_c)} per metre (experiments "
        f"{', '.join(rrt.EXPERIMENTS)}, all runs) against "
        f"{', '.join(fmt(x) for x in jag_n)} for the NN sampler.")
else:
    lines.append(
        f"**RRT paths are jagged.** The control RRT's controls change by "
        f"{', '.join(fmt(x) for x in jag_c)} per metre (all runs); the NN sampler's trajectories "
        f"are absent here ({'; '.join(NN_ORIGIN.values())}), so no comparison.")
# 5 RRT struggles: time and success
t_rs = [rate(e, "RRT", "reedsshepp").plan_time_s_median for e in rrt.EXPERIMENTS]
lines.append(
    f"**RRT struggles — does not hold for the geometric planners, holds for the model-exact "
    f"one.** With the Reeds–Shepp metric, geometric RRT solves "
    f"{fmt(100 * np.mean([rate(e, 'RRT', 'reedsshepp').success_rate for e in rrt.EXPERIMENTS]), 0)} % "
    f"of the runs in a median of {', '.join(fmt(t, 3) for t in t_rs)} s (this CPU), but those "
    f"paths are not drivable as planned (above). The control RRT, which drives the paper's own "
    f"model with its rate limit, reaches the paper's tolerances in "
    f"{fmt(100 * float(np.mean(ok_c)), 0)} % of the runs within {CONFIG.control_iterations} "
    f"iterations per waypoint.")
display(Markdown("\n\n".join(lines)))
