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
# # 04 · TSHC, step by step
#
# Step 5 of Algorithm 1 ("Determining control action") finds $\theta^\star_t$ by TSHC: for
# $i_\text{restart} = 1, \dots, N_\text{restarts}$ (and $N_\text{iter}^\text{max} = 1$
# iteration each), sample $n$ parametrisations of the network by perturbing $\theta$ with a
# random $\sigma_\text{pert}$, roll each out over the horizon $H$ with the vehicle model, and keep
# the best; restart 1 starts from $\theta^\star_{t-1}$, "the best parametrization that last
# sampled a trajectory reaching the goal setpoint in prediction", restart $i \ge 2$ from
# $\theta(i-1)$. The applied control is $a_t = \mathcal{X}(s_t, \theta^\star_t)$. TSHC "is designed
# to at least return a collision-free trajectory" when none reaches the goal.
#
# This notebook runs each piece with the NumPy twin of the kernels (`nnsample.nn.rng`,
# `nnsample.nn.rollout.rollout_numpy`, `nnsample.nn.tshc` with `backend="numpy"`) on a small
# example: experiment 2's 25 m goal (start at 50 km/h, goal 25 m ahead at 50 km/h, no obstacle
# points), NN-[5,2,2], $n = 256$, $H = 40$, $N_\text{restarts} = 4$ (the paper: 20480, 200, 15).
# It takes seconds in both modes. Where the paper is silent (FACTS.md, "Silent in the paper")
# each section names our choice; the fidelity study of notebook 18 chose the defaults.

# %% tags=["parameters"]
import os

QUICK = os.environ.get("NNSAMPLE_QUICK", "0") == "1"
OUT = os.environ.get("NNSAMPLE_OUT")

# %% [markdown]
# **Data flow.** Both modes run the same small example with the NumPy twin (it reads no
# committed results). Full mode writes its figures to `figures/`; quick mode (`NNSAMPLE_QUICK=1`,
# CI) writes them under `NNSAMPLE_OUT` (a temporary folder if unset), never into tracked files.

# %%
import numpy as np
import pandas as pd
from IPython.display import display

from nnsample import notebook, plotting
from nnsample.nn import rng
from nnsample.nn.config import PlannerConfig
from nnsample.nn.network import applied_control
from nnsample.nn.planner import NNPlanner
from nnsample.nn.rollout import (
    ANY_QUANTUM,
    COLLIDED,
    COLLIDED_BASE,
    FREE,
    INDEX_BITS,
    LEN_BITS,
    LEN_MAX,
    PRUNED,
    REACHED,
    STATUS_NAMES,
    pack_key,
    rollout_numpy,
)
from nnsample.nn.tshc import TSHC
from nnsample.planning.contract import Observation
from nnsample.world import scenarios
from nnsample.world.model import step

ctx = notebook.setup("04_tshc", QUICK, OUT)  # quick-mode outputs go under OUT
FIG_DIR = ctx.fig_dir
print(ctx.banner())

# %% [markdown]
# ## The example
#
# One control step at $t = 0$ of experiment 2 with the 25 m goal (sections 1 to 4 and 6;
# section 5 moves the goal, section 7 adds points). Every field not set here is the default
# (`PlannerConfig()`): the paper's tolerances and normalisation, and our choices below.
# `cfg.twin_kwargs()` hands the rollout settings to the twin; `common` is everything one
# rollout of this control step needs besides the candidates.

# %%
SCENARIO = scenarios.get("exp2-nn522-25m")
VP = SCENARIO.vehicle
SEED = 1
cfg = PlannerConfig(n=256, horizon=40, n_restarts=4, backend="numpy")
z0, goal = np.array(SCENARIO.problem.start), SCENARIO.problem.waypoints[0]
NO_POINTS = np.zeros((0, 4))
common = dict(z0=z0, a0_prev=0.0, goal=goal, obstacles=NO_POINTS, vp=VP, **cfg.twin_kwargs())
P = cfg.n_params
print(f"z0 = {z0.round(2)}, goal = {goal.round(2)} (x, y [m], φ [rad], v [m/s]); |θ| = {P}; "
      f"n = {cfg.n}, H = {cfg.horizon}, N_restarts = {cfg.n_restarts}, seed {SEED}")

# %% [markdown]
# ## 1 · σ and the candidates of one batch
#
# **The paper:** $\theta$ is perturbed with a $\sigma_\text{pert}$ updated "randomly as in
# [plessen2018encoding]", and $\theta$ may be sampled "unconstrainedly".
# **Silent** (FACTS.md): how $\sigma_\text{pert}$ is drawn and how a candidate is perturbed.
# **Our choice:** candidate 0 is the incumbent itself; candidate $i \ge 1$ is
# $\theta + \sigma_i \varepsilon_i$, $\varepsilon_i \sim N(0, I)$, with its own $\sigma_i$
# log-uniform in $[\sigma_\min, \sigma_\max]\sqrt{18/|\theta|}$ = [0.01, 10] for NN-[5,2,2]
# (`sigma_min`, `sigma_max`, `sigma_scale`; stage 6 of notebook 18 raised $\sigma_\max$ from 1
# to 10). Every draw is a pure function of (seed, control step, restart, iteration, candidate,
# word) (`nnsample.nn.rng`): the kernels on any device and this twin draw the same candidates.
#
# The table: the key of each restart's batch at $t = 0$ and the spread of the $n - 1$ σ it
# draws. $\theta^\star_{-1} = 0$ (`theta_init="zero"`).

# %%
theta_ws = cfg.initial_theta(SEED)  # θ*_{-1}
lo, hi = cfg.sigma_bounds
cand_idx = np.arange(cfg.n)
sigma_rows = []
for r in range(cfg.n_restarts):
    key = rng.step_key(SEED, 0, r)
    sig = rng.sigma(key, cand_idx[1:], P, lo, hi)
    sigma_rows.append(dict(restart=r + 1, batch_key=f"{key:#010x}", sigma_min=sig.min(),
                           sigma_median=np.median(sig), sigma_max=sig.max(),
                           mean_log10_sigma=np.log10(sig).mean()))
display(pd.DataFrame(sigma_rows).round(4))

key1 = rng.step_key(SEED, 0, 0)
cand1 = rng.candidates(key1, theta_ws, cfg.n, lo, hi)
eps = rng.normal(key1, cand_idx[:, None].astype(np.uint64), np.arange(P)[None, :])
sig1 = rng.sigma(key1, cand_idx, P, lo, hi)
print(f"sigma range [{lo:g}, {hi:g}]; candidate 5: sigma = {sig1[5]:.4f}, "
      f"theta = {np.round(cand1[5][:6], 3)} ...")
assert np.array_equal(cand1[0], theta_ws)  # candidate 0 is the incumbent
assert np.allclose(cand1[1:], theta_ws + sig1[1:, None] * eps[1:], rtol=1e-6, atol=1e-6)
assert lo <= sig1.min() and sig1.max() <= hi
assert np.array_equal(cand1, rng.candidates(key1, theta_ws, cfg.n, lo, hi))  # a pure function
for row in sigma_rows:  # log-uniform: log10 σ has mean (-2 + 1) / 2 = -0.5 (sd 0.87 / sqrt(255))
    assert abs(row["mean_log10_sigma"] - np.log10(lo * hi) / 2) < 0.25, row

# %% [markdown]
# ## 2 · One batch, rolled out
#
# **The paper:** each candidate is simulated over $t, \dots, t+H$ with the vehicle model, the
# feature vector (eq. 2) and the network, and checked for collision (eq. 3) against the obstacle
# points extrapolated at constant velocity. `rollout_numpy` is the readable specification of the
# kernel (its docstring lists every step). **Our choices:** a candidate stops when it reaches
# the goal within all four tolerances (REACHED), and when it collides (COLLIDED); the virtual
# velocity constraint (`v_virtual` $= \kappa = 2$/s, from the TSHC work the paper cites; stage 1
# of notebook 18 chose 1/s, stage 8b raised it to 2/s) discards a candidate like a collision once
# $|v_\text{goal} - v| > \varepsilon_v + \kappa d$. With no obstacle points here, every
# discarded candidate broke that constraint. The rest are FREE, ranked by their least
# normalised distance to the goal.
#
# The batch of restart 1 from $\theta^\star_{-1} = 0$: random networks, most of which miss the goal.

# %%
res1 = rollout_numpy(cand1, record=True, **common)
counts1 = pd.Series([STATUS_NAMES[int(s)] for s in res1.status]).value_counts()
win1 = int(np.argmin(res1.key))
print(f"restart 1: {counts1.to_dict()}; winner: candidate {win1}, {STATUS_NAMES[int(res1.status[win1])]}"
      f" at step {res1.value[win1]:.0f}, σ = {sig1[win1]:.3f}")
fig = plotting.tshc_batch_figure(res1, goal, cfg.reach_quantum,
                                 f"{SCENARIO.name}, t = 0, restart 1: the {cfg.n} candidates "
                                 f"around θ*_-1 = 0, rolled out over H = {cfg.horizon} steps")
plotting.savefig(fig, "tshc_batch_restart1", FIG_DIR)
display(fig)
assert (res1.status == REACHED).any() and res1.status[win1] == REACHED  # reaching wins
assert set(np.unique(res1.status)) <= {REACHED, FREE, COLLIDED}  # no pruning without a bound
assert np.array_equal(res1.steps[res1.status == FREE], np.full((res1.status == FREE).sum(),
                                                                 cfg.horizon))  # FREE: all H
# the incumbent θ = 0: a = [0, 0], u_v = (u_v_min + u_v_max) / 2 = -1.78 m/s^2: it brakes, misses
assert res1.status[0] != REACHED

# %% [markdown]
# ## 3 · The rank key
#
# **The paper:** a maximally sparse reward, reaching the goal within tolerance is what counts,
# and "at least a collision-free trajectory" when none reaches it. **Silent** (FACTS.md): how
# candidates are ranked. **Our choice** (`nnsample.nn.rollout.pack_key`): one int64 per candidate,
# `status << 60 | value << 24 | index`, so that `argmin` (an atomic min on the device) picks the
# winner exactly. Status first: REACHED < FREE < COLLIDED. Among REACHED, the value is the
# arrival *bin* (reach step // `reach_bin`, 20 steps = 2 s; `reach_rank="binned"`) and below it
# the path length in units of 1 cm (`reach_tie="length"`, `length_quantum`), then the index:
# of the candidates that arrive in the same 2 s bin the shortest path wins. Among FREE, the least
# distance; among COLLIDED, the later collision. Ties go to the lower index, the incumbent first.
#
# Restart 1 had a single arrival. Restart 2 starts from its winner (section 4) and has many:
# the table decodes the first ten keys in order, the figure shows the whole batch.

# %%
def decode(key: int) -> tuple[str, str, int]:
    """A rank key ``status << 60 | value << 24 | index``, read back: (status, value, index)."""
    key = int(key)
    status, value = key >> 60, (key >> INDEX_BITS) & ((1 << 36) - 1)
    if status == REACHED:  # the arrival bin, then the path length in units of 1 cm
        text = f"bin {value >> LEN_BITS}, {value & LEN_MAX} cm"
    elif status == FREE:  # the least distance, as the bits of a float32
        text = f"distance {np.array([value]).astype(np.int32).view(np.float32)[0]:.4f}"
    else:  # COLLIDED: the later collision ranks first
        text = f"collision at step {COLLIDED_BASE - value}" if status == COLLIDED else "pruned"
    return STATUS_NAMES[status], text, key & ((1 << INDEX_BITS) - 1)


key2 = rng.step_key(SEED, 0, 1)
cand2 = rng.candidates(key2, cand1[win1], cfg.n, lo, hi)
res2 = rollout_numpy(cand2, record=True, **common)
order = np.argsort(res2.key)
top = pd.DataFrame([dict(zip(("status", "value", "candidate"), decode(res2.key[c]), strict=True),
                         rank=i, key=f"{int(res2.key[c]):#018x}",
                         reach_step=res2.value[c] if res2.status[c] == REACHED else np.nan,
                         path_length_m=round(res2.length[c], 4)) for i, c in enumerate(order)])
display(top.head(10))
r_idx = np.nonzero(res2.status == REACHED)[0]
print("statuses:", top["status"].value_counts().to_dict(), "| arrivals per bin:",
      pd.Series(res2.value[r_idx] // cfg.reach_bin).astype(int).value_counts().sort_index().to_dict())
print("the best free and the best colliding candidate:",
      top[top["status"] == "free"].iloc[0]["value"], "|",
      top[top["status"] == "collided"].iloc[0]["value"])
fig = plotting.tshc_batch_figure(res2, goal, cfg.reach_quantum,
                                 f"{SCENARIO.name}, t = 0, restart 2: the candidates around "
                                 f"restart 1's winner, coloured by the rank key")
plotting.savefig(fig, "tshc_batch_restart2", FIG_DIR)
display(fig)

# the key orders exactly as the lexicographic rule: status, bin, length (cm), index
lex = r_idx[np.lexsort((r_idx, np.floor(res2.length[r_idx] * (1 / cfg.length_quantum)),
                        res2.value[r_idx] // cfg.reach_bin))]
assert np.array_equal(order[: len(r_idx)], lex)
assert np.all(np.diff(res2.status[order]) >= 0)  # REACHED, then FREE, then COLLIDED
# the twin's planner takes the candidate the key orders first (one restart from the same θ)
one = TSHC(cfg.with_(n_restarts=1, early_exit=False), VP).plan(
    z0, 0.0, goal, NO_POINTS, theta_ws, SEED, 0)
assert np.array_equal(one.theta, cand1[win1]) and one.keys == [int(res1.key.min())]

# %% [markdown]
# The same batch under the other rankings the study measured (repacked from the same statuses,
# reach steps and lengths): the earliest arrival (`reach_rank="earliest"`), 2 s bins with the
# tie to the index (the stage-3 default), and every arrival alike with the shortest path winning.

# %%
readings = {"binned 2 s, then length (default)": (cfg.reach_bin, res2.length),
            "earliest arrival, then index": (1, None),
            "binned 2 s, then index (stage 3)": (cfg.reach_bin, None),
            "any arrival, then length": (ANY_QUANTUM, res2.length)}
alt = []
for name, (q, length) in readings.items():
    kk = pack_key(res2.status, res2.value, cand_idx, q, length, cfg.length_quantum)
    w = int(np.argmin(kk))
    alt.append(dict(ranking=name, winner=w, reach_step=res2.value[w],
                    path_length_m=round(res2.length[w], 3)))
alt = pd.DataFrame(alt)
display(alt)
assert alt["winner"].iloc[0] == order[0]  # the default's repacked key is the rollout's key
assert alt["reach_step"].iloc[1] == res2.value[r_idx].min()  # earliest: the first arrival
cm = 1 / cfg.length_quantum  # any: the shortest path (paths within 1 cm alike)
assert np.floor(res2.length[alt["winner"].iloc[3]] * cm) == np.floor(res2.length[r_idx].min() * cm)

# %% [markdown]
# ## 4 · Restarts and the incumbent
#
# **The paper:** $\theta(i_\text{restart}) = \theta^\star_{t-1}$ for restart 1 and
# $\theta(i_\text{restart} - 1)$ after. **Our reading** (FACTS.md, "θ initialisation per
# step"): a chain, restart $i$ starts from the result of restart $i-1$ (`restart_init="chain"`);
# the other reading, every restart again from $\theta^\star_{t-1}$ and the best of the
# independent batches wins, is `"independent"`. The incumbent is candidate 0 of every batch and
# wins ties (`incumbent="compete"`), so it can only be replaced by a better candidate: the
# winning key never gets worse across restarts.
#
# The chain written out with the twin (the loop's first five lines are TSHC, the rest records
# what happened); then the package's planner on the same inputs, both readings.

# %%
theta, rest, sigmas, win_sigma, paths = theta_ws.copy(), [], [], [], [res1.traj[0]]
for r in range(cfg.n_restarts):
    key = rng.step_key(SEED, 0, r)
    cand = rng.candidates(key, theta, cfg.n, lo, hi)
    res = rollout_numpy(cand, record=True, **common)
    w = int(np.argmin(res.key))
    theta = cand[w]
    sig = rng.sigma(key, cand_idx, P, lo, hi)
    sigmas.append(sig[1:])
    win_sigma.append(sig[w] if w else np.nan)
    paths.append(res.traj[w])
    rest.append(dict(restart=r + 1, winner=w, sigma_of_winner=sig[w] if w else np.nan,
                     status=STATUS_NAMES[int(res.status[w])], step_or_distance=res.value[w],
                     path_length_m=res.length[w], key=int(res.key[w]),
                     reached_in_batch=int((res.status == REACHED).sum())))
rest = pd.DataFrame(rest)
display(rest.drop(columns="key").round(4))
fig = plotting.tshc_restarts_figure(sigmas, win_sigma, paths, goal,
                                    f"{SCENARIO.name}, t = 0: {cfg.n_restarts} chained restarts "
                                    f"of {cfg.n} candidates")
plotting.savefig(fig, "tshc_restarts", FIG_DIR)
display(fig)

ranks = rest["key"].to_numpy() >> INDEX_BITS  # (status, value) without the index
assert np.all(np.diff(ranks) <= 0), "the incumbent never gets worse across restarts"
chain = TSHC(cfg.with_(early_exit=False), VP).plan(z0, 0.0, goal, NO_POINTS, theta_ws, SEED, 0)
assert np.array_equal(chain.theta, theta) and chain.keys == rest["key"].tolist()
indep = TSHC(cfg.with_(restart_init="independent", early_exit=False), VP).plan(
    z0, 0.0, goal, NO_POINTS, theta_ws, SEED, 0)
display(pd.DataFrame({"restart": np.arange(1, cfg.n_restarts + 1),
                      "chain": [decode(x) for x in chain.keys],
                      "independent": [decode(x) for x in indep.keys]}))
print(f"θ*: chain {STATUS_NAMES[chain.status]} (bin {chain.value:.0f}), independent "
      f"{STATUS_NAMES[indep.status]} (bin {indep.value:.0f})")
# independent batches each start from θ*_{t-1} again, and the best of them is θ*
best = min(np.array(indep.keys) >> INDEX_BITS)
assert indep.status == best >> 36 and (indep.status != REACHED
                                       or indep.value == (best & ((1 << 36) - 1)) >> LEN_BITS)

# %% [markdown]
# ## 5 · The warm start from the previous step
#
# **The paper:** restart 1 starts from $\theta^\star_{t-1}$, the best parametrisation that *last
# reached the goal in prediction*. **Our choices:** exactly that (`warm_start="last_reached"`;
# `"last_best"`, the last collision-free $\theta^\star$, is the other option), with
# $\theta^\star_{-1} = 0$ (`theta_init`). So the warm start is kept when a step's $\theta^\star$
# does not reach the goal (or the step falls back, section 7), and replaced by $\theta^\star$
# when it does. `nnsample.nn.planner.NNPlanner` carries it between steps.
#
# The closed loop of Algorithm 1 for twelve steps, driven by hand, with the goal now 77 m ahead:
# at first beyond what 40 steps can reach, so nothing reaches and the warm start stays 0. Each
# row: the warm start rolled out from the current state (it is candidate 0 of restart 1), what
# TSHC returned, and whether the warm start changed. A $\theta^\star$ that reached at step $k$
# is, one step later, the warm start, and reaches at $k - 1$: the prediction shifts by one step,
# since the plant and the rollout integrate the same model. TSHC may still replace it by a
# $\theta^\star$ that arrives later in the same 2 s bin on a shorter path (section 3).

# %%
goal_far = np.array([77.0, 0.0, 0.0, 50 / 3.6])
nn = NNPlanner(cfg)
nn.reset(SCENARIO.problem, VP, SEED)
z, a_prev, loop = z0.copy(), np.array([0.0, VP.a_idle]), []
for t in range(12):
    ws = nn.theta_ws.copy()
    kw = dict(z0=z, a0_prev=a_prev[0], goal=goal_far, obstacles=NO_POINTS, vp=VP,
              **cfg.twin_kwargs())
    inc = rollout_numpy(ws[None], **kw)  # the warm start, rolled out from z_t
    a, rep = nn.act(Observation(t, z, a_prev, 0, goal_far, NO_POINTS))
    new = rollout_numpy(nn.theta_ws[None], **kw)  # θ* when it replaced the warm start
    assert not rep.reached_in_prediction or new.status[0] == REACHED
    loop.append(dict(step=t, x_m=z[0], warm_start=STATUS_NAMES[int(inc.status[0])],
                     ws_reach_step=inc.value[0] if inc.status[0] == REACHED else np.nan,
                     theta_star=rep.status, reached=rep.reached_in_prediction,
                     warm_start_replaced=not np.array_equal(nn.theta_ws, ws),
                     new_ws_reach_step=new.value[0] if rep.reached_in_prediction else np.nan,
                     work=rep.work, z=z.copy(), a_prev=a_prev.copy(), ws=ws))
    z, a_prev = step(z, a, VP, cfg.ts), a
loop = pd.DataFrame(loop)
display(loop.drop(columns=["z", "a_prev", "ws"]).round(2))

kept = ~loop["reached"]
assert kept.any() and loop["reached"].any(), "the example shows both cases"
assert not loop.loc[kept, "warm_start_replaced"].any()  # not reached: the warm start is kept
assert loop.loc[~kept, "new_ws_reach_step"].notna().all()  # reached: θ* is the new warm start
first = int(loop["reached"].idxmax())
assert (loop["warm_start"].iloc[: first + 1] != "reached").all()  # θ*_-1 = 0 until then
for t in range(first + 1, len(loop)):  # θ* reached at k in step t-1: now it reaches at k-1
    assert loop["ws_reach_step"].iloc[t] == loop["new_ws_reach_step"].iloc[t - 1] - 1, t

# %% [markdown]
# ## 6 · Early exit
#
# **Silent in the paper** (an implementation matter, `early_exit=True`): once the incumbent
# reaches in bin $b$, a candidate can win only by reaching in bin $b$ or earlier (a shorter path
# in the same bin; `PlannerConfig.batch_bound`), so the batch runs at most to the end of that
# bin, $q(b+1) - 1$ steps, and prunes (PRUNED, ranked last) every candidate that provably can no
# longer reach in the steps left (`nnsample.nn.rollout.cannot_reach`, a conservative bound on the
# distance, heading and speed still coverable). The winner is the same with and without it.
#
# Restart 2 of section 3 again, its incumbent (restart 1's winner) reached at step 17, bin 0:
# the bound is 19 steps, not 40. In section 5's loop, too, the rollout-steps per control step
# (`work`) drop once the warm start reaches.

# %%
inc2 = rollout_numpy(cand2[:1], **common)
s0, v0 = int(inc2.key[0]) >> 60, (int(inc2.key[0]) >> INDEX_BITS) & ((1 << 36) - 1)
bound = cfg.batch_bound(s0, v0)
bounded = rollout_numpy(cand2[1:], bound=bound, first_index=1, **common)
full = rollout_numpy(cand2[1:], first_index=1, **common)
pruned = bounded.status == PRUNED
print(f"incumbent: reached at step {inc2.value[0]:.0f} (bin {v0 >> LEN_BITS}); bound = {bound} steps"
      f"\nrollout-steps of the {cfg.n - 1} new candidates: {int(full.steps.sum())} without, "
      f"{int(bounded.steps.sum())} with early exit ({int(pruned.sum())} pruned)")
# a pruned candidate would not have beaten the incumbent
assert (full.key[pruned] > inc2.key[0]).all()
assert min(int(bounded.key.min()), int(inc2.key[0])) == min(int(full.key.min()), int(inc2.key[0]))
# the whole control step, with and without early exit: the same θ*, the same winners, less work
ee = {on: TSHC(cfg.with_(early_exit=on), VP).plan(z0, 0.0, goal, NO_POINTS, theta_ws, SEED, 0)
      for on in (True, False)}
print(f"TSHC at t = 0: {ee[False].work} rollout-steps without early exit, {ee[True].work} with")
assert np.array_equal(ee[True].theta, ee[False].theta) and ee[True].keys == ee[False].keys
assert ee[True].work < ee[False].work
ws_reaches = loop["warm_start"] == "reached"
assert loop.loc[ws_reaches, "work"].max() < loop.loc[~ws_reaches, "work"].min()

# %% [markdown]
# ## 7 · When no candidate is collision-free
#
# **Silent in the paper** (FACTS.md): what is applied when no candidate is collision-free.
# **Our choice** (`nnsample.nn.planner`): the ranking's best among colliding candidates is the
# one whose collision comes latest; its first control is applied (an evasive control), so that
# the next replanning can find a way; if even that one collides at once, hold the steering and
# brake. The step is flagged as a fallback, and the warm start is kept.
#
# At 50 km/h with a wall of static points 12 m ahead, every candidate collides: at full braking
# the centre of gravity needs 13.2 m to stop, and the front edge is 1.8 m ahead of it. The one
# that collides latest brakes hardest.

# %%
wall = np.array([[12.0, y, 0.0, 0.0] for y in np.arange(-10.0, 10.01, 0.5)])
nn_fb = NNPlanner(cfg)
nn_fb.reset(SCENARIO.problem, VP, SEED)
ws0 = nn_fb.theta_ws.copy()
a_prev0 = np.array([0.0, VP.a_idle])
a_fb, rep_fb = nn_fb.act(Observation(0, z0, a_prev0, 0, goal, wall))
plan_fb = TSHC(cfg, VP).plan(z0, 0.0, goal, wall, ws0, SEED, 0)
print(f"fallback: {rep_fb.fallback}, plan {rep_fb.status}, latest collision at step "
      f"{rep_fb.value:.0f}; applied a = {np.round(a_fb, 3)}")
assert rep_fb.fallback and rep_fb.status == "collided" and rep_fb.value >= 1
assert np.array_equal(nn_fb.theta_ws, ws0)  # the warm start is kept
assert np.allclose(a_fb, applied_control(z0, goal, a_prev0, plan_fb.theta, cfg, VP))
assert a_fb[1] < -0.9  # the latest collision: (nearly) full braking

# %% [markdown]
# ## Every choice, in one table
#
# Each choice the paper leaves open is a documented `PlannerConfig` field; the defaults are the
# winners of the fidelity study (notebook 18, `data/fidelity_study.csv`), which measured the
# alternatives at the paper's hyperparameters.
#
# | field | values | what it is |
# | --- | --- | --- |
# | `reach_rank` | `earliest`, `any`, `binned` (`reach_bin` steps) | the rank among candidates that reach the goal: earliest arrival (minimum time), any arrival alike (the sparsest reward), or arrivals in bins of `reach_bin` steps |
# | `reach_tie`, `length_quantum` | `length` (units of `length_quantum` m), `index` | among arrivals of the same rank: the shorter path wins (paths within one unit alike, then the index), or the lower index |
# | `incumbent` | `compete`, `ties_to_new`, `replace` | the incumbent is candidate 0 and wins ties; a new candidate that ties it replaces it (drift on the plateau of a sparse reward); the best new candidate replaces it even when worse |
# | `sigma_min`, `sigma_max`, `sigma_scale` | log-uniform range; `none`, `inv_sqrt_params` or `inv_params` | the perturbation scale per candidate, optionally $\times\sqrt{18/|\theta|}$ so that every network's perturbation norm is NN-[5,2,2]'s |
# | `theta_init`, `theta_init_sigma` | `zero`, `random` | $\theta^\star_{-1}$ |
# | `v_virtual` | $\kappa \ge 0$ (1/s; 0 off) | a *virtual velocity constraint* in setpoint proximity (the idea of the cited TSHC work): a candidate is discarded, like a collision, once $|v_\text{goal} - v| > \varepsilon_v + \kappa d$, $d$ its planar distance to the goal |
# | `restart_init` | `chain`, `independent` | restart $i$ starts from the result of restart $i-1$, or again from $\theta^\star_{t-1}$ |
# | `warm_start` | `last_reached`, `last_best` | $\theta^\star_{t-1}$: the last $\theta^\star$ that reached the goal in prediction (the paper's words), or the last collision-free one |
# | `early_exit` | `True`, `False` | stop a batch's rollouts at the incumbent's bin and prune candidates that cannot reach (the same winner) |

# %%
default = PlannerConfig()
display(pd.DataFrame([dict(field=f, default=getattr(default, f)) for f in
                      ("reach_rank", "reach_bin", "reach_tie", "length_quantum", "incumbent",
                       "sigma_min", "sigma_max", "sigma_scale", "theta_init", "v_virtual",
                       "restart_init", "warm_start", "early_exit")]))
