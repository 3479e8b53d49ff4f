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
# # 05 · Experiment 1: turning in place
#
# Start $z_0 = [0, 0, 0, 0]$, goal $\zeta^\text{goal} = [0, 0, \pi, 0]$, no obstacles, NN-[5,2,2],
# 10 seeds. The paper: solved for all 10 seeds, a 3-point turn in 9 of 10,
# $\bar\tau_a = 0.034$ s, $v^\min/\bar v/v^\max = -29/-1.1/26$ km/h,
# $P^\min/\bar P/P^\max = 21.6/26.7/33.4$ m (FACTS.md).
#
# Choices where the paper is silent (see `nnsample.world.scenarios.exp1`, `nnsample.planning.metrics`):
# a run ends unsolved after 60 s; a *3-point turn* is a run with exactly two direction reversals
# between moves of at least 1 m (`nnsample.planning.metrics.moves`: shorter creeps merged away); $\theta = 0$ at $t = 0$; the warm start is the last
# $\theta^\star$ that reached the goal in prediction; restarts chain.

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

from nnsample import notebook, plotting
from nnsample.experiments.replay import fast_math_recording
from nnsample.planning import metrics
from nnsample.studies import paper
from nnsample.world import scenarios

ctx = notebook.setup("05_experiment1", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
FIG_DIR, PAPER_DATA = ctx.fig_dir, scenarios.DATA_PAPER
results, machine, problems = ctx.results, notebook.machine, notebook.problems
print(ctx.banner())


# %%
NAME = "exp1"
scenario = scenarios.get(NAME)
summary, traj, meta = results(NAME, seeds=2)
print(problems(summary))
display(summary[["seed", "success", "sim_time_s", "reversals", "three_point_turn", "path_len_m",
                 "collisions", "tau_a_mean_s", "tau_a_median_s"]])

# %% [markdown]
# `figures/exp1.png`, the paper's layout: mission (left); the planar grid of all our seeds with the
# chassis every 0.5 s, darker later (centre), each panel titled with its seed's manoeuvre
# (`nnsample.planning.metrics.manoeuvre`: the directions of its moves, + forward, − reverse;
# the 3-point turns, the classifier of `summary.csv`'s `three_point_turn`, in bold green); and
# the states of one of our seeds beside the paper's own seed-0 curve (right, dashed;
# `data/paper/exp1_states_seed0.csv`). The paper's seed 0 is a 3-point turn that starts forward
# (+10.3, −7.9, +3.7 m), so the states panel shows the lowest of our seeds whose moves go the
# same directions in the same order (`metrics.matching_seed`; the lowest seed if none does). The
# seeds' paths differ in size by a factor of two, so each grid panel has its own limits (equal
# aspect, the same height/width ratio; read the scale off its ticks).
#
# **φ.** The paper's figure data wrap φ to [0°, 360°) (FACTS: `exp1_states_seed0.csv` jumps
# from 0 to 359.9° at 0.2 s), while our records are continuous (a goal heading of π is reached at
# any π + 2kπ: turning right ends at −180°, turning left at +180°). So that the same heading reads
# the same, both curves are drawn wrapped to one range, [−90°, 270°) (`plotting.wrap_deg`; the
# start heading 0° and the goal heading 180° both lie well inside it, and a line breaks where a
# heading crosses the cut).

# %%
paper_states = pd.read_csv(PAPER_DATA / "exp1_states_seed0.csv")
v_paper = paper_states["v_kmh"].to_numpy() / 3.6
MANOEUVRES = {int(s): metrics.manoeuvre(g["v"].to_numpy()) for s, g in traj.groupby("seed")}
SHOWN = metrics.matching_seed(traj, v_paper)
print(f"paper, seed 0: {metrics.manoeuvre(v_paper)}; ours, seed {SHOWN} (shown): "
      f"{MANOEUVRES[SHOWN]}")
display(pd.Series(MANOEUVRES, name="manoeuvre").rename_axis("seed").to_frame())
assert sum(m.startswith("3-point") for m in MANOEUVRES.values()) == int(
    summary["three_point_turn"].sum())  # the grid's marks are summary.csv's classifier
fig = plotting.experiment_figure(
    traj, scenario, side="states", paper_side_df=paper_states, summary_df=summary,
    grid_limits="own", side_seed=SHOWN, grid_marks=MANOEUVRES, phi_wrap=-90.0,
    title=f"Experiment 1, NN-[5,2,2]: our {len(MANOEUVRES)} seeds "
          f"({sum(m.startswith('3-point') for m in MANOEUVRES.values())} 3-point turns)",
    side_title=f"ours, seed {SHOWN}: {MANOEUVRES[SHOWN]}\npaper, seed 0: "
               f"{metrics.manoeuvre(v_paper)}\nφ of both wrapped to [−90°, 270°)\n"
               "(the paper's figure data: [0°, 360°))")
plotting.savefig(fig, "exp1", FIG_DIR)
display(fig)

# %% [markdown]
# ## Our numbers beside the paper's
# $\tau_a$ is compared as a ratio, with both machines named: the paper ran an i7-7700K with one
# Titan V at n = 20480; a quick run uses n = 512 on this machine's CPU.

# %%
agg, table = notebook.compare_run(NAME, summary, traj, meta)
ctx.save_table(table, "exp1_vs_paper.csv")
print(f"ours: {agg['solved']}/{agg['seeds']} solved, {agg['three_point_turns']} three-point turns,"
      f" {agg['collisions']} collision poses")
display(table)

# %% [markdown]
# The paper's seed-0 run ends inside the tolerances (FACTS.md): its last row is checked with our
# tolerance test, in the EV-aligned frame.

# %%
last = paper_states.iloc[-1]
z_end = np.array([last.x_m, last.y_m, np.radians(last.phi_deg), last.v_kmh / 3.6])
goal = scenario.mission.waypoints[0]
from nnsample.world.features import deviations, reached

dev = deviations(z_end, goal)
print("paper's final deviations xi, eta [m], phi [deg], v [km/h]:",
      np.round([dev[0], dev[1], np.degrees(dev[2]), dev[3] * 3.6], 3), "reached:",
      bool(reached(z_end, goal)))
assert bool(reached(z_end, goal))
assert len(table) == len(paper.PAPER[NAME]) and table["paper"].notna().all()
if QUICK:  # real properties, even at n = 512
    assert summary["success"].all() and (summary["collisions"] == 0).all(), problems(summary)
    assert (summary["waypoints_reached"] == 1).all()

# %% [markdown]
# ## 100 seeds: how sure is "3-point turn in 9 of 10"?
#
# Ten seeds carry wide uncertainty. Full mode reads the 100-seed runs at the paper's
# hyperparameters (`python -m nnsample run exp1 --seeds 100 --out DIR`): today's default,
# `data/seeds100/exp1`, whose seeds 0–9 are the committed runs above (where it has been run; it is
# said below when not); the stage-6 default (κ = 1/s, before stage 8b of notebook 18 raised it to
# today's 2/s), `data/seeds100/stage6/exp1` (recorded under Taichi's fast math, before the kernels
# went IEEE at d814e82); and the stage-3 default of notebook 18 (ties to the index, σ up to 1),
# `data/seeds100/stage3/exp1`, whose seeds 0–9 are that default's runs in
# `data/default-stage3/exp1`. Each gives the 3-point-turn rate with its Wilson 95 % interval and the mean
# path length with a bootstrap 95 % interval, beside the paper's 10-seed value. Quick mode
# computes the same on its two quick seeds (it exercises the code, nothing more).

# %%
from nnsample.experiments import runner, store
from nnsample.planning import metrics
from nnsample.studies import fidelity
from nnsample.studies import statistics as seedstats


def hundred_seeds(s100: pd.DataFrame, t100: pd.DataFrame, default: str) -> list[dict]:
    st100 = fidelity.stats(s100, t100)
    n100, k100 = st100["seeds"], st100["three_point_turns"]
    lo, hi = metrics.wilson_interval(k100, n100)
    plo, phi_ = metrics.bootstrap_interval(s100["path_len_m"].to_numpy())
    assert n100 == len(s100) and 0 <= lo <= k100 / n100 <= hi <= 1
    return [dict(default=default, quantity="solved", ours=f"{st100['solved']}/{n100}",
                 paper="10/10"),
            dict(default=default, quantity="3-point turns", ours=f"{k100}/{n100} "
                 f"({k100 / n100:.2f}, 95 % [{lo:.2f}, {hi:.2f}])", paper="9/10 (0.90)",
                 paper_inside=lo <= 0.9 <= hi),
            dict(default=default, quantity="P_mean_m",
                 ours=f"{st100['P_mean_m']:.1f} (95 % [{plo:.1f}, {phi_:.1f}])", paper="26.7",
                 paper_inside=plo <= 26.7 <= phi_),
            dict(default=default, quantity="v min / mean / max [km/h]",
                 ours=f"{st100['v_min_kmh']:.1f} / {st100['v_mean_kmh']:.1f} / "
                      f"{st100['v_max_kmh']:.1f}", paper="-29 / -1.1 / 26")]


if QUICK:
    rows100 = hundred_seeds(summary, traj, "quick")
else:
    s6, t6, m6 = store.load_run(ctx.repo / "data" / "seeds100" / "stage6" / "exp1")
    same_default = seedstats.which_default(m6, "exp1") == seedstats.which_default(meta, "exp1")
    if same_default and fast_math_recording(m6) == fast_math_recording(meta):
        assert seedstats.same_first_seeds(t6, traj), "seeds 0-9 are the committed runs above"
    else:  # another default, or the other float32 arithmetic (docs/reproducibility.md)
        print(f"data/seeds100/stage6/exp1: {seedstats.which_default(m6, 'exp1')}, "
              f"{m6['git_commit']} ({'fast math' if fast_math_recording(m6) else 'IEEE float32'}); "
              f"the runs above: {seedstats.which_default(meta, 'exp1')}, {meta['git_commit']} "
              "(IEEE float32): its seeds 0-9 are not these ten")
    s3, t3, _m3 = store.load_run(ctx.repo / "data" / "seeds100" / "stage3" / "exp1")
    rows100 = hundred_seeds(s6, t6, "stage 6") + hundred_seeds(s3, t3, "stage 3")
    today100 = seedstats.load(ctx.repo / "data" / "seeds100" / "exp1")
    if today100 is None:
        print("data/seeds100/exp1: today's default not yet run at 100 seeds")
    else:
        s0, t0, m0 = today100
        assert seedstats.which_default(m0, "exp1") == seedstats.which_default(meta, "exp1")
        assert seedstats.same_first_seeds(t0, traj), "seeds 0-9 are the committed runs above"
        rows100 = hundred_seeds(s0, t0, "today (stage 8b)") + rows100
display(pd.DataFrame(rows100))

# %% [markdown]
# Read in full mode (`data/seeds100/exp1`, 222a4a0, AMD EPYC): today's default solves all 100
# seeds and makes a 3-point turn in 46 (Wilson 95 % interval 0.37–0.56), so the paper's 9 of 10
# lies outside the interval of every default we have run. Its speeds over 100 seeds span −64 to
# 53 km/h, against the paper's −29 to 26 and our ten seeds' −32 to 26: a tail of long detours
# (11 seeds above 30 km/h forward, 16 beyond 30 km/h in reverse; seed 57 reverses at up to
# 64 km/h on a 75.8 m path, seed 26 reaches 53 km/h on 76.1 m), which the mean path, 28.7 m
# against the paper's 26.7, hides.
