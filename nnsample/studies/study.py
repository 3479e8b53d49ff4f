"""``python -m nnsample study``: the fidelity study of notebook 18.

Each *reading* is a set of :class:`~nnsample.nn.config.PlannerConfig` overrides for a choice the
paper leaves open.  Every reading runs on the calibration scenarios (experiments 1 and 2,
:data:`nnsample.studies.fidelity.CALIBRATION`) at the paper's hyperparameters, through the ordinary run
store (per seed, resumable; ``out/<reading>/<scenario>``), and is scored by the declared rule of
:mod:`nnsample.studies.fidelity`.  ``data/fidelity_study.csv`` has one row per reading and scenario with
the score's components, and one ``(claims)`` row per reading with its claims and total.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd

from nnsample.common.paths import REPO
from nnsample.experiments import runner, store
from nnsample.nn.config import LEGACY_FIELDS, quick_config
from nnsample.studies import fidelity

#: The pre-study choices of every field the study varies: a reading is these plus its own
#: overrides, so that a reading means the same after the default has changed.
BEFORE: dict[str, Any] = {**{k: v for k, v in LEGACY_FIELDS.items() if k != "collision"},
                          "reach_rank": "earliest", "sigma_min": 0.01, "sigma_max": 1.0,
                          "restart_init": "chain"}
#: The stage-3 default's own choices (stage 1b's "vv1-binned20"): the later stages' readings are
#: these plus their own overrides (run with "+scaled", the stage-3 default's sigma scaling).
STAGE3 = dict(v_virtual=1.0, reach_rank="binned", reach_bin=20)


def _on_stage3(**kw: Any) -> dict[str, Any]:
    return {**STAGE3, **kw}


#: The readings measured, by name: their overrides of :data:`BEFORE`.
READINGS: dict[str, dict[str, Any]] = {
    "before": {},
    "any": dict(reach_rank="any"),
    "any-drift": dict(reach_rank="any", incumbent="ties_to_new"),
    "earliest-replace": dict(incumbent="replace"),
    "binned20": dict(reach_rank="binned", reach_bin=20),
    "sigma10": dict(sigma_max=10.0),
    "theta0-random": dict(theta_init="random", theta_init_sigma=3.0),
    "independent": dict(restart_init="independent"),
    "vv1": dict(v_virtual=1.0),
    "vv1.5": dict(v_virtual=1.5),
    "binned20-sigma10": dict(reach_rank="binned", reach_bin=20, sigma_max=10.0),
    "vv1.5-binned20": dict(v_virtual=1.5, reach_rank="binned", reach_bin=20),
    "vv1.5-binned20-sigma10": dict(v_virtual=1.5, reach_rank="binned", reach_bin=20,
                                   sigma_max=10.0),
    # stage 1b, added after stage 1: the best stage-1 reading (vv1) refined and combined with
    # the next best
    "vv0.75": dict(v_virtual=0.75),
    "vv1-binned20": _on_stage3(),
    "vv1-sigma10": dict(v_virtual=1.0, sigma_max=10.0),
    "vv1-independent": dict(v_virtual=1.0, restart_init="independent"),
    "vv1-binned20-sigma10": _on_stage3(sigma_max=10.0),
    # stage 4, after the decision: two further readings of what the paper leaves open, each on
    # top of the stage-3 default (run with "+scaled"): the goal deviations in the frame of the
    # rollout's start, and the output layer linear, clipped to [-1, 1]
    "vv1-binned20-start-frame": _on_stage3(feature_frame="start"),
    "vv1-binned20-clip": _on_stage3(output="clip"),
    # stage 5: the stage-3 default with arrivals of the same bin ranked by path length
    # (reach_tie), the lengths in units of 0.01, 0.5 and 2 m (paths within one unit alike, then
    # the index)
    "vv1-binned20-length": _on_stage3(reach_tie="length"),
    "vv1-binned20-length0.5": _on_stage3(reach_tie="length", length_quantum=0.5),
    "vv1-binned20-length2": _on_stage3(reach_tie="length", length_quantum=2.0),
    # and the stage-3 default with sigma at most 0.1 (candidates near the incumbent: straight
    # paths)
    "vv1-binned20-sigma0.1": _on_stage3(sigma_max=0.1),
    # stage 6: theta that keeps moving (the paper's controls saturate and chatter).  On top of
    # the stage-3 default: a new candidate that ties the incumbent's bin replaces it (neutral
    # drift, the hill climber's ">=" acceptance), or the best new candidate always replaces it;
    # each also with narrow (0.1) and wide (10) sigma
    "vv1-binned20-drift": _on_stage3(incumbent="ties_to_new"),
    "vv1-binned20-drift-sigma0.1": _on_stage3(incumbent="ties_to_new", sigma_max=0.1),
    "vv1-binned20-drift-sigma10": _on_stage3(incumbent="ties_to_new", sigma_max=10.0),
    "vv1-binned20-replace": _on_stage3(incumbent="replace"),
    "vv1-binned20-replace-sigma0.1": _on_stage3(incumbent="replace", sigma_max=0.1),
    # sigma at most 0.2, 0.3, 0.5: between stage 5's 0.1 and the stage-3 default's 1
    "vv1-binned20-sigma0.2": _on_stage3(sigma_max=0.2),
    "vv1-binned20-sigma0.3": _on_stage3(sigma_max=0.3),
    "vv1-binned20-sigma0.5": _on_stage3(sigma_max=0.5),
    # stage 5's length ranking (0.01 m) with 1 s bins, and with sigma up to 10
    "vv1-binned10-length": _on_stage3(reach_bin=10, reach_tie="length"),
    "vv1-binned20-length-sigma10": _on_stage3(reach_tie="length", sigma_max=10.0),
    # stage 7: the stage-6 default (the reading above) with wider arrival bins, 3 s and 4 s
    # (the paper's slowest experiment-2 seeds arrive a 2 s bin later than ours), and with paths
    # alike within 2 cm (a lateral swerve of amplitude A over 50 m lengthens the path by about
    # pi^2 A^2 / 200 m: 1 cm allows A = 0.45 m, 2 cm 0.64 m)
    "vv1-binned30-length-sigma10": _on_stage3(reach_bin=30, reach_tie="length", sigma_max=10.0),
    "vv1-binned40-length-sigma10": _on_stage3(reach_bin=40, reach_tie="length", sigma_max=10.0),
    "vv1-binned20-length0.02-sigma10": _on_stage3(reach_tie="length", length_quantum=0.02,
                                                   sigma_max=10.0),
    # and the stage-6 default with stage 4's clipped linear output (the paper's plotted a[1] sits
    # at exactly +-1 or on a plateau near a_idle)
    "vv1-binned20-length-sigma10-clip": _on_stage3(reach_tie="length", sigma_max=10.0,
                                                    output="clip"),
    # every arrival alike, the shortest path wins (no bins: sparse reward, then length), and the
    # stage-6 default with sigma up to 100 and 30 ("unconstrained" sampling of theta)
    "vv1-any-length-sigma10": _on_stage3(reach_rank="any", reach_tie="length", sigma_max=10.0),
    "vv1-binned20-length-sigma100": _on_stage3(reach_tie="length", sigma_max=100.0),
    "vv1-binned20-length-sigma30": _on_stage3(reach_tie="length", sigma_max=30.0),
    # sigma * 18 / |theta| (sigma_scale="inv_params"; run without "+scaled"): the larger networks
    # perturbed less, with and without the clipped output.  NN-[5,2,2]'s draws are those of
    # "+scaled", so its scenarios repeat those runs bit for bit
    "vv1-binned20-length-sigma10-invparams": _on_stage3(reach_tie="length", sigma_max=10.0,
                                                         sigma_scale="inv_params"),
    "vv1-binned20-length-sigma10-clip-invparams": _on_stage3(reach_tie="length", sigma_max=10.0,
                                                              output="clip",
                                                              sigma_scale="inv_params"),
    # stage 8: the stage-6 default (today's) under IEEE float32, aimed at the claims that still
    # fail.  A looser virtual velocity constraint (kappa 1.5 and 2 1/s: the speed may stray
    # further from the goal's while the goal is far) for experiment 2's lowest speeds and
    # experiment 1's faster reversing; drift (a new candidate that ties the incumbent's bin and
    # length replaces it) for the paper's saturated, chattering controls; goal deviations in the
    # rollout's start frame, so that eta is the world-lateral offset the paper's paths settle back
    # from (experiment 2's goal is on the x axis)
    "vv1.5-binned20-length-sigma10": _on_stage3(v_virtual=1.5, reach_tie="length", sigma_max=10.0),
    "vv2-binned20-length-sigma10": _on_stage3(v_virtual=2.0, reach_tie="length", sigma_max=10.0),
    "vv1-binned20-length-sigma10-drift": _on_stage3(reach_tie="length", sigma_max=10.0,
                                                     incumbent="ties_to_new"),
    "vv1-binned20-length-sigma10-start-frame": _on_stage3(reach_tie="length", sigma_max=10.0,
                                                           feature_frame="start"),
}
STAGE_1B = ("vv0.75", "vv1-binned20", "vv1-sigma10", "vv1-independent", "vv1-binned20-sigma10")
STAGE_4 = ("vv1-binned20-start-frame+scaled", "vv1-binned20-clip+scaled")
STAGE_5 = ("vv1-binned20-length+scaled", "vv1-binned20-length0.5+scaled",
           "vv1-binned20-length2+scaled", "vv1-binned20-sigma0.1+scaled")
STAGE_6 = ("vv1-binned20-drift+scaled", "vv1-binned20-drift-sigma0.1+scaled",
           "vv1-binned20-drift-sigma10+scaled", "vv1-binned20-replace+scaled",
           "vv1-binned20-replace-sigma0.1+scaled", "vv1-binned20-sigma0.2+scaled",
           "vv1-binned20-sigma0.3+scaled", "vv1-binned20-sigma0.5+scaled",
           "vv1-binned10-length+scaled", "vv1-binned20-length-sigma10+scaled")
STAGE_7 = ("vv1-binned40-length-sigma10+scaled", "vv1-binned30-length-sigma10+scaled",
           "vv1-binned20-length0.02-sigma10+scaled", "vv1-binned20-length-sigma10-clip+scaled",
           "vv1-any-length-sigma10+scaled", "vv1-binned20-length-sigma30+scaled",
           "vv1-binned20-length-sigma100+scaled")
STAGE_7C = ("vv1-binned20-length-sigma10-invparams", "vv1-binned20-length-sigma10-clip-invparams")
#: stage 8's readings, each run with "+scaled" (the stage-6 default's sigma scaling)
STAGE_8 = ("vv1.5-binned20-length-sigma10+scaled", "vv2-binned20-length-sigma10+scaled",
           "vv1-binned20-length-sigma10-drift+scaled", "vv1-binned20-length-sigma10-start-frame+scaled")
STUDY_COLUMNS = ["stage", "reading", "overrides", "experiment", "seeds", "solved", "collisions",
                 "v_min_kmh", "v_mean_kmh", "v_max_kmh", "P_min_m", "P_mean_m", "P_max_m",
                 "y_abs_max_m", "seed0_time_s", "three_point_turns", "tau_a_mean_s",
                 "numbers_agree", "numbers", "claims_hold", "claims", "score", "error"]


def parse_reading(spec: str) -> tuple[str, dict[str, Any]]:
    """A reading by name (:data:`READINGS`; ``NAME+scaled`` adds ``sigma_scale=
    "inv_sqrt_params"``) or as ``FIELD=VALUE,FIELD=VALUE`` (named after it)."""
    if spec in READINGS:
        return spec, {**BEFORE, **READINGS[spec]}
    if spec.endswith("+scaled") and spec[:-7] in READINGS:  # with sigma_scale="inv_sqrt_params"
        return spec, {**BEFORE, **READINGS[spec[:-7]], "sigma_scale": "inv_sqrt_params"}
    if "=" not in spec:
        raise ValueError(f"study: unknown reading {spec!r}; known: {sorted(READINGS)} or "
                         f"FIELD=VALUE,...")
    name = spec.replace("=", "-").replace(",", "--")
    return name, {**BEFORE, **store.parse_overrides(spec.split(","))}


def delta(overrides: dict[str, Any]) -> dict[str, Any]:
    """What a reading changes with respect to :data:`BEFORE`."""
    return {k: v for k, v in overrides.items() if BEFORE.get(k, object()) != v}


def run_reading(name: str, overrides: dict[str, Any], seeds: int, out: Path,
                scenarios: tuple[str, ...] = fidelity.CALIBRATION, quick: bool = False,
                progress: bool = True) -> dict[str, dict[str, Any]]:
    """Run (or resume) one reading on ``scenarios``; returns their fidelity stats."""
    st = {}
    for sc in scenarios:
        d = runner.run_experiment(sc, seeds=seeds, quick=quick, out=out / name,
                                  config=quick_config() if quick else None,
                                  overrides=overrides, progress=progress, store_as=sc)
        st[sc] = fidelity.load_stats(d)
    return st


def score_rows(name: str, overrides: dict[str, Any], st: dict[str, dict[str, Any]],
               stage: str = "") -> list[dict]:
    """The study's rows of one reading: one per scenario, then its ``(claims)`` row."""
    num, cl = fidelity.numbers(st), fidelity.claims(st)
    rows = []
    for sc, s in st.items():
        n = num[num["experiment"] == sc]
        rows.append(dict(stage=stage, reading=name,
                         overrides=json.dumps(delta(overrides), sort_keys=True), experiment=sc,
                         seeds=s["seeds"], solved=s["solved"],
                         collisions=s["collisions"], v_min_kmh=s["v_min_kmh"],
                         v_mean_kmh=s["v_mean_kmh"], v_max_kmh=s["v_max_kmh"],
                         P_min_m=s["P_min_m"], P_mean_m=s["P_mean_m"], P_max_m=s["P_max_m"],
                         y_abs_max_m=s["y_abs_max_m"], seed0_time_s=s["seed0_time_s"],
                         three_point_turns=s["three_point_turns"],
                         tau_a_mean_s=s["tau_a_mean_s"], numbers_agree=int(n["holds"].sum()),
                         numbers=len(n)))
    rows.append(dict(stage=stage, reading=name,
                     overrides=json.dumps(delta(overrides), sort_keys=True), experiment="(claims)",
                     claims_hold=int(cl["holds"].sum()), claims=len(cl),
                     numbers_agree=int(num["holds"].sum()), numbers=len(num),
                     score=fidelity.study_score(num, cl), error=fidelity.closeness(num),
                     seeds=min(s["seeds"] for s in st.values()),
                     solved=sum(s["solved"] for s in st.values()),
                     collisions=sum(s["collisions"] for s in st.values())))
    return rows


def main(readings: list[str], seeds: int = 5, out: Path | None = None, write: Path | None = None,
         quick: bool = False, scenarios: list[str] | None = None, stage: str = "") -> int:
    out = Path(out) if out else REPO / "tmp" / ("study-quick" if quick else "study")
    scs = tuple(scenarios) if scenarios else fidelity.CALIBRATION
    rows: list[dict] = []
    for spec in readings or list(READINGS):
        name, ov = parse_reading(spec)
        st = run_reading(name, ov, seeds, out, scs, quick=quick)
        rows += score_rows(name, ov, st, stage)
        df = pd.DataFrame(rows, columns=STUDY_COLUMNS)
        if write:
            Path(write).parent.mkdir(parents=True, exist_ok=True)
            df.to_csv(write, index=False)
        tot = df[df["experiment"] == "(claims)"]
        print(tot[["reading", "numbers_agree", "numbers", "claims_hold", "claims", "score",
                   "solved"]].to_string(index=False))
    return 0
