"""How sure are the paper's 10-seed numbers? Per-seed values of many seeds, and the bootstrap
distribution of each printed statistic as the paper computes it from 10 seeds.

The paper prints per-run aggregates over its 10 seeds (:data:`nnsample.studies.paper.PAPER`,
:data:`nnsample.studies.paper.PRINTED`): ``v_min`` is the minimum over all seeds' speeds, ``v_mean``
the mean over all their speed records, ``P_mean`` the mean of the seeds' path lengths, and so
on (:func:`nnsample.planning.metrics.aggregate`, :func:`nnsample.studies.fidelity.stats`).
Here each seed of a larger run is one row of :func:`per_seed` (the same
:func:`~nnsample.studies.fidelity.stats`, on that seed alone), and :data:`QUANTITIES` says how
the paper's statistic reduces those rows:

* ``min`` / ``max`` / ``mean`` of a per-seed column, ``pooled``: the mean weighted by each seed's
  speed records (the mean over all records), ``count``: the number of seeds with the property;
* ``one``: a single seed's value (the paper's time to goal and control shares are those of the
  seed it shows), so its spread is the spread of the per-seed values themselves.

:func:`resample` draws ``k`` seeds with replacement from the ``n`` stored, ``n_boot`` times (one
seeded :class:`numpy.random.Generator`, the same draws for every quantity of a scenario), and
:func:`table` puts the paper's value beside the percentile interval of its statistic.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nnsample.common.paths import REPO, STAGE3_RUNS
from nnsample.experiments import store
from nnsample.nn.config import LEGACY_FIELDS, STAGE6
from nnsample.planning import metrics
from nnsample.studies import fidelity
from nnsample.studies import paper as _paper

#: The scenarios of the 100-seed runs, in a fixed order (their index keys the bootstrap draws).
SCENARIOS = ("exp1", "exp2-nn522", "exp2-nn5102", "exp2-nn510102", "exp2-nn522-25m",
             "exp3-explicit", "exp3-auxiliary", "exp5-3wp")
PAPER_SEEDS = 10
BOOT_SEED = 0
LEVEL = 0.95


@dataclass(frozen=True)
class Quantity:
    """How one printed quantity comes from the per-seed rows: its column, the reducer over the
    seeds, the number of the paper's seeds it summarises and a few words on what it is."""

    column: str
    reducer: str
    paper_seeds: int
    statistic: str


QUANTITIES: dict[str, Quantity] = {
    "v_min_kmh": Quantity("v_min_kmh", "min", PAPER_SEEDS, "min over the seeds' speeds"),
    "v_mean_kmh": Quantity("v_mean_kmh", "pooled", PAPER_SEEDS, "mean over all speed records"),
    "v_max_kmh": Quantity("v_max_kmh", "max", PAPER_SEEDS, "max over the seeds' speeds"),
    "P_min_m": Quantity("path_len_m", "min", PAPER_SEEDS, "shortest path"),
    "P_mean_m": Quantity("path_len_m", "mean", PAPER_SEEDS, "mean path length"),
    "P_max_m": Quantity("path_len_m", "max", PAPER_SEEDS, "longest path"),
    "y_abs_max_m": Quantity("y_abs_max_m", "max", PAPER_SEEDS, "max |y| over the seeds"),
    "tau_a_mean_s": Quantity("tau_a_mean_s", "mean", PAPER_SEEDS, "mean of the seeds' mean tau_a"),
    "solved": Quantity("solved", "count", PAPER_SEEDS,
                       "seeds that solved the mission without collision"),
    "three_point_turns": Quantity("three_point_turns", "count", PAPER_SEEDS,
                                  "seeds with exactly two reversals"),
    "seed0_time_s": Quantity("time_s", "one", 1, "one seed's time to goal"),
    "a1_saturated_share": Quantity("a1_saturated_share", "one", 1,
                                   "one seed's share of steps with |a[1]| >= 0.99"),
    "a0_saturated_share": Quantity("a0_saturated_share", "one", 1,
                                   "one seed's share of steps with |a[0]| >= 0.99"),
}
#: Quantities whose paper value was measured on other hardware (i7-7700K + Titan V).
OTHER_MACHINE = ("tau_a_mean_s",)
PER_SEED_COLUMNS = ("seed", "records", "v_min_kmh", "v_mean_kmh", "v_max_kmh", "path_len_m",
                    "y_abs_max_m", "tau_a_mean_s", "solved", "collisions", "three_point_turns",
                    "time_s", "a1_saturated_share", "a0_saturated_share")


def paper_values(name: str) -> dict[str, float]:
    """The numbers the paper prints for scenario ``name`` that :data:`QUANTITIES` covers
    (:data:`nnsample.studies.paper.PAPER` and :data:`nnsample.studies.paper.FIGURE_DATA`), in the order of
    :data:`QUANTITIES`.  ``solved`` is 10 of 10 for every scenario: printed for experiments 1, 4
    and 5, and the claim :func:`nnsample.studies.fidelity.claims` checks for each of them."""
    printed = {**_paper.PAPER.get(name, {}), **_paper.FIGURE_DATA.get(name, {})}
    got = {q: float(v) for q, v in printed.items() if q in QUANTITIES}
    if name in fidelity.CALIBRATION + fidelity.TEST:  # the claim every scenario is scored on
        got.setdefault("solved", float(PAPER_SEEDS))
    return {q: got[q] for q in QUANTITIES if q in got}


def per_seed(summary: pd.DataFrame, traj: pd.DataFrame, ts: float = 0.1) -> pd.DataFrame:
    """One row per seed (:data:`PER_SEED_COLUMNS`): :func:`nnsample.studies.fidelity.stats` of that seed
    alone (``solved``: 1 when it solved the mission without collision), and its number of speed
    records (the weight of its speeds in the pooled mean)."""
    rows = []
    groups = dict(tuple(traj.groupby("seed", sort=True)))
    for seed in sorted(summary["seed"].astype(int)):
        if seed not in groups:
            raise ValueError(f"seed {seed}: in summary.csv but has no steps record")
        st = fidelity.stats(summary[summary["seed"] == seed], groups[seed], ts)
        rows.append(dict(seed=seed, records=len(groups[seed]), v_min_kmh=st["v_min_kmh"],
                         v_mean_kmh=st["v_mean_kmh"], v_max_kmh=st["v_max_kmh"],
                         path_len_m=st["P_mean_m"], y_abs_max_m=st["y_abs_max_m"],
                         tau_a_mean_s=st["tau_a_mean_s"], solved=int(fidelity.solved(st)),
                         collisions=st["collisions"], three_point_turns=st["three_point_turns"],
                         time_s=st["seed0_time_s"], a1_saturated_share=st["a1_saturated_share"],
                         a0_saturated_share=st["a0_saturated_share"]))
    return pd.DataFrame(rows, columns=list(PER_SEED_COLUMNS))


def reduce(ps: pd.DataFrame, quantity: str, idx: np.ndarray) -> np.ndarray:
    """The statistic ``quantity`` of the seeds ``ps.iloc[idx]``, one value per row of ``idx``
    (shape ``(draws, k)``); a 1-D ``idx`` is one draw and gives a 0-d array."""
    q = QUANTITIES[quantity]
    x = ps[q.column].to_numpy(float)[idx]
    if q.reducer == "min":
        return np.nanmin(x, axis=-1)
    if q.reducer == "max":
        return np.nanmax(x, axis=-1)
    if q.reducer == "mean":
        return np.nanmean(x, axis=-1)
    if q.reducer == "pooled":
        w = ps["records"].to_numpy(float)[idx]
        return (x * w).sum(axis=-1) / w.sum(axis=-1)
    if q.reducer == "count":
        return x.sum(axis=-1)
    if q.reducer == "one":
        return x[..., 0]
    raise ValueError(f"reducer of {quantity}: {q.reducer!r} is none of min, max, mean, pooled, "
                     "count, one")


def draws(n: int, k: int, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """``n_boot`` draws of ``k`` seed indices out of ``n``, with replacement."""
    if n < 1 or k < 1 or n_boot < 1:
        raise ValueError(f"draws: n = {n}, k = {k}, n_boot = {n_boot} must all be >= 1")
    return rng.integers(0, n, size=(n_boot, k))


def interval(values: np.ndarray, level: float = LEVEL) -> tuple[float, float]:
    """The central ``level`` percentile interval of ``values`` (NaNs dropped)."""
    a = (1.0 - level) / 2.0
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if not len(v):
        return math.nan, math.nan
    return float(np.quantile(v, a)), float(np.quantile(v, 1.0 - a))


def tail(values: np.ndarray, paper: float) -> float:
    """The share of ``values`` at or beyond ``paper`` on its side of their median:
    ``min(P(T <= paper), P(T >= paper))``, NaNs dropped (small: the paper's value is rare)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(min((v <= paper).mean(), (v >= paper).mean())) if len(v) else math.nan


def load(dirpath: Path) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]] | None:
    """(summary, trajectories, run.json) of a finished run folder, or None when it holds no
    ``summary.csv`` (absent, or still running). A folder whose seed count differs from what its
    ``run.json`` asked for is an error."""
    d = Path(dirpath)
    if not (d / "summary.csv").exists():
        return None
    summary, traj, meta = store.load_run(d)
    want = int(meta["settings"]["seeds"])
    got = sorted(summary["seed"].astype(int))
    if got != list(range(want)) or sorted(traj["seed"].unique()) != got:
        raise ValueError(f"{d}: run.json asks for seeds 0..{want - 1}, summary.csv holds "
                         f"{len(got)} seeds and the step records {traj['seed'].nunique()}")
    return summary, traj, meta


def load_hundred(name: str, root: Path | None = None) -> tuple[
        tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]] | None, Path]:
    """The 100-seed run of ``name`` to read, and the folder it came from: today's default's in
    ``root`` (``data/seeds100``) when finished, else the stage-3 default's in ``root/stage3``,
    kept until every scenario is rerun; ``(None, root/stage3)`` when neither is finished."""
    root = Path(root) if root is not None else REPO / "data" / "seeds100"
    for folder in (root, root / "stage3"):
        r = load(folder / name)
        if r is not None:
            return r, folder
    return None, root / "stage3"


def scenario_table(name: str, summary: pd.DataFrame, traj: pd.DataFrame, n_boot: int,
                   seed: int = BOOT_SEED, level: float = LEVEL
                   ) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, np.ndarray]]:
    """The rows of :func:`table` for one scenario, its :func:`per_seed` rows, and the bootstrap
    values of each 10-seed statistic (by quantity; for a one-seed quantity, the per-seed values).

    ``ours`` is :func:`nnsample.studies.fidelity.stats` over all seeds (as the score reads it; a seed
    count is counted over the per-seed rows, ``solved`` as :func:`nnsample.studies.fidelity.solved` reads
    a seed: solved without collision), ``ours_seeds0_9`` the same statistic of seeds 0-9 alone
    (of seed 0 for a one-seed quantity); ``boot_lo``/``boot_hi`` the
    ``level`` interval of the paper's statistic over ``paper_seeds`` seeds drawn from ours
    (``n_boot`` draws from ``default_rng([seed, index of the scenario in SCENARIOS])``; for a
    one-seed quantity, exactly the per-seed values' percentiles), ``inside`` whether the paper's
    value lies in it ("not comparable" for tau_a, measured on other hardware), ``tail``
    (:func:`tail`); for means, ``mean_lo``/``mean_hi`` the interval of our all-seed mean
    (:func:`nnsample.planning.metrics.bootstrap_interval`, ``n_boot`` draws, seed ``seed``); for counts,
    the rate with Wilson intervals, ours and the paper's."""
    st = fidelity.stats(summary, traj)
    ps = per_seed(summary, traj)
    n = len(ps)
    key = SCENARIOS.index(name) if name in SCENARIOS else len(SCENARIOS)
    idx10 = draws(n, PAPER_SEEDS, n_boot, np.random.default_rng([seed, key]))
    first, every = np.flatnonzero(ps["seed"].to_numpy() < PAPER_SEEDS), np.arange(n)
    rows, boots = [], {}
    for quantity, paper in paper_values(name).items():
        q = QUANTITIES[quantity]
        if q.paper_seeds == 1:
            b = ps[q.column].to_numpy(float)
        else:
            b = reduce(ps, quantity, idx10[:, :q.paper_seeds])
        boots[quantity] = b
        lo, hi = interval(b, level)
        row = dict(scenario=name, quantity=quantity, statistic=q.statistic, paper=paper,
                   paper_seeds=q.paper_seeds,
                   ours=float(reduce(ps, quantity, every) if q.reducer == "count" else st[quantity]),
                   ours_seeds0_9=float(reduce(ps, quantity, first[:q.paper_seeds])),
                   n_seeds=n, boot_lo=lo, boot_hi=hi,
                   inside="not comparable" if quantity in OTHER_MACHINE
                   else ("yes" if lo <= paper <= hi else "no"),
                   tail=tail(b, paper), n_boot=n_boot if q.paper_seeds > 1 else 0)
        if q.reducer in ("mean", "pooled"):
            row["mean_lo"], row["mean_hi"] = metrics.bootstrap_interval(
                np.arange(n), stat=lambda i, qq=quantity: reduce(ps, qq, i.astype(int)),
                n_boot=n_boot, seed=seed, level=level)
        if q.reducer == "count":
            k = int(row["ours"])
            row["rate"] = k / n
            row["wilson_lo"], row["wilson_hi"] = metrics.wilson_interval(k, n)
            row["paper_rate"] = paper / q.paper_seeds
            row["paper_wilson_lo"], row["paper_wilson_hi"] = metrics.wilson_interval(
                int(paper), q.paper_seeds)
        rows.append(row)
    return pd.DataFrame(rows), ps, boots


TABLE_COLUMNS = ("scenario", "quantity", "statistic", "paper", "paper_seeds", "ours",
                 "ours_seeds0_9", "n_seeds", "boot_lo", "boot_hi", "inside", "tail", "mean_lo",
                 "mean_hi", "rate", "wilson_lo", "wilson_hi", "paper_rate", "paper_wilson_lo",
                 "paper_wilson_hi", "n_boot")


def table(parts: list[pd.DataFrame]) -> pd.DataFrame:
    """The rows of :func:`scenario_table` of several scenarios, in :data:`TABLE_COLUMNS`."""
    t = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    return t.reindex(columns=list(TABLE_COLUMNS))




def _config(meta: dict[str, Any]) -> dict[str, Any]:
    """A run's planner config, with the values of the fields its ``run.json`` predates."""
    return {**LEGACY_FIELDS, **meta["settings"]["config"]}


def which_default(meta: dict[str, Any], name: str, repo: Path | None = None) -> str:
    """Which planner default a run was made with, in words, from its ``run.json`` (``meta``):
    ``"today's default (stage 8b)"`` when its planner settings are those of the committed run
    ``data/<name>/``, ``"stage-6 default"`` when they are those but for :data:`STAGE6`,
    ``"stage-3 default"`` when they are those of ``data/default-stage3/<name>/``
    (:data:`nnsample.common.paths.STAGE3_RUNS`), else ``"another configuration"``."""
    root = Path(repo) if repo is not None else REPO
    config = _config(meta)
    today = root / "data" / name / "run.json"
    if today.exists():
        ref = _config(json.loads(today.read_text()))
        if config == ref:
            return "today's default (stage 8b)"
        if config == {**ref, **STAGE6}:
            return "stage-6 default"
    stage3 = root / STAGE3_RUNS.relative_to(REPO) / name / "run.json"
    if stage3.exists() and _config(json.loads(stage3.read_text())) == config:
        return "stage-3 default"
    return "another configuration"


def provenance(meta: dict[str, Any], name: str, folder: str = "data/seeds100",
               repo: Path | None = None) -> str:
    """``"stage-3 default (data/seeds100/stage3/exp1, commit e4b3eb8)"``: :func:`which_default`,
    where the run is (``folder``) and the commit it was made at (for a figure's title)."""
    return (f"{which_default(meta, name, repo)} ({folder}/{name}, "
            f"commit {meta.get('git_commit', '?')})")


def same_first_seeds(traj: pd.DataFrame, reference: pd.DataFrame, k: int = PAPER_SEEDS) -> bool:
    """Whether seeds ``0..k-1`` of ``traj`` are record for record those of ``reference`` (e.g. a
    100-seed run against the committed 10-seed run of the same scenario): the states, controls
    and waypoints (:data:`nnsample.experiments.store.TRAJ_COLUMNS`), not the measured step times."""
    cols = [c for c in store.TRAJ_COLUMNS if c in reference.columns and c in traj.columns]
    a = traj[traj["seed"] < k][cols].reset_index(drop=True)
    b = reference[reference["seed"] < k][cols].reset_index(drop=True)
    return a.shape == b.shape and bool(((a == b) | (a.isna() & b.isna())).all().all())


#: the columns of :func:`findings`
FINDING_COLUMNS = ("scenario", "n_seeds", "comparable", "outside", "outside_quantities",
                   "inside_quantities", "rates", "mean_excludes_paper", "not_compared")


def findings(table: pd.DataFrame) -> pd.DataFrame:
    """What :func:`table` shows, one row per scenario and a last ``(all)`` row
    (:data:`FINDING_COLUMNS`): of the numbers the paper prints that can be compared (not
    :data:`OTHER_MACHINE`), how many lie outside the 95 % interval of their 10-seed statistic
    and which (``outside_quantities``), which inside, the seed counts (``rates``), the means whose
    100-seed interval excludes the paper's value (an interval of where our planner's mean lies,
    blind to the paper's own 10-seed spread, which the 10-seed interval allows for), and how
    many numbers were not compared (measured on other hardware)."""
    rows = []
    for name, sel in table.groupby("scenario", sort=False):
        comp = sel[sel["inside"] != "not comparable"]
        means = comp[comp["mean_lo"].notna()]
        far = means[(means["paper"] < means["mean_lo"]) | (means["paper"] > means["mean_hi"])]
        rows.append(dict(scenario=name, n_seeds=int(sel["n_seeds"].iloc[0]),
                         comparable=len(comp), outside=int((comp["inside"] == "no").sum()),
                         outside_quantities=comp.loc[comp["inside"] == "no", "quantity"].tolist(),
                         inside_quantities=comp.loc[comp["inside"] == "yes", "quantity"].tolist(),
                         rates=comp.loc[comp["rate"].notna(), "quantity"].tolist(),
                         mean_excludes_paper=far["quantity"].tolist(),
                         not_compared=int((sel["inside"] == "not comparable").sum())))
    out = pd.DataFrame(rows, columns=list(FINDING_COLUMNS))
    if len(out):
        def every(col: str) -> list[str]:
            return [f"{s} {q}" for s, qs in zip(out["scenario"], out[col], strict=True) for q in qs]

        total = dict(scenario="(all)", n_seeds=int(out["n_seeds"].sum()),
                     comparable=int(out["comparable"].sum()), outside=int(out["outside"].sum()),
                     outside_quantities=every("outside_quantities"),
                     inside_quantities=every("inside_quantities"), rates=every("rates"),
                     mean_excludes_paper=every("mean_excludes_paper"),
                     not_compared=int(out["not_compared"].sum()))
        out = pd.concat([out, pd.DataFrame([total])], ignore_index=True)
    return out
