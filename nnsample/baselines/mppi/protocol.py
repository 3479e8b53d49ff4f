"""The tuned MPPI protocol: tune (:mod:`.autotuning`), calibrate the budgets (:mod:`.budget`), run
every experiment at both budgets into the one store (:func:`nnsample.runner.run_experiment`,
resumable per seed).  ``python -m nnsample mppi tune|calibrate|protocol|verify [--quick]``."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

from ...paths import REPO


def out_root(quick: bool) -> Path:
    """``data/mppi`` (``tmp/quick/mppi`` in quick mode: never the tracked files)."""
    return REPO / ("tmp/quick/mppi" if quick else "data/mppi")


def quick_problems(experiments: Sequence[str]) -> dict:
    """Tiny tuning problems: one seed, 1 s of mission, K = 32."""
    from .autotuning import Problem

    return {n: Problem(n, seeds=(100,), cap_s=1.0, K=32) for n in experiments}


def verify_protocol(root: Path, experiments: Sequence[str]) -> int:
    """Every stored protocol run through the independent verifier (:mod:`nnsample.verify`);
    writes ``root/verification.csv`` (one row per budget, experiment and seed, the CommonRoad
    rows kept); returns the number of seeds not clean."""
    import pandas as pd

    from ... import verify

    rows, bad = [], 0
    for budget in ("equal-steps", "equal-time"):
        for name in experiments:
            d = Path(root) / budget / name
            if not (d / "run.json").exists():
                continue
            for v in verify.verify_dir(d):
                print(v.line())
                bad += not v.ok
                rows.append(dict(budget=budget, **verify.verdict_row(v)))
    new = pd.DataFrame(rows)
    path = Path(root) / "verification.csv"
    if path.exists():  # keep the rows of runs this protocol does not make
        old = pd.read_csv(path)
        new = pd.concat([old[~old["scenario"].isin(experiments)], new], ignore_index=True)
    new.to_csv(path, index=False)
    return bad


def main(action: str, quick: bool = False, experiments: Sequence[str] | None = None,
         seeds: int = 10) -> int:
    from . import autotuning, budget

    names = list(experiments or budget.EXPERIMENTS)
    unknown = sorted(set(names) - set(budget.EXPERIMENTS))
    if unknown:
        raise ValueError(f"experiments must be among {list(budget.EXPERIMENTS)}, got {unknown}")
    root = out_root(quick)
    t0 = time.perf_counter()
    if action == "tune":
        df = autotuning.tune_all(root / "tuning", names, quick=quick,
                                 problems=quick_problems(names) if quick else None)
        print(df[df["picked"]].to_string(index=False))
    elif action == "calibrate":
        print(budget.calibrate_tuned(root, names, quick=quick).to_string(index=False))
    elif action == "protocol":
        budget.run_protocol(root, names, seeds=seeds, quick=quick)
    elif action == "verify":
        bad = verify_protocol(root, names)
        print(f"{bad} seed(s) not clean")
        return 1 if bad else 0
    print(f"mppi {action} finished in {time.perf_counter() - t0:.0f} s", flush=True)
    return 0
