"""``bench compile``: what a first use waits for, and what each of Taichi's compile options
would save, with whether the kernel's results stay bit-identical.

Each (variant, option) is compiled in a fresh process against an empty offline cache of its own
(a temporary folder, so the user's cache is never touched): the seconds from the import of
``nnsample`` to the end of the warm-up (every kernel a plan launches) are its cold compile.  The same
process then rolls out fixed random candidates (:func:`probe`) and the results of every option
are compared with those of Taichi's defaults, element by element: an option that changes a
single float changes the planner (float32 rounding is part of the committed runs).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: Taichi CompileConfig fields tried (environment variables TI_<FIELD>; several joined by "+"),
#: "" for nnsample's own (IEEE float32, no advanced optimisation: nnsample.nn.runtime.TAICHI_OPTIONS);
#: the first is the reference the others are compared with
OPTIONS = ("", "advanced_optimization=1")
#: and Taichi's defaults (fast math and every pass: nnsample's options until the switch to IEEE
#: arithmetic), with the passes off under fast math: do the floats then depend on the passes?
FAST_OPTIONS = ("fast_math=1+advanced_optimization=1", "fast_math=1+advanced_optimization=0")


def probe(config) -> dict[str, np.ndarray]:
    """Status, value, steps and path length of 4096 fixed random candidates (N(0, 3^2)) rolled
    out from one start towards one goal, without and with 200 random obstacle points."""
    from nnsample.nn.tshc import rollout_taichi

    rs = np.random.default_rng(1)
    th = rs.normal(0.0, 3.0, size=(4096, config.n_params)).astype(np.float32)
    pts = np.column_stack([rs.uniform(0, 60, 200), rs.uniform(-6, 6, 200), rs.uniform(-3, 3, 200),
                           rs.uniform(0, 3, 200)])
    out = {}
    for name, obs in (("free", np.zeros((0, 4))), ("points", pts)):
        r = rollout_taichi(th, np.array([0.0, 0.0, 0.0, 10.0]), 0.0,
                           np.array([40.0, 0.0, 0.0, 10.0]), obs, config)
        for f in ("status", "value", "steps", "length"):
            out[f"{name}_{f}"] = np.asarray(getattr(r, f))
    return out


def _child(fields: dict, out: str) -> None:
    """In the fresh process: time init + warm-up, then save the probe."""
    t0 = time.perf_counter()
    from nnsample.nn.config import PlannerConfig
    from nnsample.nn.engine import RolloutEngine
    from nnsample.nn.runtime import init
    from nnsample.world.model import VehicleParams

    init(arch="cpu")
    cfg = PlannerConfig(**fields)
    RolloutEngine(cfg, VehicleParams(), 64).warmup(notice_after_s=float("inf"))
    seconds = time.perf_counter() - t0
    np.savez(out, seconds=seconds, **probe(cfg))


def measure(fields: dict | None = None, options=OPTIONS) -> list[dict]:
    """Cold compile seconds of the variant ``fields`` (PlannerConfig fields) under each option,
    and how many probe values differ from those of the first option."""
    fields = dict(fields or {})
    rows, ref = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for opt in options:
            env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(Path(tmp) / f"cache{len(rows)}"),
                       NNSAMPLE_TAICHI_OPTIONS="1")
            for kv in filter(None, opt.split("+")):
                k, v = kv.split("=")
                env[f"TI_{k.upper()}"] = v
            out = str(Path(tmp) / f"probe{len(rows)}.npz")
            code = ("import json, sys; from nnsample.experiments.compile_time import _child; "
                    "_child(json.loads(sys.argv[1]), sys.argv[2])")
            r = subprocess.run([sys.executable, "-c", code, json.dumps(fields), out], env=env,
                               capture_output=True, text=True, check=False)
            if r.returncode != 0:
                raise RuntimeError(f"bench compile: option {opt or 'nnsample'!r} failed:\n"
                                   f"{r.stderr[-2000:]}")
            d = dict(np.load(out))
            seconds = float(d.pop("seconds"))
            ref = d if ref is None else ref
            diff = {k: int(np.sum(d[k] != ref[k])) for k in d}
            rows.append(dict(variant=json.dumps(fields, sort_keys=True), option=opt or "nnsample",
                             reference=options[0] or "nnsample", cold_compile_s=seconds,
                             identical=all(v == 0 for v in diff.values()),
                             **{f"differ_{k}": v for k, v in diff.items()}))
    return rows
