"""``python -m nnsample replay DIR/NAME --seed K``: rerun one stored seed and compare.

The settings in ``run.json`` rebuild the scenario and the planner configuration; the rerun's
states and controls are compared bit for bit with the stored step records (CSV floats round-trip
exactly when read with ``float_precision="round_trip"``).  On the CPU backend a replay is
bit-identical; it reports the first differing step otherwise, and names the CPU that recorded the
run and this one.  Both online planners replay (``nn``, ``mppi``).  The NN sampler's kernels run
with IEEE float32 since :data:`IEEE_SINCE`; a run recorded before it (Taichi's fast math, whose
rounding depends on the CPU) is said to be so when it differs.
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nnsample.experiments import registry
from nnsample.experiments.closed_loop import simulate
from nnsample.nn.runtime import cpu_model
from nnsample.world import scenarios

COLS = ["x", "y", "phi", "v", "a0", "a1", "waypoint"]
#: the commit from which Taichi runs without fast math (nnsample.nn.runtime.TAICHI_OPTIONS)
IEEE_SINCE = "d814e82"


def fast_math_recording(meta: dict) -> bool | None:
    """Was this run recorded before :data:`IEEE_SINCE`, under Taichi's fast math?  None where git
    cannot tell (no repository, an unknown commit)."""
    import subprocess

    from nnsample.common.paths import REPO

    commit = str(meta.get("git_commit") or "").removesuffix("+dirty")
    if not commit:
        return None
    try:
        r = subprocess.run(["git", "-C", str(REPO), "merge-base", "--is-ancestor", IEEE_SINCE,
                            commit], capture_output=True, check=False, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return {0: False, 1: True}.get(r.returncode)


def config_from_dict(d: dict, planner: str = "nn") -> Any:
    """The planner config a run.json records; fields it predates take their legacy values."""
    return registry.get(planner).config_from_dict(d)


def replay(dirpath: Path, seed: int, steps: int | None = None) -> tuple[bool, str]:
    """Rerun seed ``seed`` of the run in ``dirpath`` and compare it with its records: (identical,
    message).  ``steps``: only the first ``steps`` control steps (a run cut short by its time
    limit records the same prefix)."""
    dirpath = Path(dirpath)
    if not (dirpath / "run.json").exists():
        raise ValueError(f"replay: {str(dirpath)!r} holds no run.json")
    meta = json.loads((dirpath / "run.json").read_text())
    st = meta["settings"]
    name = st.get("planner", "nn")
    if name not in registry.ONLINE:
        raise ValueError(f"replay: {str(dirpath)!r} holds a run of planner {name!r}; replay "
                         f"reruns the online planners {registry.ONLINE}")
    stored = dirpath / "seeds" / f"seed_{seed}.csv"
    if not stored.exists():
        raise ValueError(f"replay: seed {seed!r} is not stored under {str(dirpath)!r}")
    from nnsample.nn.runtime import current, init

    backend = meta.get("backend") or {}
    if registry.get(name).taichi and current() is None:
        init(arch=backend.get("arch", "cpu"), threads=backend.get("threads"))
    planner = registry.make(name, config_from_dict(st["config"], name))
    sc = scenarios.get(st["scenario"])
    if st.get("time_limit_s") is not None:  # the run's own cap (store.prepare_run's time_limit_s)
        sc = sc.with_(time_limit_s=float(st["time_limit_s"]))
    old = read_records(stored.read_text())
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
        raise ValueError(f"replay: steps must be a positive integer, got {steps!r}")
    cut = steps is not None and steps < len(old) - 1
    if cut:
        sc = sc.with_(time_limit_s=steps * sc.ts)
        old = old.iloc[:steps]
    res = simulate(sc, planner, seed=seed)
    if cut:
        res.steps = res.steps.iloc[:steps]
    same, first, diff = compare_records(old, read_records(res.steps.to_csv(index=False)))
    if same:
        return True, f"seed {seed}: identical ({len(old)} records)"
    return False, (f"seed {seed}: differs from step {first} (t = {first * res.ts:.1f} s), max "
                   f"|difference| {diff:.3g}; stored {len(old)} records, replay "
                   f"{len(res.steps)}; recorded on {recorded_on(meta)}, replayed on "
                   f"{cpu_model()}" + (f"; recorded at {meta.get('git_commit')}, before "
                                       f"{IEEE_SINCE}, under Taichi's fast math (CPU-dependent "
                                       "rounding)" if registry.get(name).taichi
                                       and fast_math_recording(meta) else ""))


def recorded_on(meta: dict) -> str:
    """The CPU (else the platform) that recorded a run, as its run.json names it."""
    m = meta.get("machine") or {}
    b = meta.get("backend") or {}
    return m.get("cpu") or b.get("device") or m.get("platform") or "an unnamed machine"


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
