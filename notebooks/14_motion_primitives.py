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
# # 14 · Offline-encoded motion primitives as a warm start
#
# The paper's conclusion names "preliminary offline encoding of motion primitives in the NN
# ... to obtain a better warm-start initialization for on-top online sampling, and to obtain
# (offline-generated) certificates about base performance". `nnsample.nn.primitives` builds it:
#
# * **a task set** in the EV-aligned frame (start at the origin, heading 0, speed v0; goal and
#   obstacle points relative to it): turn in place, a corner into a stop, keeping and changing
#   lanes at 30-60 km/h between the road's bounds, stopping at a waypoint from 0-60 km/h, and the
#   legs of experiment 5's reverse parking among the lot's points; a held-out grid between them;
# * **an encoding** by hill climbing, TSHC offline over many tasks (n candidates around the
#   incumbent per iteration, the sparse reward: most tasks reached within tolerance, then fewest
#   collisions, then the arrival bins, then the least distance), on the planner's own Taichi
#   kernels; either one network per cluster of tasks (`library`) or one for all (`single`);
# * **certificates**: each task's open-loop base performance from its nominal start, checked
#   by the independent verifier;
# * **a warm start** (`PlannerConfig.primitives = "library"`, off by default): at every control
#   step TSHC starts from the best, rolled out from the current state towards the current goal,
#   of the last θ* (the paper's warm start) and the library's entries (ties to the last θ*).

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Full mode reads what `python -m nnsample primitives train` wrote under
# `data/primitives/` (`library.json`, `single.json`, `training.csv`, `certificates.csv`,
# `choice.csv`, `tasks.csv`) and what `python -m nnsample primitives sweep` wrote (`runs/`,
# `sweep.csv`, `fidelity.csv`, `verification.csv`), re-derives the certificates and the sweep's
# tables from the library and the runs, asserts they are the committed ones, and regenerates
# `figures/primitives_*`. Quick mode (`NNSAMPLE_QUICK=1`, CI) trains a tiny library, certifies
# a few tasks, runs a two-experiment sweep at n = 512, and writes only under `NNSAMPLE_OUT`.

# %%
import numpy as np
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.common.paths import STAGE3_RUNS
from nnsample.nn import primitives
from nnsample.nn.config import STAGE6, PlannerConfig
from nnsample.studies import primitives as primitive_study

ctx = notebook.setup("14_motion_primitives", QUICK, OUT)
FIG_DIR, REPO = ctx.fig_dir, ctx.repo
DATA = REPO / "data" / "primitives"
print(ctx.banner())
CFG = PlannerConfig(**STAGE6)  # the library and its certificates were made with kappa = 1/s (stages 3-6)

# %% [markdown]
# ## The task set

# %%
tasks = primitives.task_table()
display(tasks.round(3))
assert set(tasks["kind"]) == set(primitives.CLUSTERS)
assert tasks["v0_kmh"].min() == 0 and np.isclose(tasks["v0_kmh"].max(), 60)
if not QUICK:
    committed = pd.read_csv(DATA / "tasks.csv")
    pd.testing.assert_frame_equal(tasks, committed, check_dtype=False)

# %% [markdown]
# ## The encoding
#
# Full mode: the committed training curves (every iteration's incumbent). Quick mode: the same
# procedure with 64 candidates and 4 iterations per network, so that the pipeline runs; its
# networks are not the committed ones.

# %%
if QUICK:
    libs, curves = {}, []
    for variant in primitives.VARIANTS:
        libs[variant], c = primitives.train(variant, CFG, n=64, iterations=4, progress=False)
        curves.append(c)
    curve = pd.concat(curves, ignore_index=True)
    assert (curve.groupby(["variant", "entry"])["reached"].diff().dropna() >= 0).all(), \
        "hill climbing never loses a reached task (the incumbent competes)"
else:
    libs = {"library": primitives.Library.load(DATA / "library.json"),
            "single": primitives.Library.load(DATA / "single.json")}
    curve = pd.read_csv(DATA / "training.csv")
for v, lib in libs.items():
    m = lib.meta
    print(f"{v}: {len(lib.names)} network(s) {lib.names}; n = {m['n']}, {m['iterations']} "
          f"iterations each; {m['rollout_steps']:.3g} rollout-steps, {m['seconds']:.0f} s "
          f"(2-core CPU, Taichi)")
last = curve.groupby(["variant", "entry"]).tail(1)
display(last[["variant", "entry", "tasks", "reached", "collided", "distance", "work",
              "seconds"]].round(3))
fig = plotting.primitive_training_figure(curve)
if not QUICK:
    plotting.savefig(fig, "primitives_training", FIG_DIR)
display(fig)

# %% [markdown]
# ## Certificates
#
# Per task, the encoded network (the entry of the task's kind, or the single network) drives
# the float64 plant with its θ fixed from the task's nominal start, for H = 200 steps: reached
# within tolerance and at which step, the margin to each tolerance at that step (at the
# closest step when not reached: a negative margin is a miss), collision-free and the least
# clearance by the independent verifier (shapely, `nnsample.world.verify.verify_steps`, against the
# task's points and road bounds), and the kernel's own float32 verdict. The warm-start rule's
# pick at the nominal start (`rule_entry`) is beside it. `figures/primitives_tasks.png`: one
# panel per task (training and held-out) in the EV-aligned frame (ξ, η in metres): start (green),
# goal (red), the task's points and road bounds, and the library entry's open-loop path (blue when
# it reaches the goal, grey otherwise).

# %%
if QUICK:
    few = [t for t in primitives.TASKS if t.kind in ("road", "stop")][:3] + primitives.HELD_OUT[:1]
    cert = primitives.certificates(libs["library"], "library", CFG, tasks=few)
    assert (cert["verifier_ok"] | ~cert["collision_free"]).all()
    committed = primitives.Library.load(primitives.LIBRARY_FILE)
    committed_cert = pd.read_csv(primitives.DATA / "certificates.csv")
    redo = primitives.certificates(committed, "library", CFG, tasks=few)
    mine = committed_cert.set_index(["variant", "task"]).loc[
        [("library", t.name) for t in few]].reset_index()
    assert (redo["reached"].to_numpy() == mine["reached"].to_numpy()).all()
    assert (redo["reach_step"].to_numpy() == mine["reach_step"].to_numpy()).all()
else:
    cert = pd.read_csv(DATA / "certificates.csv")
    redo = pd.concat([primitives.certificates(libs[v], v, CFG) for v in primitives.VARIANTS],
                     ignore_index=True)
    cols = ["task", "variant", "entry", "reached", "reach_step", "collision_free",
            "verifier_ok", "kernel_status", "kernel_reach_step"]
    pd.testing.assert_frame_equal(redo[cols], cert[cols], check_dtype=False)
    num = ["margin_xi_m", "margin_eta_m", "margin_phi_rad", "margin_v_mps"]
    assert np.allclose(redo[num], cert[num], atol=1e-9)
    # the kernel (float32) and the float64 plant agree on every certified arrival
    ok = cert[cert["reached"]]
    print("kernel and plant agree on reached:",
          int((ok["kernel_status"] == "reached").sum()), "of", len(ok))
show = ["task", "split", "entry", "reached", "reach_step", "margin_xi_m", "margin_eta_m",
        "margin_phi_rad", "margin_v_mps", "collision_free", "min_clearance_m", "verifier_ok",
        "kernel_status"] + (["rule_entry", "rule_status"] if "rule_entry" in cert else [])
display(cert[cert["variant"] == "library"][show].round(3))

# %%
if not QUICK:
    choice = pd.read_csv(DATA / "choice.csv")
    display(choice)
    paths = {}
    lib = libs["library"]
    for t in primitives.TASKS + primitives.HELD_OUT:
        df = primitives.open_loop(lib.entry(primitives.entry_for(t, lib, "library")), t, CFG)
        df.attrs["reached"] = bool(cert[(cert["variant"] == "library")
                                        & (cert["task"] == t.name)]["reached"].iloc[0])
        paths[t.name] = df
    fig = plotting.primitive_tasks_figure(
        primitives.TASKS + primitives.HELD_OUT, paths,
        title="Motion-primitive tasks in the EV-aligned frame: the library entry's open-loop "
              "path (blue: reaches the goal; grey: misses)")
    plotting.savefig(fig, "primitives_tasks", FIG_DIR)
    display(fig)

# %% [markdown]
# ## The N_restarts sweep, with and without primitives
#
# Experiments 1-5 at the paper's hyperparameters (n = 20480, 10 seeds) with the stage-3 default
# of notebook 18 (ties to the index, σ up to 1, κ = 1/s; the sweep predates stages 6 and 8b, and
# its N_restarts = 15 runs without primitives are that default's, `data/default-stage3/`),
# N_restarts in {15, 5, 3, 1}, the paper's warm start (`off`) and the library's (`library`):
# `python -m nnsample primitives sweep` (per seed resumable). Quick mode: two experiments,
# N_restarts 1 and 3, n = 512, two seeds. `figures/primitives_sweep.png`: seeds solved (of 10, a
# whole number), mean τ_a and rollout-steps per control step against N_restarts, per experiment,
# with the paper's warm start (dashed) and the library's (solid).

# %%
if QUICK:
    exps, restarts = ("exp2-nn522", "exp3-auxiliary"), (1, 3)
    runs = ctx.base / "runs" / ctx.notebook / "primitives"
    primitive_study.sweep(restarts, exps, seeds=2, quick=True, out=runs, progress=False,
                          time_limit_s=20.0)
    table = primitive_study.table(runs, restarts, exps)
    fid = primitive_study.fidelity_table(runs, restarts, exps)
    checked = primitive_study.verdicts(runs, restarts, exps)
    assert len(table) == 8 and set(table["primitives"]) == {"off", "library"}
    lib_rows = table[table["primitives"] == "library"]
    assert (lib_rows["solved"] == lib_rows["seeds"]).all()
    # with the library every quick seed verifies clean (without it, at N_restarts = 1 and
    # n = 512, a seed of experiment 3(b) may leave the road: printed below)
    assert checked[checked["primitives"] == "library"]["ok"].all()
else:
    runs = DATA / "runs"
    exps, restarts = primitive_study.EXPERIMENTS, primitive_study.RESTARTS
    table = pd.read_csv(DATA / "sweep.csv")
    fid = pd.read_csv(DATA / "fidelity.csv")
    checked = pd.read_csv(DATA / "verification.csv")
    redo = primitive_study.table(runs, restarts, exps)
    pd.testing.assert_frame_equal(redo.reset_index(drop=True), table, check_dtype=False)
    # the sweep's default point (N_restarts = 15, no primitives) is the committed paper run of
    # the default it was made with (the stage-3 default, data/default-stage3), bit for bit
    from nnsample.experiments import store
    from nnsample.experiments.replay import compare_records

    for e in exps:
        old = store.load_run(STAGE3_RUNS / e).trajectories.groupby("seed")
        new = store.load_run(primitive_study.run_dir(runs, e, 15, "off")).trajectories.groupby("seed")
        for k in range(10):
            assert compare_records(old.get_group(k).reset_index(drop=True),
                                   new.get_group(k).reset_index(drop=True))[0], (e, k)
    print("N_restarts = 15 without primitives: identical to data/default-stage3/ in all",
          10 * len(exps), "seeds")
display(table.drop(columns=["run"]).round(4))
display(fid)
bad = checked[~checked["ok"]]
print("verifier:", f"all {len(checked)} seeds clean" if bad.empty else bad)

# %%
fig = plotting.primitive_sweep_figure(table)
if not QUICK:
    plotting.savefig(fig, "primitives_sweep", FIG_DIR)
display(fig)

# %% [markdown]
# **The target**: N_restarts = 3 with primitives matches the (stage-3) default at N_restarts = 15
# without them (10 of 10 seeds everywhere, the fidelity score no worse), at about a fifth of the work
# per control step. Computed from the table:

# %%
def target(table: pd.DataFrame, low: int, high: int) -> pd.DataFrame:
    a = table[(table["n_restarts"] == low) & (table["primitives"] == "library")].set_index(
        "experiment")
    b = table[(table["n_restarts"] == high) & (table["primitives"] == "off")].set_index(
        "experiment")
    out = pd.DataFrame(dict(solved=a["solved"], seeds=a["seeds"], default_solved=b["solved"],
                            work_ratio=a["work_mean"] / b["work_mean"],
                            tau_ratio=a["tau_a_mean_s"] / b["tau_a_mean_s"]))
    return out.reset_index()


low, high = (1, 3) if QUICK else (3, 15)
tg = target(table, low, high)
display(tg.round(3))
if len(fid) and {(low, "library"), (high, "off")} <= set(zip(fid["n_restarts"],
                                                              fid["primitives"], strict=True)):
    f = fid.set_index(["n_restarts", "primitives"])
    s_lo, s_hi = f.loc[(low, "library"), "score"], f.loc[(high, "off"), "score"]
    print(f"fidelity score (numbers agreeing + claims holding over these experiments): "
          f"{s_lo} with primitives at N_restarts = {low}, {s_hi} by default at {high}")
print("success 10/10 everywhere:", bool((tg["solved"] == tg["seeds"]).all()),
      "| work per step, mean ratio:", round(float(tg["work_ratio"].mean()), 3))
