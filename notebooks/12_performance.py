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
# # 12 · Performance: the paper's hyperparameters on a 2-core CPU
#
# The paper needs a Titan V for $n \cdot N_\text{restarts} \cdot H = 20480 \cdot 15 \cdot 200 =
# 61$ million rollout-steps per 0.1 s control step, and reports $\bar\tau_a = 0.034$–$0.036$ s
# without obstacles and $0.088$–$0.090$ s with 20 obstacle points (i7-7700K + Titan V).
#
# Two levers bring this to a 2-core CPU (see `nnsample.nn.kernels`, `nnsample.nn.tshc`):
#
# 1. **a fast kernel**: several candidates per thread (static lanes), call-free float32 math
#    (`nnsample.nn.fastmath`), `sin/cos(phi)` once per step shared by the model, the features and
#    the collision check, no `atan` (the identity $\cos(\varphi+\beta)/\cos\beta = \cos\varphi -
#    \tan\beta\sin\varphi$), each lane group's weights loaded once into locals, candidates drawn
#    on the device from the counter-based RNG (branch-free Box-Muller, 8 candidates at a time as
#    one AVX vector), one kernel launch per batch (it draws the candidates and rolls them out);
# 2. **exact early termination**: the incumbent's result is known first (rolled out once per
#    control step; afterwards the incumbent is the last batch's winner, whose key is known); when
#    it reaches the goal in arrival bin $b$ (bins of $q$ steps) no candidate needs to run past
#    the end of that bin, step $q(b+1) - 1$ (the default ranks the arrivals of one bin by path
#    length; under `reach_tie="index"` the bound is $q b - 1$, the bin's start), and a
#    candidate stops as soon as a conservative reachability bound (the speeds it can still reach,
#    rising from now and falling back to the goal speed) shows it cannot reach the goal in the
#    steps left. Since 7cf3fb0 a second exact bound prunes too: once a candidate's path so far
#    plus the straight line still to go to the goal's tolerance rounds to the incumbent's length
#    code or more, and it cannot reach before the incumbent's bin, it can at best tie, and a tie
#    keeps the incumbent (`cannot_win`, a kernel stage beside its twin). The result is identical
#    (tested: `tests/test_sampler.py::test_early_exit_changes_nothing`,
#    `tests/test_kernel_stages.py::test_cannot_win_is_exact_in_the_kernel`).
#
# Every kernel figure is stated as a ratio to the hand-vectorised C reference
# (`../shared/reference/roll_bench.c`, 8 samples per SIMD lane group, 2 threads) measured in the
# same run, because absolute figures drift by ±30 % on this shared machine.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %%
import argparse

import pandas as pd
from IPython.display import display

import nnsample as ns
from nnsample import notebook, plotting
from nnsample.experiments import bench, runner, store
from nnsample.nn.planner import NNPlanner
from nnsample.studies import paper

ctx = notebook.setup("12_performance", QUICK, OUT)
REPO, BASE, FIG_DIR, TAB_DIR, info = ctx.repo, ctx.base, ctx.fig_dir, ctx.tab_dir, ctx.info
BENCH = REPO / "data" / "bench"
print(info)

# %% [markdown]
# ## The benchmark data
#
# Full mode reads what `python -m nnsample bench all` (part of `make reproduce`) committed under
# `data/bench/`. Quick mode (CI) measures small configurations now, so the code paths run and the
# properties below are checked, but its numbers are not the paper-scale ones.

# %%
if QUICK:
    a = argparse.Namespace(n=2048, horizon=100, lanes=None, nn="522", reps=2, no_reference=True,
                           restarts=3, seeds=1, no_early_exit=False, max_steps=15, steps=5,
                           arch=None, threads=None)
    rows = []
    for m in (0, 20):
        a.obstacles = m
        rows += bench.kernel(a, info)
    kernel = pd.DataFrame(rows)
    closed = pd.DataFrame(bench.closed_loop(a, info, experiment="exp2-nn522", early_exit=True)
                          + bench.closed_loop(a, info, experiment="exp2-nn522", early_exit=False))
    scaling = None
    numpy_b = None
else:
    def _read(name: str) -> pd.DataFrame | None:
        f = BENCH / name
        if not f.exists():
            print(f"{f} is missing: run `python -m nnsample bench all` to measure it")
            return None
        return pd.read_csv(f)

    kernel, closed = _read("kernel.csv"), _read("closed_loop.csv")
    scaling, numpy_b = _read("scaling.csv"), _read("numpy.csv")

# %% [markdown]
# ## The kernel: rollout-steps per second, and the ratio to the C reference

# %%
if kernel is not None:
    cols = [c for c in ["device", "threads", "commit", "lanes", "n", "horizon", "obstacles",
                        "collision", "rollout_steps_per_s", "c_reference_steps_per_s", "ratio_to_c"]
            if c in kernel]
    display(kernel[cols])
    assert (kernel["rollout_steps_per_s"] > 0).all()
    # no early stop (the points are 10 km away), except that the swept check can stop a handful
    # of the random candidates: one that turns by ~2 rad in one step (> 150 km/h at full steering)
    # sees a far point's chord in the rotating vehicle frame cross the chassis (a conservative
    # false positive; 85 of 4.1 million rollout-steps in the committed run)
    full = kernel["n"] * kernel["horizon"]
    assert (kernel["rollout_steps"] <= full).all() and (kernel["rollout_steps"] >= 0.999 * full).all()

# %% [markdown]
# ## Closed loop: $\bar\tau_a$ and the work early termination saves
#
# `work_fraction` is the rollout-steps actually simulated per control step over the nominal
# $n \cdot N_\text{restarts} \cdot H$.

# %%
if closed is not None:
    cols = [c for c in ["experiment", "collision", "commit", "seed", "early_exit", "n", "steps", "success",
                        "tau_a_mean_s", "tau_a_median_s", "tau_a_max_s", "work_fraction", "device"]
            if c in closed]
    display(closed[cols])
    ee = closed[closed["early_exit"].astype(str) == "True"]
    ne = closed[closed["early_exit"].astype(str) == "False"]
    assert (closed["work_fraction"] <= 1.0 + 1e-12).all()
if closed is not None and len(ee) and len(ne):
    m = ee.merge(ne, on=["experiment", "seed"], suffixes=("", "_full"))
    assert (m["work_mean"] <= m["work_mean_full"]).all()
    print("early termination: work", (m["work_mean"] / m["work_mean_full"]).round(3).tolist(),
          "of the full search; tau_a", (m["tau_a_mean_s"] / m["tau_a_mean_s_full"]).round(3).tolist())

# %% [markdown]
# ## Where a control step's time goes: the profile
#
# `python -m nnsample bench profile --experiment NAME --max-steps 20` runs the first 20 control
# steps of an experiment at the paper's hyperparameters (its own network) and times every launch
# of the rollout kernel (`nnsample.experiments.profile`). Per step it splits $\tau_a$ into
#
# * **drawing** the $n$ candidates of each restart (timed apart, on a second engine of the same
#   kernels), and the **rollouts** (the rest of the kernel's time);
# * the **host**: Python, the obstacle upload, the warm start and the applied control.
#
# It also measures the **lane occupancy**: a group of $L$ candidates (the SIMD lanes of one
# thread) runs until its last lane stops, so the share of lane-steps doing live work is
# $\sum \text{steps} / \sum_\text{groups} L \max \text{steps}$. And it says **how each rollout
# ends**: at the goal, in a collision (an obstacle point or the virtual velocity constraint), pruned
# by the reachability tent before the batch's bound, cut at the bound (the end of the incumbent's
# arrival bin), or at the horizon. The committed profile (`data/bench/profile.csv`) was measured
# with the C reference's rate in the same run (`data/bench/profile_kernel.csv`, before and after),
# because this shared machine's speed drifts by up to 2× within an hour.

# %%
if QUICK:
    from nnsample.experiments import profile as prof

    rows = []
    for name in ("exp2-nn522", "exp5-3wp"):
        sc_p = ns.scenarios.get(name).with_(time_limit_s=0.5)
        cfg_p = ns.scenarios.nn_config(name, ns.PlannerConfig(n=2048, horizon=100, n_restarts=3))
        steps_p, launches_p = prof.profile(sc_p, cfg_p, seed=0)
        # every candidate of every launch ends one way; the occupancy is a share
        ends = launches_p[[f"n_{k}" for k in prof.ENDS]].sum(axis=1)
        assert (ends == launches_p["count"]).all()
        assert ((steps_p.lane_occupancy > 0) & (steps_p.lane_occupancy <= 1)).all()
        rows.append(dict(experiment=name, **prof.summary(steps_p)))
    profile_df = pd.DataFrame(rows)
    prof_kernel = None
else:
    profile_df, prof_kernel = _read("profile.csv"), _read("profile_kernel.csv")
if profile_df is not None:
    show = [c for c in ["experiment", "commit", "device", "nn", "lanes", "steps", "tau_a_mean_s",
                        "generate_share", "rollout_share", "host_share", "lane_occupancy",
                        "rollout_steps_per_s", "share_reached", "share_collided", "share_tent",
                        "share_bound", "share_horizon"] if c in profile_df]
    display(profile_df[show].round(3))
    assert (profile_df["kernel_share"] + profile_df["host_share"] - 1).abs().max() < 1e-9
if prof_kernel is not None:
    display(prof_kernel[["commit", "device", "rollout_steps_per_s", "c_reference_steps_per_s",
                         "ratio_to_c"]])

# %% [markdown]
# ## The roofline
#
# The kernel's float operations per rollout-step and lane, counted stage by stage from its source
# (`nnsample.experiments.roofline`; an FMA counts 2), against the CPU's peak: vector width × FMA
# units × 2 × clock × cores. The FMA units cannot be read from the CPU's flags; 2 is assumed, and
# an AMD Zen 4 (AVX-512) executes a 512-bit FMA as two 256-bit halves,
# which halves the peak. The bytes are those read from memory other than registers per
# rollout-step: none for NN-[5,2,2], whose 18 weights stay in registers; the weights (from L1)
# for the larger networks; 16 bytes per obstacle point checked.

# %%
from nnsample.experiments import roofline

peak = roofline.cpu_peak()
print("peak:", peak.describe())
roof = pd.DataFrame([dict(nn="-".join(map(str, layers)), points=pts, **roofline.ops_per_step(layers, pts))
                     for layers in [(5, 2, 2), (5, 10, 2), (5, 10, 10, 2)] for pts in (0, 10)])
display(roof)
if kernel is not None:
    k0 = kernel[(kernel["obstacles"] == 0) & (kernel["nn"].astype(str) == "522")]
    k0 = k0[k0["commit"] == k0["commit"].iloc[-1]] if len(k0) else k0  # the latest run
    if len(k0):
        best = k0.sort_values("rollout_steps_per_s").iloc[-1]
        share = roofline.share_of_peak(best["rollout_steps_per_s"], (5, 2, 2), peak)
        print(f"kernel, NN-[5,2,2] without points, {int(best['lanes'])} lanes: "
              f"{best['rollout_steps_per_s']:.3g} rollout-steps/s = {100 * share:.1f} % of the peak")
        assert 0 < share < 1
        if pd.notna(best.get("c_reference_steps_per_s")):
            # the reference's step is not ours (libm tanh/atan/sin/cos, no features, no tent), so
            # only its rate is comparable, not a share of the peak at our operation count
            print(f"C reference in the same run: {best['c_reference_steps_per_s']:.3g} rollout-steps/s")

# %% [markdown]
# ## The first plan waits for the compiler
#
# A first use compiles the rollout kernels (later runs load them from Taichi's offline cache, in
# seconds). `python -m nnsample bench compile [--fast-math]` compiles the default variant in fresh
# processes, each with an empty cache of its own, and compares the kernel's results on 4096 fixed
# random candidates, with and without obstacle points, element by element. nnsample runs Taichi
# with IEEE float32 and without its advanced optimisation passes (`nnsample.nn.runtime.
# TAICHI_OPTIONS`, since d814e82): the passes then change no result, to the last bit, and cost
# most of the compile time. Under Taichi's default fast math (`--fast-math`, nnsample's options
# until d814e82) the passes do change the float32 rounding, and so does the CPU LLVM compiles for
# (docs/reproducibility.md). Not in quick mode: the bench compiles the default kernel several
# times (minutes).

# %%
comp = None if QUICK else _read("compile.csv")
if comp is not None:
    display(comp[["commit", "device", "option", "reference", "cold_compile_s", "identical",
                  "differ_free_length", "differ_points_length"]])
    ieee = comp[comp["reference"] == "nnsample"]
    # with IEEE float32 the optimisation passes leave every result bit-identical
    assert len(ieee) >= 2 and ieee["identical"].astype(str).eq("True").all()

# %% [markdown]
# ## Our $\bar\tau_a$ beside the paper's, per experiment
#
# From the committed experiment runs (`data/<scenario>/summary.csv`, paper hyperparameters,
# 10 seeds; their wall times were taken while other runs shared the 2 cores, so they overstate
# τ̄_a) and, where measured, from `bench closed-loop` on the quiet machine (`bench_tau_a_s`: the
# early-exit rows of the latest commit per experiment, averaged over their seeds, with the swept
# collision check where there are obstacle points). The two machines differ: the paper's
# i7-7700K + Titan V against ours (below).

# %%
PAPER_TAU = {name: p["tau_a_mean_s"] for name, p in paper.PAPER.items()}
rows = []
for name, paper_tau in PAPER_TAU.items():
    d = REPO / "data" / name
    if QUICK or not (d / "summary.csv").exists():
        continue
    s, _traj, meta = store.load_run(d)
    rows.append(dict(experiment=name, paper_tau_a_s=paper_tau, ours_tau_a_s=s["tau_a_mean_s"].mean(),
                     ours_tau_a_median_s=s["tau_a_median_s"].mean(),
                     ratio=s["tau_a_mean_s"].mean() / paper_tau,
                     ours_machine=(meta.get("backend") or {}).get("device", "?"),
                     paper_machine="i7-7700K + Titan V"))
tau = pd.DataFrame(rows)
if len(tau) and closed is not None and not QUICK:
    q = closed[closed["early_exit"].astype(str) == "True"].copy()
    if "collision" not in q:  # rows measured before the swept check existed
        q["collision"] = "samples"
    q["collision"] = q["collision"].fillna("samples")
    # the check at the samples only gives the same result without obstacle points
    q = q[(q["collision"] == "swept") | (q["obstacle_points"] == 0)]
    # the latest commit's rows per experiment, averaged over their seeds
    latest = q.groupby("experiment")["commit"].last()
    q = q[q["commit"] == q["experiment"].map(latest)]
    tau["bench_tau_a_s"] = tau["experiment"].map(q.groupby("experiment")["tau_a_mean_s"].mean())
    tau["bench_commit"] = tau["experiment"].map(latest)
    tau["bench_ratio"] = tau["bench_tau_a_s"] / tau["paper_tau_a_s"]
display(tau)
if len(tau):
    fig = plotting.tau_comparison(tau)
    plotting.savefig(fig, "performance_tau", FIG_DIR)
    TAB_DIR.mkdir(parents=True, exist_ok=True)
    tau.to_csv(TAB_DIR / "performance_tau.csv", index=False)

# %% [markdown]
# ## Scaling: $\bar\tau_a$ against $n$, $H$, $N_\text{obstPts}$ and the network size
#
# The trends the paper reports (its Table III for the network size): more candidates, a longer
# horizon, more obstacle points and larger networks all cost time (measured over the first
# closed-loop steps of experiment 2).

# %%
if scaling is not None and len(scaling):
    display(scaling[["knob", "value", "tau_a_mean_s", "work_fraction"]])
    fig = plotting.scaling_figure(scaling)
    plotting.savefig(fig, "performance_scaling", FIG_DIR)
    for knob in ("n", "horizon", "obstacles"):
        s = scaling[scaling["knob"] == knob].sort_values("value")
        print(knob, "tau_a grows:", bool(s["tau_a_mean_s"].iloc[-1] > s["tau_a_mean_s"].iloc[0]))

# %% [markdown]
# ## Thousands of obstacle points at the cost of twenty
#
# Experiment 5 with $M$ points of its parking lot (`bench.lot_outline`): 20 are the paper's
# points; 100 sample the lot's outline (the kerb with the bay, and the wall opposite) evenly;
# from 312 on, the outline is sampled every 0.1 m and the neighbouring lots (the same lot
# repeated every 13 m along $x$ and 15 m along $y$) add the rest. The kernel's point grid
# (`nnsample.world.collision.point_grid`, whose docstring proves it exact) lets each lane check, per
# step, only the points near its own positions, each point once per lane group; the
# result is bit-identical to checking every point (`tests/test_prefilter.py`, and below in quick
# mode). `python -m nnsample bench scaling --obstacles 20,100,1000,5000 --rounds 3` measures the
# curve: whole missions at the paper's hyperparameters, the counts interleaved in one process so
# that the ratios to 20 points share the machine's state. The missions differ a little: from
# 100 points on the bay has walls on its sides (the paper's 20 points leave them open).

# %%
if QUICK:
    a = argparse.Namespace(n=512, horizon=200, lanes=None, nn="522", experiment="exp5-3wp",
                           seeds=1, rounds=1, max_steps=10, no_prefilter=False,
                           obstacles=[20, 1000], spacing=None)
    obst = pd.DataFrame(bench.obstacle_curve(a, info))
    # the grid is exact: the same closed loop as checking every point at every step
    sc5 = ns.scenarios.get("exp5-3wp").with_(obstacle_points=bench.lot_outline(1000),
                                             time_limit_s=1.0)
    cfg5 = ns.PlannerConfig(n=512, n_restarts=3)
    runs = [ns.simulate(sc5, NNPlanner(cfg5, tshc=ns.TSHC(cfg5, sc5.vehicle, point_cell=c)), seed=0)
            for c in (0.5, None)]
    cols5 = ["x", "y", "phi", "v", "a0", "a1", "plan_status", "plan_value", "work"]
    assert runs[0].steps[cols5].equals(runs[1].steps[cols5])
else:
    obst = _read("obstacle_scaling.csv")
    if obst is not None:  # the latest commit's curve
        obst = obst[obst["commit"] == obst["commit"].iloc[-1]]
if obst is not None and len(obst):
    show = [c for c in ["commit", "device", "prefilter", "value", "rounds", "steps", "solved",
                        "tau_a_mean_s", "tau_a_median_s", "tau_a_ratio", "work_mean"] if c in obst]
    display(obst[show])
    if not QUICK:  # whole missions: every one solved
        assert (obst["solved"] == obst["seeds"] * obst["rounds"]).all()
    fig = plotting.scaling_figure(obst, title="experiment 5 with M obstacle points of its lot: "
                                  "mean tau_a over whole missions (Taichi CPU)")
    plotting.savefig(fig, "performance_obstacles", FIG_DIR)
    for m, target in ((1000, 2.0), (5000, 4.0)):
        r = obst[obst["value"] == m]["tau_a_ratio"]
        if len(r):
            print(f"{m} points: tau_a {float(r.iloc[0]):.2f}x that with 20 (target <= {target}x)")

# %% [markdown]
# The CommonRoad scenes (notebook 16) with their obstacles' shapes and the road sampled every
# 1.9 m (the loader's default), 0.5 m and 0.1 m: `bench scaling --experiment
# commonroad:data/commonroad/NAME.xml --spacing 1.9,0.5,0.1 --rounds 2` (`obstacle_points`: the
# points perceived at the start: the road's points are static and go through the grid, the
# obstacles' move and go through the windows of `collision.moving_grid`).

# %%
crs = None if QUICK else _read("commonroad_scaling.csv")
if crs is not None and len(crs):
    crs = crs.drop_duplicates(["experiment", "value"], keep="last")  # each scene's latest run
    display(crs[[c for c in ["commit", "experiment", "value", "obstacle_points", "rounds", "steps",
                             "solved", "tau_a_mean_s", "tau_a_ratio"] if c in crs]])

# %% [markdown]
# **Where the time goes.** At 0.1 m the scenes' τ̄_a is 3.8–4.2× that at the loader's 1.9 m, above
# the 2× the target allows near 1000 points. The points the planner perceives are not the issue:
# the grid skips the far ones. The points that cost are those near the path, which every lane's
# chassis reaches within a step or two and no exact prefilter may skip. Along each scene's seed-0
# path (the committed run, re-perceived at each spacing: `bench.near_path_points`), the points
# within 4 m of the vehicle grow with the sampling density of the road edges and the shapes:
# the cost grows far less than they do.

# %%
near = pd.concat([bench.near_path_points(
    f"commonroad:data/commonroad/{scene}.xml", [1.9, 0.5, 0.1],
    store.load_run(REPO / "data" / f"commonroad-{scene}")[1].query("seed == 0"))
    for scene in (["ZAM_Tutorial-1_1_T-1"] if QUICK else
                  ["ZAM_Tutorial-1_1_T-1", "ZAM_Tutorial-1_2_T-1", "FRA_Anglet-1_1_T-1"])],
    ignore_index=True)
display(near.round(2))
(TAB_DIR / "bench").mkdir(parents=True, exist_ok=True)
ctx.save_table(near.round(4), "bench/commonroad_near_points.csv")
for _scene, g in near.groupby("experiment"):  # denser edges: more points the chassis can reach
    assert (g.sort_values("spacing", ascending=False)["within_radius_per_step"].diff().dropna() > 0).all()

# %% [markdown]
# ## The NumPy twin against the Taichi planner (same inputs, same run)

# %%
if numpy_b is not None:
    display(numpy_b)
