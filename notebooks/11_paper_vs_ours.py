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
# # 11 · The paper's numbers beside ours
#
# Every number the paper prints for its five experiments (FACTS.md; `nnsample.studies.paper.PRINTED`),
# ours beside it with a verdict by the rule declared in notebook 18, and each of its claims
# checked on our runs; the score is printed for the calibration set (experiments 1 and 2) and the
# test set (experiments 3 to 5) separately. $\tau_a$ is compared as a ratio ours/paper, with
# both machines named (the paper: i7-7700K + Titan V).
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
from nnsample import notebook, plotting
from nnsample.studies import fidelity, paper

ctx = notebook.setup("11_paper_vs_ours", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
TAB_DIR = ctx.tab_dir
results, machine = ctx.results, notebook.machine
print(ctx.banner())


# %%
QUICK_SETTINGS = {"exp2-nn5102": (1, ns.PlannerConfig(n=256, backend="numpy")),
                  "exp2-nn510102": (1, ns.PlannerConfig(n=256, backend="numpy"))}
runs = {name: results(name, *QUICK_SETTINGS.get(name, (1, None))) for name in paper.PAPER}
stats = {name: fidelity.stats(s, t) for name, (s, t, _m) in runs.items()}

# %% [markdown]
# ## The score (declared in notebook 18, `nnsample.studies.fidelity`)
#
# A printed number agrees when $|\text{ours} - \text{paper}| \le \max(0.25\,|\text{paper}|,
# \text{floor})$ (floors: 5 km/h, 2 m, 0.1 m, 1 s, 0.15). Experiments 1 and 2 are the
# calibration set the readings of notebook 18 were chosen on; experiments 3, 4 and 5 are the test
# set, out of sample.

# %%
num = fidelity.numbers(stats)
cl = fidelity.claims(stats)
score = fidelity.score(num, cl)
display(score)
for r in score.itertuples():
    print(f"{r.set:12s} numbers agreeing {r.numbers_agree}/{r.numbers}, claims holding "
          f"{r.claims_hold}/{r.claims}")
display(cl)
display(num[~num["holds"]])
target = score.set_index("set").loc["target"]
print(f"target: {target.numbers_agree} of {target.numbers} printed numbers agree "
      f"({target.numbers_agree / target.numbers:.0%}; the target {fidelity.TARGET_SHARE:.0%})")

# %% [markdown]
# **Before and after stage 8b.** `data/fidelity_defaults.csv` holds the score of each default on
# its own committed runs, per set: the stage-6 default's runs (d814e82) left `data/` when stage 8b
# of notebook 18 replaced it. Today's rows must be the score computed above, except for the two
# claims that compare $\bar\tau_a$ (`timing_claims_hold`): `make reproduce` adopts runs whose
# states are the committed ones bit for bit but whose $\tau_a$ is this machine's, so those two
# may come out otherwise here; the cell says so instead of failing (the test
# `test_defaults_table_holds_todays_score_on_the_committed_runs` checks all of it on the committed
# runs).

# %%
DEFAULTS = pd.read_csv(fidelity.DEFAULTS_TABLE)
display(DEFAULTS)
if not QUICK:
    today = DEFAULTS[DEFAULTS["default"].str.startswith("today")].set_index("set")
    for r in score.itertuples():
        t = today.loc[r.set]
        assert (t["numbers_agree"], t["claims_hold"] - t["timing_claims_hold"]) == (
            r.numbers_agree, r.claims_hold - r.timing_claims_hold), (
            r.set, "data/fidelity_defaults.csv is stale")
        if t["timing_claims_hold"] != r.timing_claims_hold:
            print(f"{r.set}: {r.timing_claims_hold} of the claims on tau_a hold on these runs' "
                  f"timings, {t['timing_claims_hold']} on the committed ones ({t['runs_at']}): "
                  "tau_a is the recording machine's")

# %% [markdown]
# **Measured on the committed runs** (10 seeds per scenario, today's default: stage 8b of notebook
# 18's study, κ = 2/s, IEEE float32; rerun at 57c7564 with the length bound, state for state the
# stage-8b runs of 56100da and 69ab3bc): the calibration set agrees in 20 of 23 numbers and 7 of 9
# claims, the test set in 25 of 30 numbers and 8 of 10 claims, 45 of 53 numbers (85 %) and 15 of
# 19 claims in all. The claim lost at 57c7564 is a timing one: "obstacle points raise τ̄_a" no
# longer holds for experiment 3(b) (0.120 s against experiment 2's 0.127 s), because the length
# bound took a third of the work off both; on the stage-8b recordings it held (0.201 against
# 0.155 s). The target (at least
# 80 %) names the paper's printed numbers: speeds, path lengths, $|y|_\max$ and the seed-0 times to
# goal. Those are 49 of the 53; the other four are the shares of saturated controls in experiment
# 5, which the paper does not print: they come from its controls figure data (the fidelity issue's
# table listed the two $|a[1]|$ shares, the score declared in notebook 18 added the two $|a[0]|$
# shares). On the 49, **44 agree (90 %)**: the row `target` above. Of the four shares only one
# agrees, the $|a[0]|$ share with two waypoints (the table of misses above): our controls saturate
# far less often than the paper's.
#
# The stage-6 default (κ = 1/s, its runs at d814e82; `data/fidelity_defaults.csv` above) scored
# 19 of 23 and 7 of 9, 24 of 30 and 10 of 10, 43 of 53 (43 of the 49, 88 %). κ = 2/s gained
# experiment 1's shortest path (16.7 m against the paper's 21.6 m; 13.7 m before), experiment 4's
# fastest reverse (−34.3 against −37.1 km/h; −47.4 before), experiment 5's time to goal with two
# waypoints (8.7 against 11.0 s; 6.5 before) and its $|a[0]|$ share; it lost experiment 4's
# longest path (144.9 against 110 m; 119.9 before), experiment 5's time with three waypoints (8.9
# against 15.8 s; 12.2 before) and the claim that experiment 4 drives both ways in every seed.
# The stage-6 default's fast-math recording (e5112bd and 6928f99, before d814e82) scored 18 of 23
# and 7 of 9, 23 of 30 and 10 of 10, 41 of 53 (41 of the 49, 84 %): the same planner with other
# float32 rounding moves the score by two numbers, a measure of how much ten seeds decide. With
# the stage-3 default (e379ffd's runs, now `data/default-stage3`): 15 of 23 and 8 of 9, 19 of
# 30 and 6 of 10, 34 of 53. Before the study (99ffceb's runs, scored by the same rule): 7 of 23
# and 6 of 9, 15 of 30 and 8 of 10, 22 of 53. The test set, never used to choose a reading,
# gained most: experiment 4 reaches all four waypoints in every seed with the paper's speeds and
# its shortest and mean path (70 and 89 m against 74 and 90 m), experiment 5's third waypoint
# makes its paths more consistent (13.8–14.9 m against 13.3–18.3 m with two; the paper 13.8–15.2
# and 12.5–17.8), its steering saturates, and the obstacle points raised $\bar\tau_a$ (until
# 57c7564, above).
#
# What does not reproduce, with the evidence above and in `data/fidelity_study.csv`:
# * **3-point turns** in 5 of 10 seeds (the paper: 9). All five go forward, reverse, forward, as
#   the paper's seed 0 does (our seed 0: +9.2, −7.3, +4.6 m; the paper's +10.3, −7.9, +3.7); the
#   other five drive forward 9–12 m, then reverse 19–24 m into the goal pose. The stage-6 default
#   also had 5 of 10 (its fast-math recording 6), the stage-3 default 6. Over 100 seeds (notebook
#   05) today's default made 46 of 100 (`data/seeds100/exp1`, Wilson 95 % interval 0.37–0.56;
#   its seeds 0–9 are the ten above), the stage-6 default 62 of 100 (`data/seeds100/stage6/exp1`,
#   fast math, 0.52–0.71), the stage-3 default 30 of 100 (`data/seeds100/stage3/exp1`,
#   0.22–0.40): the paper's 9 of 10 is outside all three.
# * **Larger networks, smaller $|y|_\max$**: ours is 0.40, 0.35, 0.37 m, the paper's 0.51,
#   0.29, 0.26 m: NN-[5,2,2] and NN-[5,10,2] agree, NN-[5,10,10,2] does not, and the ordering
#   fails (the fast-math recording was flat: 0.30, 0.31, 0.30 m). κ does not change experiment 2:
#   its runs are state for state the stage-6 default's.
# * **Experiment 2's slow seeds.** No seed of NN-[5,10,2] slows below 43.6 km/h, none of
#   NN-[5,10,10,2] below 39.3 km/h (the paper's slowest: 28.0 and 30.2 km/h); NN-[5,2,2]
#   (38.9 against 33.5) and experiment 3(a) (31.3 against 28.2) agree.
# * **Experiment 4's directions and its longest path.** Seed 5 drives the square forward only, so
#   forward and reverse alternate in 9 of 10 seeds, not in every one; seed 3's path, 144.9 m, is
#   far above the paper's longest (110 m).
# * **Experiment 5's saturated controls and its time with three waypoints.** $|a[1]| = 1$ in 27 %
#   and 25 % of our steps (all seeds; the paper's seed 0: 51 % and 79 %), $|a[0]| = 1$ in 20 % and
#   19 % (37 % and 34 %: only the second agrees); seed 0 reaches the bay in 8.9 s with three
#   waypoints against the paper's 15.8 s (with two, 8.7 s against 11.0 s agrees).

# %% [markdown]
# ## Every printed number, with its verdict
#
# `data/paper_vs_ours.csv`: the 53 scored numbers (verdict by the rule above), the seed counts
# and network sizes (verdict: the matching claim, or equality), and $\bar\tau_a$ as a ratio
# ours/paper with both machines named. $\bar\tau_a$ is measured on other hardware (the paper: an
# i7-7700K with a Titan V GPU; ours: the machine named in each run), so its verdict is
# `not comparable` and it is not in the score; notebook 12 measures it.

# %%
from nnsample.nn.network import n_params

rows = []
verdict_of = {"solved": fidelity.solved, "three_point_turns": fidelity.three_point_claim}
for name, (_s, _t, meta) in runs.items():
    st = stats[name]
    st["n_params"] = n_params(meta["settings"]["config"]["layers"])
    extra = plotting.compare(st, paper.PAPER[name], machine(meta))
    for r in extra.itertuples():
        key = r.quantity.split(" ")[0]
        if key in verdict_of:  # the verdict of the matching claim
            holds = str(bool(verdict_of[key](st)))
        elif key == "n_params":
            holds = str(r.ours == r.paper)
        elif key.startswith("tau"):
            holds = "not comparable"
        else:
            continue  # a scored number: from fidelity.numbers below
        rows.append(dict(experiment=name, quantity=r.quantity, paper=r.paper, ours=r.ours,
                         difference=r.difference, compared_as=r.compared_as, kind="number",
                         holds=holds))
for r in num.itertuples():
    rows.append(dict(experiment=r.experiment, quantity=r.quantity, paper=r.paper, ours=r.ours,
                     difference=r.ours - r.paper, compared_as=f"|ours - paper| <= {r.tolerance:g}",
                     kind="number", holds=str(bool(r.holds)), set=r.set))
for r in cl.itertuples():
    rows.append(dict(experiment=r.experiment, quantity=r.claim, ours=r.ours, kind="claim",
                     holds=str(bool(r.holds)), set=r.set))
table = pd.DataFrame(rows)
for name, (_s, _t, meta) in runs.items():
    sel = table["experiment"] == name
    table.loc[sel, "paper_machine"] = paper.MACHINE
    table.loc[sel, "our_machine"] = machine(meta)
    table.loc[sel, "our_seeds"] = stats[name]["seeds"]
    table.loc[sel, "our_n"] = meta["settings"]["config"]["n"]
    table.loc[sel, "our_commit"] = meta.get("git_commit")
ctx.save_table(table, "paper_vs_ours.csv")
display(table)

# %%
assert len(num) == 53 and num["ours"].notna().all()
assert table["holds"].notna().all() and (table["holds"] != "").all()
assert (TAB_DIR / "paper_vs_ours.csv").exists()
