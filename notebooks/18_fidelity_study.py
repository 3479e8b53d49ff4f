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
# # 18 · The fidelity study: how the open choices were made
#
# The paper leaves open how $\sigma$ is drawn, how candidates are ranked, what $\theta$ is at
# $t = 0$, how restarts are initialised and more (FACTS.md, "Silent in the paper"). Each choice
# is a `PlannerConfig` field (the table at the end of notebook 04, which runs TSHC step by
# step). This notebook is the log of the study that chose the defaults: a score declared before
# it ran, the procedure, and what each stage (1 to 8) found. Full mode reads the committed
# `data/fidelity_study.csv` (made by `python -m nnsample study` at the paper's
# hyperparameters); it runs no planner.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Full mode reads the committed `data/fidelity_study.csv` and the paper's figure
# data (`data/paper/`); it writes nothing. Quick mode (`NNSAMPLE_QUICK=1`, CI) runs two readings
# for one seed at n = 512 and writes everything under `NNSAMPLE_OUT` (a temporary folder if
# unset), never into tracked files.

# %%
import json

import pandas as pd
from IPython.display import display

from nnsample import notebook
from nnsample.nn.config import PlannerConfig
from nnsample.planning import metrics
from nnsample.studies import fidelity, paper, study

ctx = notebook.setup("18_fidelity_study", QUICK, OUT)  # quick-mode runs go to OUT/runs/<notebook>
print(ctx.banner())


# %% [markdown]
# ## The fidelity score, declared before the study ran
#
# (`nnsample.studies.fidelity`; committed in 3725bde before any study run.)
#
# **Numbers.** 53 numbers: the speeds the paper prints (min / mean / max over all seeds'
# closed-loop speeds), its path lengths (min / mean / max over seeds) and Table III's $|y|_\max$,
# plus what its figure data give for the seed it shows: the time to goal of experiment 1 and of
# both experiment-5 missions, and in experiment 5 the shares of steps with $|a[1]| \ge 0.99$ and
# $|a[0]| \ge 0.99$. A number *agrees* when $|\text{ours} - \text{paper}| \le
# \max(0.25\,|\text{paper}|, \text{floor})$, with floors 5 km/h (speeds), 2 m (path lengths),
# 0.1 m ($|y|_\max$), 1 s (times) and 0.15 (shares). The fidelity issue's target (at least
# 80 %) names the speeds, path lengths, $|y|_\max$ and seed-0 times: 49 of the 53, without the
# four shares (`fidelity.TARGET_KINDS`); notebook 11 prints both counts. The study ranks
# readings on all of them.
#
# **Moves and 3-point turns.** A move is a stretch driven in one direction, its length the
# distance driven ($\sum v_k T_s$); moves shorter than 1 m are dropped and their neighbours join
# when they then share a direction. A 3-point turn has exactly two reversals between moves. The
# paper's own experiment-1 seed 0 is +10.3, −7.9, +3.7 m (checked below and in the tests).
#
# **Claims.** Each holds or not on our runs (`fidelity.claims`): every mission solved without
# collision; a 3-point turn in at least 8 of 10 seeds of experiment 1; larger NN, smaller
# $|y|_\max$ (strictly, [5,2,2] > [5,10,2] > [5,10,10,2]); the 25 m goal gives a smaller
# $|y|_\max$; larger NN, larger $\bar\tau_a$; the auxiliary setpoint of experiment 3 is smoother
# ($\sum|\Delta a|$ per metre); obstacle points raise $\bar\tau_a$ (both experiment-3 variants
# above experiment 2's NN-[5,2,2]); forward and reverse alternate in every seed of experiment 4
# (each seed has a forward and a reverse move); the third waypoint makes experiment 5 more
# consistent (range of $P$); steering saturates in experiment 5, absolute and rate (each mission's
# shares of $|a[0]| \ge 0.99$ and of steps at the rate limit at least half the paper's seed-0
# shares: 0.37 / 0.59 with three waypoints, 0.34 / 0.65 with two).
#
# **Sets.** Experiments 1 and 2 (all four Table III rows) calibrate: the readings are compared on
# them. Experiments 3, 4 and 5 are the test set, run only with the chosen reading and reported as
# out of sample (notebook 11). The study's objective is numbers agreeing plus claims holding on
# the calibration set, every mission solved.
#
# **Procedure** (paper hyperparameters, n = 20480, H = 200, $N_\text{restarts}$ = 15;
# `python -m nnsample study`): stage 1, every reading on experiment 1 and experiment 2
# NN-[5,2,2], 5 seeds; stage 1b (added after stage 1 had shown the virtual velocity constraint
# with $\kappa = 1$ best, and $\kappa = 1.5$ no better than before), $\kappa = 0.75$ and
# $\kappa = 1$ combined with the next-best readings, the same way; stage 2, the four best of
# stages 1 and 1b on all five calibration rows, 5 seeds, the two best also with
# `sigma_scale="inv_sqrt_params"` (it only changes the larger networks); stage 3, the two best
# of stage 2 on all five rows, 10 seeds. Ties go to the smaller mean distance to the paper
# (`fidelity.closeness`). The winner of stage 3 is the default.

# %%
d0 = pd.read_csv(ctx.repo / "data" / "paper" / "exp1_states_seed0.csv")
moves0 = metrics.moves(d0["v_kmh"].to_numpy() / 3.6)
print("paper exp1 seed 0, moves [m]:", [round(m, 1) for m in moves0])
assert [round(m, 1) for m in moves0] == [10.3, -7.9, 3.7]
printed = pd.DataFrame([dict(experiment=n, quantity=q, kind=k, paper=v,
                             set="calibration" if n in fidelity.CALIBRATION else "test")
                        for n, items in paper.PRINTED.items() for q, k, v in items])
print(printed.groupby("set").size().to_dict(), "numbers")
print("readings:", {k: study.delta({**study.BEFORE, **v}) for k, v in study.READINGS.items()})

# %% [markdown]
# ## The study
#
# Full mode shows the committed `data/fidelity_study.csv` (one row per stage, reading and
# scenario with the score's components, and a `(claims)` row per reading with its total). Quick
# mode runs two readings for one seed at n = 512 on one scenario, which exercises the code but
# says nothing about the readings.

# %%
if QUICK:
    STUDY = ctx.base / "data" / "fidelity_study.csv"
    study.main(["before", "vv1.5"], seeds=1, out=ctx.base / "runs" / "18_fidelity_study",
               write=STUDY, quick=True, scenarios=["exp2-nn522-25m"], stage="quick")
else:
    STUDY = ctx.repo / "data" / "fidelity_study.csv"
fs = pd.read_csv(STUDY)
totals = fs[fs["experiment"] == "(claims)"].sort_values(["stage", "score"], ascending=[True, False])
display(totals[["stage", "reading", "overrides", "numbers_agree", "numbers", "claims_hold",
                "claims", "score", "solved", "seeds"]])
per_exp = fs[fs["experiment"] != "(claims)"]
display(per_exp.pivot_table(index=["stage", "reading"], columns="experiment",
                            values="numbers_agree", aggfunc="first"))
# stage 3 made the first decision; stages 4 and 5 checked readings against that default, stage
# 6b (10 seeds) made the second, stage 7 changed nothing, and stage 8b (10 seeds) made the third:
# its winner is today's default
final_stage = "8b" if not QUICK else str(totals["stage"].astype(str).max())
fin = totals[totals["stage"].astype(str) == final_stage]
best = fin.sort_values("score", ascending=False).iloc[0]
print(f"stage {final_stage}: best reading {best['reading']} ({best['overrides']}), score "
      f"{int(best['score'])} = {int(best['numbers_agree'])}/{int(best['numbers'])} numbers + "
      f"{int(best['claims_hold'])}/{int(best['claims'])} claims")
assert len(totals) >= 2 and totals["numbers"].min() > 0
if not QUICK:  # the default is the winner
    chosen = json.loads(best["overrides"])
    default = PlannerConfig()
    for k, v in {**study.BEFORE, **chosen}.items():
        assert getattr(default, k) == v, (k, getattr(default, k), v)

# %% [markdown]
# ### What the study found (full mode, `data/fidelity_study.csv`)
#
# * **Stage 1** (exp1 and exp2 NN-[5,2,2], 5 seeds each, 11 numbers and 3 claims): the
#   pre-study reading scored 4; minimum time (`earliest`) drives experiment 1 in loops at up to
#   52 km/h and experiment 2 at up to 74 km/h. `any` (sparse reward, the incumbent kept while it
#   reaches) fixes experiment 2's speeds but wanders in experiment 1 (17.6–20 s, up to 125 m);
#   drifting among reaching candidates (`any-drift`) is no better and 5–9x more expensive; a
#   replacing incumbent changes nothing; a random wide $\theta_0$ breaks experiment 2. The
#   virtual velocity constraint with $\kappa = 1$/s was the best single reading (3-point turns in
#   4 of 5 seeds, speeds −20…28 km/h as the paper's −29…26); $\kappa = 1.5$ loops again.
# * **Stage 2** (all five calibration rows, 5 seeds): $\kappa = 1$ with arrivals in 2 s bins
#   scored 24 of 32, and 25 with σ scaled by $\sqrt{18/|\theta|}$ — the only reading under which
#   every calibration claim held, the larger networks' $|y|_\max$ ordering included.
# * **Stage 3** (10 seeds): the scaled reading won, 15 of 23 numbers and 8 of 9 claims (the
#   pre-study reading: 7 and 6). It is the default.
# * **Stage 4** (after the decision, 5 seeds, each on top of the default): two more readings of
#   what the paper leaves open, neither in the first plan. (a) The goal deviations in the
#   vehicle's frame at the start of the rollout, fixed over the horizon
#   (`feature_frame="start"`): the paper's "EV-aligned coordinate system" allows it. It scored
#   11 of 19 numbers on four rows, where the default had 14 on the same rows and seeds. Its
#   experiment 1 loops (paths up to 80 m, up to 6 reversals). It was stopped before
#   NN-[5,10,10,2]. (b) The output layer linear, clipped to $[-1, 1]$ (`output="clip"`). This
#   reading comes from the paper's plotted controls, which are experiment 5 data, so from the
#   test set: there, $a[1]$ sits at exactly $\pm 1$ in 80 of 158 and 85 of 110 steps, with 1 to 3
#   values between 0.9 and 0.99, and otherwise on a plateau near $a_\text{idle} = 0.32$. A
#   saturating tanh would leave many values just below 1, so this points to a clipped output.
#   Under `clip` our controls take that same form: a plateau at 0.3, then $+1$, then $-1$.
#   Over seeds 0 to 4, experiment 2 NN-[5,2,2]'s $|y|_\max$ drops to 0.93 m. But it scored 21
#   (14 of 23 numbers, 7 of 9 claims) against the default's 25 on the same seeds: fewer 3-point
#   turns (2 of 5), and NN-[5,10,2] swerves 3.45 m, which breaks the network-size ordering. At
#   10 seeds, as in stage 3, it scored 18 (11 of 23, 7 of 9) against the default's 23. The
#   3-point turns came in 2 of 10 seeds, and NN-[5,2,2]'s $|y|_\max$ rose to 2.34 m. The default
#   stays.
# * **Stage 5** (a later session, 5 seeds, each on top of the stage-3 default): what ranks the
#   arrivals of one bin, where that default leaves them to the candidate index. (a) The shorter path wins
#   (`reach_tie="length"`, lengths in units of 0.01, 0.5 or 2 m, paths within one unit alike).
#   With 0.01 m, experiment 2 drives straight: $|y|_\max$ 0.19–0.27 m, the paper's range, but
#   without its ordering; experiment 1 turns in too little room (P 11.7–38.0 m, the paper's
#   21.6–33.4) and keeps 3-point turns in 4 of 5 seeds. It scored 22; with 0.5 m, 21; with 2 m,
#   24 (the lateral swerves come back, 1.4–1.9 m). Each costs more: $\bar\tau_a$ 5–7 times the
#   default's in experiment 2 and 1.7 times in experiment 1 (measured while other jobs shared
#   the cores), since a candidate must now run to the end of the incumbent's bin, not to its
#   start.
#   (b) σ at most 0.1 (`sigma_max=0.1`): candidates stay near the incumbent. Experiment 2 is
#   then as straight as the paper's ($|y|_\max$ 0.22–0.37 m, three of the four rows agree), but
#   experiment 1 drives its whole turn in reverse (speeds −35.8…1.5 km/h, no 3-point turn, paths
#   40–48 m). It scored 21. The default (25 on these seeds in stage 2) stays.
# * **Stage 6** (a later session, 5 seeds, each on top of the stage-3 default; measured on a
#   2-core AMD EPYC, where the earlier stages ran on a 2-core Xeon): θ that keeps moving, since
#   the paper's controls saturate and chatter; σ between 0.1 and 1; the length ranking again.
#   (a) *Drift* (`incumbent="ties_to_new"`: a new candidate that reaches in the incumbent's bin
#   replaces it) and *replace* (`incumbent="replace"`: the best new candidate always does). On
#   experiment 2 NN-[5,2,2] the two give the same paths (some new candidate always reaches in
#   the incumbent's bin, so the best new one ties it): $|y|_\max$ 0.54–1.5 m per seed, lowest
#   speed 45 km/h. Drift with σ up to 10 makes $a[1]$ bang-bang (saturated in 36–62 % of the
#   steps of the four rows) but keeps the swerves (up to 2.0 m): 9 of 16 numbers on the four
#   rows, the default 10. Replace turns experiment 1 with the paper's kind of moves (+6.5, −6.8,
#   +3.2 m; the paper's seed 0: +10.3, −7.9, +3.7) in 4 of 5 seeds, but reverses at no more than
#   13 km/h (the paper: 29) at 2.6 times the default's $\bar\tau_a$. Both were stopped when
#   they could no longer catch up: replace 15 on three rows where the default has 17, drift
#   with σ up to 10 15 on the four experiment-2 rows against 17.
#   (b) σ at most 0.2, 0.3 or 0.5 straightens experiment 2 (NN-[5,10,10,2] 0.20 m at 0.2), but
#   experiment 1 loses its 3-point turns (0 or 1 of 5) and loops (|y| up to 10–13 m, P 29–59 m):
#   20, 18, 19.
#   (c) Stage 5's length ranking (1 cm) with 1 s bins (`reach_bin=10`): experiment 2 straight in
#   the paper's order (0.40 > 0.35 > 0.23 m), experiment 1's turns tight and slow (moves
#   +4.8, −4.9, +1.8 m; P 12.5–37.9 m; v ≥ −10.6 km/h): 24. With σ up to 10 (`sigma_max=10`):
#   experiment 2 at 0.26–0.31 m with $a[1]$ saturated in 26–44 % of the steps (the 25 m row:
#   never), bang-bang as the paper's, and experiment 1 at −15…25 km/h; 17 of 23 numbers and
#   7 of 9 claims (3-point turns in 3 of 5, and no network-size ordering): 24. The default: 25 on these seeds.
# * **Stage 6b** (10 seeds, seeds 0–9 as in stage 3): the two stage-6 readings within one point
#   of the default, against the default's committed runs. The length ranking with σ up to 10
#   scored **25** (18 of 23 numbers, 7 of 9 claims), the one with 1 s bins 24 (16, 8), the
#   stage-3 default 23 (15, 8). By the declared rule the first is the winner, and it is the
#   default now (`reach_tie="length"`, `sigma_max=10`); all ten scenarios were rerun with it.
#   What it gains: experiment 2 drives as straight as the paper's (|y|max 0.25–0.31 m on all
#   four rows; the paper 0.26–0.51) with the paper's bang-bang speed ($a[1]$ saturated in
#   24–43 % of the steps on the 50 m rows; before, never), and experiment 1's speeds are the
#   paper's (−23.7 / −1.2 / 25.3 km/h; the paper −29 / −1.1 / 26). What it loses: the network-size ordering of
#   $|y|_\max$ (0.30, 0.31, 0.30: flat), and three of its six 3-point turns in experiment 1 start
#   in reverse (the declared rule counts two reversals, whichever way the turn starts; the
#   paper's seed 0 and all six of the stage-3 default's start forward). It costs more per step,
#   since a candidate now runs to the end of the incumbent's bin: $\bar\tau_a$ 0.20 s in
#   experiment 1 and 0.07–0.67 s in experiment 2, where the stage-3 default's committed runs took
#   0.13 s and 0.004–0.15 s (on the Xeon; 1.5 and 4–17 times). The margin, 2 points of 32, is
#   small against the seed-to-seed spread (the stage-3 default scored 25 on seeds 0–4 and 23 on
#   0–9); the out-of-sample test set (notebook 11) went from 19 of 30 numbers and 6 of 10 claims
#   to 23 of 30 and 10 of 10.
# * **Stage 7** (a later session, 5 seeds, each on top of the stage-6 default, on the AMD
#   EPYC; the default's own seeds 0–4 from `data/<scenario>` beside each): what could slow
#   experiment 2's seeds down, widen its lateral swerve for NN-[5,2,2] alone, or lengthen
#   experiment 1's turns.
#   (a) Wider arrival bins, 3 s and 4 s (`reach_bin=30`, `40`): the paper's slowest
#   experiment-2 seeds arrive a 2 s bin later than ours. With 4 s bins experiment 2 arrives
#   later (3.5–3.9 s, the paper's 3.2–4.1 s) but no slower (lowest speed 42.6 km/h), and
#   experiment 1 makes 3-point turns in 2 of 5 seeds: 12 on three rows, the default 13. With 3 s
#   bins NN-[5,2,2]'s lowest speed is 46.2 km/h (3, the default 3); stopped there.
#   (b) Paths alike within 2 cm (`length_quantum=0.02`; a swerve of amplitude $A$ over 50 m
#   lengthens the path by about $\pi^2 A^2 / 200$ m, so 1 cm allows $A \approx 0.45$ m and
#   2 cm 0.64 m): NN-[5,10,2] swerves 0.60 m while NN-[5,2,2] stays at 0.31 m: 10 on the
#   three network rows, the default 12.
#   (c) Stage 4's clipped output on the stage-6 default (`output="clip"`): 23 against 24 at 5
#   seeds, **24 against 25 at 10 seeds** (stage 7b: 17 of 23 numbers, 7 of 9 claims).
#   NN-[5,2,2] agrees in all four of its numbers for the first time ($|y|_\max$ 0.39 m,
#   lowest speed 41.8 km/h), but NN-[5,10,2] and NN-[5,10,10,2] swerve 0.53 and 0.62 m, and
#   experiment 1 misses its lowest speed and shortest path narrowly (−21.0 km/h, 15.8 m;
#   3-point turns in 4 of 10).
#   (d) Every arrival alike, the shortest path winning (`reach_rank="any"`,
#   `reach_tie="length"`): NN-[5,2,2] slows to 39.8 km/h, but experiment 1 takes 30.2 s and
#   21.9 s with no 3-point turn, at 2 to 6 times the default's $\bar\tau_a$; stopped after
#   two seeds of experiment 1.
#   (e) σ up to 30 and 100 ($\theta$ sampled "unconstrainedly"): NN-[5,2,2] swerves more
#   (0.53 m and 0.98 m). At 100 experiment 1's paths fall in the paper's range on seeds 0–4
#   (19.5–29.3 m; the paper 21.6–33.4 m), but with 1 3-point turn in 5: 24, as the default.
#   At 10 seeds (stage 7b) it scored 22 (15 of 23, 7 of 9) against 25. At 30: 9 on two rows,
#   the default 9.
#   (f) σ scaled by $18/|\theta|$ (`sigma_scale="inv_params"`): the larger networks
#   perturbed less, for the network-size ordering of $|y|_\max$ (stage 7c, 10 seeds, only
#   NN-[5,10,2] and NN-[5,10,10,2], since NN-[5,2,2]'s draws are unchanged). They swerve
#   0.44 m and 0.35 m (the default 0.31 and 0.30, the paper 0.29 and 0.26) and slow less
#   (lowest speeds 47.2 and 45.2 km/h; the default 43.1 and 40.0): 5 of 8 numbers against the
#   default's 6. With the clipped output: 0.50 and
#   0.41 m, 4 of 8.
#   No reading beat the default, which stays.
# * **Stage 8** (a later session, under IEEE float32 since d814e82, 5 seeds, each on top of the
#   stage-6 default, on the AMD EPYC; the default's own seeds 0–4 from `data/<scenario>`
#   rescored beside them, 25): readings aimed at the claims that still failed. (a) A looser
#   virtual velocity constraint, $\kappa$ = 1.5/s and 2/s (`v_virtual`), for experiment 1's
#   reversing speed and experiment 2's slow seeds. Experiment 2 does not change at all: its 40
#   seeds are identical, state for state, to the default's (the constraint never decides there;
#   the goal speed is the start speed). Experiment 1 drives faster: with 2/s at −29.5…23.2 km/h
#   (the paper −29…26; the default −17.4…25.3) on paths of 16.7–32.7 m (the paper 21.6–33.4;
#   the default 14.0–33.4), 7 of its 7 numbers agreeing, 3-point turns still in 3 of 5: **27**;
#   with 1.5/s 3-point turns in 4 of 5 but paths up to 49.7 m and 33 km/h: 25. (b) Drift
#   (`incumbent="ties_to_new"`), for the paper's saturated, chattering controls: NN-[5,10,10,2]
#   swerves 0.49 m, 3-point turns in 2 of 5: 23. (c) Goal deviations in the rollout's start
#   frame (`feature_frame="start"`), so that $\eta$ is the world-lateral offset the paper's
#   experiment-2 paths settle back from: experiment 1 loops (paths up to 79 m, two seeds
#   unsolved within the time limit): 21. The replacing incumbent stayed aside: it disables the
#   exact pruning bound (candidates run the whole horizon), and at today's $\bar\tau_a$ a
#   reading of it would cost hours.
# * **Stage 8b** (10 seeds, the two readings within one point of the default): $\kappa$ = 2/s
#   scored **27** (20 of 23 numbers, 7 of 9 claims), 1.5/s 24 (17, 7), the stage-6 default 26
#   (19, 7; its committed runs). By the declared rule $\kappa$ = 2/s is the winner and today's
#   default (`v_virtual=2.0`); its calibration runs are the stage-8b runs themselves (the same
#   settings as `run NAME --seeds 10` with the new default), the test set and the CommonRoad
#   scenes were rerun with it. The margin, one point, is within the seed-to-seed spread; it
#   comes from experiment 1's shortest path (16.7 m, the paper 21.6 m: now within 25 %), while
#   3-point turns stay at 5 of 10 and the network-size ordering still fails.
#
# **What no reading reproduced** (today's default, the winner of stage 8b, `data/<scenario>`).
#   3-point turns come in 5 of 10 seeds of experiment 1 (the paper: 9; the claim asks 8), all
#   five with the paper's pattern, forward, reverse, forward (seed 0: +9.2, −7.3, +4.6 m; the
#   paper's +10.3, −7.9, +3.7); the other five drive forward 9–12 m, then reverse 19–24 m into
#   the goal pose. The stage-6 default had 5 of 10 under IEEE float32 (6 of 10 under fast math,
#   three starting in reverse), the stage-3 default 6 of 10 and 30 of 100 over 100 seeds
#   (notebook 05). The larger networks' smaller $|y|_\max$: ours is 0.40, 0.35, 0.37 m (under
#   fast math a flat 0.30, 0.31, 0.30); the readings that keep the ordering (the stage-3 default)
#   swerve 1.3–2.1 m. Experiment 2's slowest seeds: ours stay at 38.9 km/h or faster, the paper's
#   dip to 28–38 km/h (its seeds 8 and 9 brake to 35 km/h and arrive at 4.1 s, a bin later than
#   any of ours); no reading of stage 8 moved them. Notebook 11 scores the test set
#   (experiments 3 to 5), run only with the chosen reading.
