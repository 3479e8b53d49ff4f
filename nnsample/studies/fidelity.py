"""The fidelity score: how many of the paper's printed numbers our runs reproduce, and which of
its claims hold.  Declared before the study of notebook 18 was run; notebook 11 prints it.

**Numbers.** A number agrees when ``|ours - paper| <= max(0.25 |paper|, floor)``, with the
floors of :data:`FLOORS` (5 km/h for speeds, 2 m for path lengths, 0.1 m for |y|max, 1 s for
times, 0.15 for shares).  The numbers are the paper's printed speeds (min / mean / max over all
seeds' closed-loop speeds), path lengths (min / mean / max over seeds) and |y|max of Table III,
plus what its figure data give for the seed it shows: the time to goal of Experiment 1 and of
both Experiment 5 missions, and in Experiment 5 the shares of steps with a saturated control
(|a[1]| >= 0.99, |a[0]| >= 0.99).  Ours is the same statistic over our seeds; the seed-0 time is
our seed 0's, the shares are pooled over our seeds (our seed 0 is no more the paper's seed 0
than any other).

**Claims** (:func:`claims`): each either holds on our runs or not; the rules are in the code
and in notebook 18.

**Sets.** Experiments 1 and 2 (all four Table III rows) are the calibration set, on which the
readings of the study are compared; experiments 3, 4 and 5 are the test set, run only with the
chosen reading and reported as out of sample.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nnsample.common.paths import REPO
from nnsample.experiments import store
from nnsample.planning import metrics
from nnsample.studies.paper import FIGURE_DATA, PRINTED

CALIBRATION = ("exp1", "exp2-nn522", "exp2-nn5102", "exp2-nn510102", "exp2-nn522-25m")
TEST = ("exp3-explicit", "exp3-auxiliary", "exp4", "exp5-3wp", "exp5-2wp")
FLOORS = dict(speed=5.0, length=2.0, y=0.1, time=1.0, share=0.15)
REL_TOL = 0.25
SAT = 0.99  # |a| at or above this counts as saturated
RATE_SAT = 0.0499  # |a_t[0] - a_{t-1}[0]| at the steering-rate limit (0.05 per step)

#: The paper's seed-0 steering shares in Experiment 5 (from its controls figure data): |a[0]|
#: saturated, and a[0] moving at the rate limit.  The saturation claim asks for half of each.
PAPER_STEERING = {n: (FIGURE_DATA[n]["a0_saturated_share"], FIGURE_DATA[n]["a0_rate_share"])
                  for n in ("exp5-3wp", "exp5-2wp")}


def paper_shares(name: str) -> dict[str, float]:
    """Recompute the paper's Experiment-5 control shares from ``data/paper`` (a check on
    :data:`PRINTED` and :data:`PAPER_STEERING`)."""
    f = REPO / "data" / "paper" / f"{name.replace('-', '_')}_controls_seed0.csv"
    d = pd.read_csv(f)
    return shares(d["a0"].to_numpy(), d["a1"].to_numpy(), a0_first_prev=0.0)


def _control_flags(a0: np.ndarray, a1: np.ndarray, a0_first_prev: float = 0.0):
    """Per control step: |a[1]| saturated, |a[0]| saturated, a[0] at its rate limit."""
    a0, a1 = np.asarray(a0, float), np.asarray(a1, float)
    ok = np.isfinite(a0) & np.isfinite(a1)
    a0, a1 = a0[ok], a1[ok]
    da = np.abs(np.diff(np.r_[a0_first_prev, a0]))
    return np.abs(a1) >= SAT, np.abs(a0) >= SAT, da >= RATE_SAT


def _shares(flags: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> dict[str, float]:
    cols = [np.concatenate([f[i] for f in flags]) for i in range(3)]
    names = ("a1_saturated_share", "a0_saturated_share", "a0_rate_share")
    return {k: float(c.mean()) if len(c) else math.nan for k, c in zip(names, cols, strict=True)}


def shares(a0: np.ndarray, a1: np.ndarray, a0_first_prev: float = 0.0) -> dict[str, float]:
    """Shares of control steps with |a[1]| and |a[0]| saturated, and with a[0] at its rate
    limit; ``a0_first_prev`` is the steering before the first step (0 in every experiment)."""
    return _shares([_control_flags(a0, a1, a0_first_prev)])


def seed_moves(traj: pd.DataFrame, ts: float = 0.1) -> pd.DataFrame:
    """Per seed of a run's trajectories: its moves (:func:`nnsample.planning.metrics.moves`), reversals,
    and the distances driven forward and in reverse."""
    rows = []
    for seed, g in traj.groupby("seed", sort=True):
        mv = metrics.moves(g["v"].to_numpy(), ts)
        rows.append(dict(seed=int(seed), moves=len(mv), reversals=max(len(mv) - 1, 0),
                         forward_m=sum(m for m in mv if m > 0),
                         reverse_m=-sum(m for m in mv if m < 0),
                         signed_moves_m=" ".join(f"{m:+.1f}" for m in mv)))
    return pd.DataFrame(rows)


def stats(summary: pd.DataFrame, traj: pd.DataFrame, ts: float = 0.1) -> dict[str, Any]:
    """Everything the score reads from one scenario's runs (``summary.csv`` and
    the seeds' steps, :func:`nnsample.experiments.store.load_run`)."""
    out: dict[str, Any] = dict(metrics.aggregate(summary, traj))
    s0 = summary[summary["seed"] == summary["seed"].min()].iloc[0]
    out["seed0_time_s"] = float(s0["sim_time_s"]) if bool(s0["success"]) else math.nan
    ps = seed_moves(traj, ts)
    out["three_point_turns"] = int((ps["reversals"] == 2).sum())
    out["both_directions_seeds"] = int(((ps["forward_m"] > 0) & (ps["reverse_m"] > 0)).sum())
    out.update(_shares([_control_flags(g["a0"].to_numpy(), g["a1"].to_numpy())
                        for _seed, g in traj.groupby("seed", sort=True)]))
    out["P_range_m"] = out["P_max_m"] - out["P_min_m"]
    return out


def load_stats(dirpath: Path) -> dict[str, Any]:
    """:func:`stats` of a run directory (``data/<scenario>`` or a study variant)."""
    summary, traj, _meta = store.load_run(dirpath)
    return stats(summary, traj)


def agrees(ours: float, paper: float, kind: str) -> bool:
    """The declared rule: ``|ours - paper| <= max(25 % of |paper|, floor[kind])``."""
    if ours is None or not math.isfinite(float(ours)):
        return False
    return abs(float(ours) - paper) <= max(REL_TOL * abs(paper), FLOORS[kind])


def numbers(st: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """One row per printed number of the scenarios in ``st``: paper, ours, tolerance, verdict."""
    rows = []
    for name, items in PRINTED.items():
        if name not in st:
            continue
        for q, kind, p in items:
            o = st[name].get(q, math.nan)
            rows.append(dict(experiment=name, quantity=q, kind=kind, paper=p, ours=o,
                             tolerance=max(REL_TOL * abs(p), FLOORS[kind]),
                             holds=agrees(o, p, kind),
                             set="calibration" if name in CALIBRATION else "test"))
    return pd.DataFrame(rows)


#: The numbers the fidelity issue's target counts ("at least 80 % of the paper's printed numbers
#: (speeds, path lengths, |y|max, the seed-0 times to goal)"): every scored number but the control
#: shares, which the paper does not print (they come from its Experiment-5 controls figure data).
TARGET_KINDS = ("speed", "length", "y", "time")
TARGET_SHARE = 0.8
THREE_POINT_SHARE = 0.8  # the claim: 3-point turns in at least 8 of 10 seeds


def solved(s: dict[str, Any]) -> bool:
    """Every seed solved the mission, without a collision."""
    return s["solved"] == s["seeds"] and s["collisions"] == 0


def three_point_claim(s: dict[str, Any]) -> bool:
    return s["three_point_turns"] >= THREE_POINT_SHARE * s["seeds"]


def claims(st: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """The paper's claims, each checked where all the scenarios it needs are in ``st``.  ``timing``
    marks those that compare tau_a: they depend on the machine and hour the runs were recorded
    on, not only on the planner (a rerun elsewhere may flip them; the states never change)."""
    rows = []

    def add(names, exp, claim, holds_fn, ours_fn, need=None, timing=False):
        need = need or names
        if all(n in st for n in need):
            rows.append(dict(experiment=exp, claim=claim, holds=bool(holds_fn()), ours=ours_fn(),
                             set="calibration" if all(n in CALIBRATION for n in need) else "test",
                             timing=timing))

    g = st.get
    add(["exp1"], "exp1", "solved for all seeds, no collision", lambda: solved(g("exp1")),
        lambda: f"{g('exp1')['solved']}/{g('exp1')['seeds']}")
    add(["exp1"], "exp1", "3-point turn in at least 8 of 10 seeds",
        lambda: three_point_claim(g("exp1")),
        lambda: f"{g('exp1')['three_point_turns']}/{g('exp1')['seeds']}")
    nets = ["exp2-nn522", "exp2-nn5102", "exp2-nn510102"]
    add(nets, "exp2", "larger NN, smaller |y|max",
        lambda: g(nets[0])["y_abs_max_m"] > g(nets[1])["y_abs_max_m"] > g(nets[2])["y_abs_max_m"],
        lambda: " > ".join(f"{g(n)['y_abs_max_m']:.2f}" for n in nets))
    add(["exp2-nn522", "exp2-nn522-25m"], "exp2", "the 25 m goal gives a smaller |y|max",
        lambda: g("exp2-nn522-25m")["y_abs_max_m"] < g("exp2-nn522")["y_abs_max_m"],
        lambda: f"{g('exp2-nn522-25m')['y_abs_max_m']:.2f} < {g('exp2-nn522')['y_abs_max_m']:.2f}")
    add(nets, "exp2", "larger NN, larger tau_a",
        lambda: g(nets[0])["tau_a_mean_s"] < g(nets[1])["tau_a_mean_s"] < g(nets[2])["tau_a_mean_s"],
        lambda: " < ".join(f"{g(n)['tau_a_mean_s']:.3f}" for n in nets), timing=True)
    for n in ("exp2-nn522", "exp2-nn5102", "exp2-nn510102", "exp2-nn522-25m"):
        add([n], n, "solved for all seeds, no collision", lambda n=n: solved(g(n)),
            lambda n=n: f"{g(n)['solved']}/{g(n)['seeds']}")
    add(["exp3-explicit", "exp3-auxiliary"], "exp3", "the auxiliary setpoint is smoother",
        lambda: g("exp3-auxiliary")["smoothness_per_m"] < g("exp3-explicit")["smoothness_per_m"],
        lambda: f"{g('exp3-auxiliary')['smoothness_per_m']:.4f} < "
                f"{g('exp3-explicit')['smoothness_per_m']:.4f} (sum |da| per m)")
    add(["exp3-explicit", "exp3-auxiliary"], "exp3", "obstacle points raise tau_a",
        lambda: min(g("exp3-explicit")["tau_a_mean_s"], g("exp3-auxiliary")["tau_a_mean_s"])
        > g("exp2-nn522")["tau_a_mean_s"],
        lambda: f"{g('exp3-explicit')['tau_a_mean_s']:.3f}, {g('exp3-auxiliary')['tau_a_mean_s']:.3f}"
                f" > {g('exp2-nn522')['tau_a_mean_s']:.3f} (exp2 NN-[5,2,2])",
        need=["exp3-explicit", "exp3-auxiliary", "exp2-nn522"], timing=True)
    for n in ("exp3-explicit", "exp3-auxiliary"):
        add([n], n, "solved for all seeds, no collision", lambda n=n: solved(g(n)),
            lambda n=n: f"{g(n)['solved']}/{g(n)['seeds']}")
    add(["exp4"], "exp4", "all 4 waypoints reached in every seed, no collision",
        lambda: solved(g("exp4")), lambda: f"{g('exp4')['solved']}/{g('exp4')['seeds']}")
    add(["exp4"], "exp4", "forward and reverse alternate in every seed",
        lambda: g("exp4")["both_directions_seeds"] == g("exp4")["seeds"],
        lambda: f"{g('exp4')['both_directions_seeds']}/{g('exp4')['seeds']} seeds drive both ways")
    for n in ("exp5-3wp", "exp5-2wp"):
        add([n], n, "solved for all seeds, no collision", lambda n=n: solved(g(n)),
            lambda n=n: f"{g(n)['solved']}/{g(n)['seeds']}")
    add(["exp5-3wp", "exp5-2wp"], "exp5", "the third waypoint is more consistent (range of P)",
        lambda: g("exp5-3wp")["P_range_m"] < g("exp5-2wp")["P_range_m"],
        lambda: f"{g('exp5-3wp')['P_range_m']:.1f} m < {g('exp5-2wp')['P_range_m']:.1f} m")
    add(["exp5-3wp", "exp5-2wp"], "exp5",
        "steering saturates, absolute and rate (at least half the paper's shares)",
        lambda: all(g(n)["a0_saturated_share"] >= 0.5 * PAPER_STEERING[n][0]
                    and g(n)["a0_rate_share"] >= 0.5 * PAPER_STEERING[n][1]
                    for n in ("exp5-3wp", "exp5-2wp")),
        lambda: "; ".join(f"{n}: |a0| sat {g(n)['a0_saturated_share']:.2f}, rate "
                          f"{g(n)['a0_rate_share']:.2f}" for n in ("exp5-3wp", "exp5-2wp")))
    return pd.DataFrame(rows)


def score(num: pd.DataFrame, cl: pd.DataFrame) -> pd.DataFrame:
    """Numbers agreeing and claims holding, per set, in all, and in all on the numbers of the
    target (``"target"``: :data:`TARGET_KINDS`, the control shares left out);
    ``timing_claims_hold`` counts the holding claims that compare tau_a (:func:`claims`)."""
    rows = []
    for name in ("calibration", "test", "all", "target"):
        if name == "all":
            n = num
        elif name == "target":
            n = num[num["kind"].isin(TARGET_KINDS)]
        else:
            n = num[num["set"] == name]
        c = cl if name in ("all", "target") or not len(cl) else cl[cl["set"] == name]
        rows.append(dict(set=name, numbers_agree=int(n["holds"].sum()), numbers=len(n),
                         claims_hold=int(c["holds"].sum()) if len(c) else 0, claims=len(c),
                         timing_claims_hold=int((c["holds"] & c["timing"]).sum()) if len(c) else 0))
    return pd.DataFrame(rows)


def study_score(num: pd.DataFrame, cl: pd.DataFrame) -> int:
    """The study's objective on one reading: numbers agreeing plus claims holding (each claim
    counts as one number)."""
    return int(num["holds"].sum()) + int(cl["holds"].sum())


def closeness(num: pd.DataFrame) -> float:
    """The study's tie-break: the mean of ``|ours - paper| / tolerance`` over the numbers, each
    capped at 10 (a missing number counts 10); smaller is closer."""
    e = (num["ours"] - num["paper"]).abs() / num["tolerance"]
    return float(e.fillna(10.0).clip(upper=10.0).mean()) if len(num) else float("nan")


#: the score of each default the study chose, per set, on its committed runs at the time (written
#: when a default was replaced, since its runs then leave ``data/``; notebook 11)
DEFAULTS_TABLE = REPO / "data" / "fidelity_defaults.csv"


def score_runs(root: Path, names: tuple[str, ...] = CALIBRATION + TEST) -> tuple[pd.DataFrame, list[str]]:
    """The score (:func:`score`) of the runs ``root/<name>/`` of the ten scenarios, and the
    commits they were made at."""
    st, commits = {}, set()
    for name in names:
        summary, traj, meta = store.load_run(Path(root) / name)
        st[name] = stats(summary, traj)
        commits.add(str(meta.get("git_commit", "?")))
    return score(numbers(st), claims(st)), sorted(commits)
