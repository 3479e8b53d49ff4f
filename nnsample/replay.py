"""``python -m nnsample replay DIR/NAME --seed K``: rerun one stored seed and compare.

The settings in ``run.json`` rebuild the scenario and the planner configuration; the rerun's
states and controls are compared bit for bit with the stored step records (CSV floats round-trip
exactly when read with ``float_precision="round_trip"``).  On the CPU backend a replay is
bit-identical; it reports the first differing step otherwise.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pandas as pd

from . import scenarios
from .closed_loop import simulate
from .features import Normalisation, Tolerances
from .sampler import LEGACY_FIELDS, PlannerConfig

COLS = ["x", "y", "phi", "v", "a0", "a1", "waypoint"]


def config_from_dict(d: dict) -> PlannerConfig:
    """The PlannerConfig of a run.json; fields it predates take their legacy values."""
    d = {**LEGACY_FIELDS, **d}
    d["tolerances"] = Tolerances(**d["tolerances"])
    d["normalisation"] = Normalisation(**d["normalisation"])
    d["layers"] = tuple(d["layers"])
    return PlannerConfig(**d)


def replay(dirpath: Path, seed: int) -> tuple[bool, str]:
    dirpath = Path(dirpath)
    if not (dirpath / "run.json").exists():
        raise ValueError(f"replay: {str(dirpath)!r} holds no run.json")
    meta = json.loads((dirpath / "run.json").read_text())
    st = meta["settings"]
    if st.get("planner", "nn") != "nn":
        raise ValueError(f"replay supports the NN planner only, got planner={st.get('planner')!r}")
    stored = dirpath / "seeds" / f"seed_{seed}.csv"
    if not stored.exists():
        raise ValueError(f"replay: seed {seed!r} is not stored under {str(dirpath)!r}")
    from .runtime import current, init

    backend = meta.get("backend") or {}
    if current() is None:
        init(arch=backend.get("arch", "cpu"), threads=backend.get("threads"))
    res = simulate(scenarios.get(st["scenario"]), config_from_dict(st["config"]), seed=seed)
    old = read_records(stored.read_text())
    same, first, diff = compare_records(old, read_records(res.steps.to_csv(index=False)))
    if same:
        return True, f"seed {seed}: identical ({len(old)} records)"
    return False, (f"seed {seed}: differs from step {first} (t = {first * 0.1:.1f} s), max "
                   f"|difference| {diff:.3g}; stored {len(old)} records, replay "
                   f"{len(res.steps)}")


def read_records(csv_text: str) -> pd.DataFrame:
    """Step records from CSV text, exactly: pandas' default float parser can be 1 ulp off."""
    return pd.read_csv(io.StringIO(csv_text), float_precision="round_trip")


def compare_records(old: pd.DataFrame, new: pd.DataFrame) -> tuple[bool, int, float]:
    """(identical, first differing step, max |difference|) of the states and controls."""
    n = min(len(old), len(new))
    a, b = old[COLS].to_numpy()[:n], new[COLS].to_numpy()[:n]
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    if len(old) == len(new) and same.all():
        return True, n, 0.0
    bad = np.nonzero(~same.all(axis=1))[0]
    return False, int(bad[0]) if len(bad) else n, float(np.nanmax(np.abs(a - b)))
