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
# # 16 · CommonRoad scenes: real roads and recorded traffic
#
# The paper's five experiments are hand-made. Here the NN sampler (and its MPPI peer) drive
# three scenes of the CommonRoad benchmark (`data/commonroad/`, BSD licence beside them), read
# with the format's own library `commonroad-io` (`ns.scenarios.from_commonroad(path)`, or
# `python -m nnsample run commonroad:FILE[:PROBLEM] --planner nn|mppi`):
# two tutorial roads (`ZAM_Tutorial-1_1_T-1`: a three-lane road and a car that changes into the
# EV's lane behind it; `-1_2`: the same plus a car ahead and a parked car) and an urban
# intersection (`FRA_Anglet-1_1_T-1`, 8 recorded road users, among them a motorcycle closing in
# from behind).
#
# How a scene becomes a scenario (`nnsample.world.commonroad`, where each choice is documented):
#
# * **the world**: every obstacle's shape (rectangle, polygon, circle, shape group) is sampled
#   along its boundary, vertices kept, edges split to at most 1.9 m (under the 2 m chassis
#   width), and perceived at each control step as 4-D points (x, y, heading, speed) on the
#   obstacle's *recorded* state at that time; the planner extrapolates them at constant velocity,
#   as in the paper. The road is the union of the lanelet polygons; its boundary is sampled at
#   the same spacing, and the points within `road_range` = 30 m of the EV are perceived;
# * **the problem**: the planning problem's initial state is the start; the goal region becomes
#   the one internal waypoint and its tolerances, chosen so that the waypoint is reachable
#   whenever the region is (`nnsample.world.commonroad_goal`):
#
#   | goal part | waypoint, tolerance, rule |
#   | --- | --- |
#   | position (shape, shape group, lanelet) | on the reference path of `commonroad-route-planner` (the lanes followed from the start where it finds no route, said in the notes), at the admissible point nearest to where the start would be, at its initial speed, when the goal's time window opens; admissible: the tolerance box ξ × η at every heading the orientation tolerance accepts lies inside one goal member shrunk by 1 cm, so reaching the box implies `is_reached`'s position test (ξ, η shrink together where no full box fits) |
#   | orientation interval | its middle, tolerance its half-width (the whole interval); none: the path's direction, ±10° |
#   | velocity interval | its middle, tolerance its half-width; none: the start's speed, ±5 km/h |
#   | velocity [lo ≤ 0, 0] (a standstill) | waypoint speed 0 ± 5 km/h, and the closed loop brakes at the vehicle's limit, steering held, once the state where that brake ends lies in the goal's position and orientation set (step rows `plan_status = "standstill"`); the step that reaches rest lands exactly on v = 0 |
#   | no position (`FRA_Anglet`: only a time interval) | the point the start reaches along the lanes at its initial speed by the middle of the time interval, heading the lane's direction |
#
#   In the two ZAM scenes the start lies inside the goal lanelet, whose orientation interval is
#   ±1 rad: the waypoint is (92, 0) m, where the start is at 22 m/s when the window opens, with
#   φ tolerance 1 rad (before issue 31 it was the lanelet's centre, 99.5 m, with the paper's 10°);
# * **success** is CommonRoad's own test, `GoalRegion.is_reached` (time interval included): the
#   run ends at the first state it accepts, or fails when the interval has passed;
# * **time**: `dt` comes from the scenario (0.1 s in all three, equal to T_s; for other `dt` the
#   obstacles are interpolated between their recorded steps);
# * **verification** against the real shapes over time, not the points, with
#   `commonroad-drivability-checker`: its collision checker of the scenario at every time step,
#   the shapes at sub-steps between them (no point of EV or obstacle moving more than 5 cm), and
#   whether the chassis stays inside its road polygon.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Full mode reads the committed runs `data/commonroad-<scene>/` (NN sampler, paper
# hyperparameters) and `data/mppi/equal-steps/commonroad-<scene>/` (MPPI, K = 4096; the
# equal-time budget is calibrated for the paper's experiments only), and writes figures to
# `figures/commonroad_*`, `data/commonroad_results.csv` and `data/commonroad_verification.csv`.
# Quick mode (`NNSAMPLE_QUICK=1`, CI)
# runs one scene, two NN seeds at n = 512 and one MPPI seed at its quick K, under
# `NNSAMPLE_OUT`, never into tracked files.

# %%
import numpy as np
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.experiments import runner, store
from nnsample.studies import commonroad as commonroad_study
from nnsample.world import scenarios, verify

ctx = notebook.setup("16_commonroad", QUICK, OUT)
FIG_DIR, REPO = ctx.fig_dir, ctx.repo
print(ctx.banner())

FILES = ["ZAM_Tutorial-1_1_T-1", "ZAM_Tutorial-1_2_T-1", "FRA_Anglet-1_1_T-1"]
if QUICK:
    FILES = FILES[:1]
SPECS = {f: f"commonroad:data/commonroad/{f}.xml" for f in FILES}
SCENES = {f: scenarios.get(spec) for f, spec in SPECS.items()}
for sc in SCENES.values():
    w = sc.world
    print(f"{sc.name}: dt = {w.dt:g} s, {len(w.obstacles)} obstacles, start {np.round(sc.mission.start, 3)}, "
          f"waypoint {np.round(sc.mission.waypoints[0], 3)}, time limit {sc.time_limit_s:g} s, "
          f"tolerances {'the config' if sc.tolerances is None else sc.tolerances}\n   {sc.description}")
    assert w.dt == 0.1  # what the text above says
    if sc.name.startswith("commonroad-ZAM_Tutorial"):
        assert np.allclose(sc.mission.waypoints[0][:2], [92.0, 0.0]) and abs(sc.tolerances.phi - 1.0) < 1e-3

# %% [markdown]
# ## The runs
# `python -m nnsample run commonroad:data/commonroad/FILE.xml --seeds N` (and `--planner mppi
# --budget equal-steps`): the same store, step records and metrics (`summary.csv`) as the paper's
# experiments; the store's folder is the scenario's name.

# %%
def nn_run(f):
    if QUICK:
        return runner.run_experiment(SPECS[f], seeds=2, quick=True, out=ctx.base / "runs" / ctx.notebook,
                                     progress=False, force=True)
    return REPO / "data" / SCENES[f].name


def mppi_run(f):
    if QUICK:
        return runner.run_experiment(SPECS[f], seeds=1, quick=True, planner="mppi", budget="equal-steps",
                                     out=ctx.base / "runs" / ctx.notebook / "mppi", progress=False,
                                     force=True)
    d = REPO / "data" / "mppi" / "equal-steps" / SCENES[f].name
    return d if (d / "summary.csv").exists() else None


RUNS = {}
for f in FILES:
    RUNS[(f, "NN sampler")] = nn_run(f)
    d = mppi_run(f)
    if d is not None:
        RUNS[(f, "MPPI")] = d
LOADED = {k: store.load_run(d) for k, d in RUNS.items()}
for (f, label), (summary, _traj, meta) in LOADED.items():
    cfg = meta["settings"].get("config") or {}
    print(f"{f} / {label}: {len(summary)} seeds, git {meta['git_commit']}, "
          f"{'n = ' + str(cfg.get('n')) if label == 'NN sampler' else 'K = ' + str(meta['settings'].get('K'))}")

# %% [markdown]
# ## Independent verification against the real shapes
# Every stored seed is re-checked by `nnsample.world.verify` (`python -m nnsample verify DIR`), which for a
# CommonRoad scene uses **commonroad-drivability-checker** (collision with the obstacles'
# occupancies, the road polygon) and re-derives success with `GoalRegion.is_reached`; the limits
# (|a| ≤ 1, the steering rate, the plant equation) as for every run.

# %%
rows = []
for (f, label), d in RUNS.items():
    for v in verify.verify_dir(d):
        rows.append(dict(scene=f, planner=label, seed=v.seed, verified_ok=v.ok, success=v.success,
                         min_clearance_m=round(v.min_clearance_m, 3), problems=" | ".join(v.problems)))
verdicts = pd.DataFrame(rows)
ctx.save_table(verdicts, "commonroad_verification.csv")
display(verdicts)
for (f, label), (summary, _traj, _meta) in LOADED.items():  # the verifier agrees with the loop
    mine = verdicts[(verdicts.scene == f) & (verdicts.planner == label)].set_index("seed")
    assert (mine.loc[summary["seed"], "success"].to_numpy() == summary["success"].to_numpy()).all()

# %% [markdown]
# ## Results per scene
# Solved: `GoalRegion.is_reached` within the goal's time interval; verified: no problem found by
# the verifier; steps and τ̄_a (the planner's mean time per control step) from `summary.csv`;
# perceived points per step: obstacle points plus road points, over the seeds' steps.

# %%
table = []
COUNTS = {}
for (f, label), (summary, traj, _meta) in LOADED.items():
    sc = SCENES[f]
    c = commonroad_study.point_counts(sc, traj)
    COUNTS[(f, label)] = c
    v = verdicts[(verdicts.scene == f) & (verdicts.planner == label)]
    table.append(dict(scene=f, planner=label, seeds=len(summary), solved=int(summary["success"].sum()),
                      verified=int(v["verified_ok"].sum()), steps_mean=float(summary["steps"].mean()),
                      tau_a_mean_s=float(summary["tau_a_mean_s"].mean()),
                      v_mean_kmh=float(summary["v_mean_kmh"].mean()),
                      min_clearance_m=float(v["min_clearance_m"].min()),
                      points_per_step_mean=float(c["total"].mean()), points_per_step_min=int(c["total"].min()),
                      points_per_step_max=int(c["total"].max())))
results = pd.DataFrame(table)
ctx.save_table(results.round(4), "commonroad_results.csv")
display(results)

# %% [markdown]
# ## Why a seed failed (computed from its records and the verifier)
# `nnsample.studies.commonroad.failures`: per seed that did not solve its scene or that the
# verifier faulted, its reason, the steps inside the goal's time interval (times, range of y) and
# how often each part of the goal was missed there, where it ended (distance to the waypoint,
# speed against the waypoint's), its fallback steps and the verifier's problems.

# %%
FAILURES = commonroad_study.failures(LOADED, verdicts, SCENES)  # one row per failed/faulted seed
if FAILURES.empty:
    print("every seed solved its scene and passed the verifier")
else:
    with pd.option_context("display.max_columns", 30, "display.width", 250,
                           "display.max_colwidth", 120):
        display(FAILURES.round(3))

# %% [markdown]
# ## The scenes: lanelets, obstacles, and both planners' seeds
# `figures/commonroad_<scene>.png`: lanelets in grey, the goal region in green (FRA_Anglet's goal
# has none: only a time), obstacles' real shapes at t = 0 (solid) and at the end of the goal's
# time interval (dotted) along their recorded paths (red), the NN sampler's seeds in blue and
# MPPI's dashed in orange, each with its final chassis; the limits hold the start, the goal and
# the seeds' paths, 4 m around.
#
# **The NN sampler's paths in ZAM_Tutorial-1_1 and 1_2 are identical in 9 of 10 seeds** (states
# and controls bit for bit; computed below: `False` for all ten together, and the seeds that differ). The two
# files share the road, the planning problem (start, goal region, time interval) and the car 42
# that changes into the EV's lane behind it; 1_2 adds two obstacles, and our loader reads both
# (the planner perceives 85 points at the start in 1_2, 67 in 1_1): the parked car 43 in the left
# lane at (30, 3.5) m, and the car 44 ahead in the EV's lane, which starts 35 m ahead (centre to
# centre) at 22 m/s, the EV's speed, and so stays about that far ahead until the EV reaches the
# goal at 3.5 s. Extra obstacles can only turn candidates into collisions, so where the winner of
# 1_1 stays collision-free in 1_2 it is still the best candidate, θ* is the same, and so is the
# path. That holds at every step of nine seeds and of seed 0 up to its last control step
# (t = 3.4 s): there TSHC returns another θ* in 1_2, whose acceleration differs by 4·10⁻¹⁰ (1
# against 0.9999999996), and the final speed by 2·10⁻¹⁰ m/s; everything else is the same. Seed 0
# is one of the eight seeds per scene that κ = 2/s left unchanged: the stage-6 default's runs
# (d814e82) differed in the same step. (MPPI's paths do differ between the two scenes: its control
# is a weighted mean over all its rollouts, so rollouts that now collide change it.)

# %%
ZAM = ["ZAM_Tutorial-1_1_T-1", "ZAM_Tutorial-1_2_T-1"]
STATE_COLS = ["seed", "t", "x", "y", "phi", "v", "a0", "a1"]
NOTES = {}
if all((f, "NN sampler") in LOADED for f in ZAM):  # quick mode runs one scene only
    zam_nn = [LOADED[(f, "NN sampler")][1][STATE_COLS].reset_index(drop=True) for f in ZAM]
    same_seed = {int(k): g.reset_index(drop=True).equals(
        zam_nn[1][zam_nn[1]["seed"] == k].reset_index(drop=True)) for k, g in zam_nn[0].groupby("seed")}
    N_SAME = sum(same_seed.values())
    print(f"NN sampler, {ZAM[0]} vs {ZAM[1]}: identical states and controls in every seed: "
          f"{N_SAME == len(same_seed)}; "
          f"in {N_SAME} of {len(same_seed)} seeds (differ: {[k for k, s in same_seed.items() if not s]})")
    for f in ZAM:
        sc = SCENES[f]
        print(f"{f}: obstacles {[o.obstacle_id for o in sc.world.obstacles]}, "
              f"{len(sc.world.perceive(sc.mission.start, 0.0))} points perceived at the start")
    NOTES = {f: (f"NN sampler: the same paths as in {other} in {N_SAME} of {len(same_seed)} seeds "
                 f"({ZAM[1]}'s added obstacles never touch a winning prediction there)" if N_SAME else "")
             for f, other in zip(ZAM, ZAM[::-1], strict=True)}

# %%
for f in FILES:
    runs = {label: LOADED[(f, label)][1] for (g, label) in LOADED if g == f}
    ok = verdicts[verdicts.scene == f].groupby("planner")["verified_ok"].agg(["sum", "count"])
    title = f"{f}: " + ", ".join(f"{p} {int(r['sum'])}/{int(r['count'])} verified" for p, r in ok.iterrows())
    fig = plotting.commonroad_figure(SCENES[f], runs, title=title, note=NOTES.get(f, ""))
    plotting.savefig(fig, f"commonroad_{f.replace('-', '_')}", FIG_DIR)
    display(fig)

# %% [markdown]
# ## ▶ PREFILTER: points per step (to be extended)
# **Marked cell for the prefilter.** Now: the number of perceived obstacle points per control step
# (obstacle boundary points + road-boundary points within range), i.e. what the planner is given
# without any prefilter; NN sampler, seed 0 of each scene. The prefilter's own counts (the points
# it keeps per step) are to be added beside these columns.

# %%
counts = pd.concat([COUNTS[(f, "NN sampler")].query("seed == 0").assign(scene=SCENES[f].name)
                    for f in FILES], ignore_index=True)
display(counts.groupby("scene")[["obstacle_points", "road_points", "total"]].agg(["min", "mean", "max"]))
fig = plotting.point_counts_figure(counts)
plotting.savefig(fig, "commonroad_point_counts", FIG_DIR)
display(fig)
for f in FILES:  # every existing obstacle contributes all its boundary points at every step
    sc = SCENES[f]
    c = counts[counts.scene == sc.name]
    expect = [sum(len(o.local) for o in sc.world.obstacles
                  if o.state_at(sc.world.step_of(t)) is not None) for t in c["t"]]
    assert (c["obstacle_points"].to_numpy() == np.array(expect)).all()
    assert (c["road_points"] > 0).all()

# %% [markdown]
# Every run ends by CommonRoad's test: a solved seed at a time inside the goal's time interval, any
# other at the interval's end.

# %%
for (f, label), (summary, _traj, _meta) in LOADED.items():
    w = SCENES[f].world
    iv = w.problem.goal.state_list[0].time_step
    lo, hi = (iv.start - w.t0_step) * w.dt, (iv.end - w.t0_step) * w.dt
    for r in summary.itertuples():
        if r.success:
            assert lo - 1e-9 <= r.sim_time_s <= hi + 1e-9, (f, label, r.seed, r.sim_time_s)
        else:
            assert abs(r.sim_time_s - SCENES[f].time_limit_s) < 1e-9, (f, label, r.seed, r.sim_time_s)
