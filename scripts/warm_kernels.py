"""Compile the rollout kernels the tests and notebooks build into Taichi's offline cache, each
variant once, several at a time (what `make test` runs before pytest).

Most of a cold `make test` is Taichi compiling kernels, one core per process. Without this step
every pytest worker and every subprocess a test starts (Dask workers, the 1-and-2-thread check,
the browser's notebook kernel) compiles the default kernel again, because a process writes its
compiled kernels to the cache only when Taichi shuts down. Here each variant is compiled in a
process of its own, which exits (and writes its cache) as soon as that variant is built.

The variants are those the test suite builds (``NNSAMPLE_KERNEL_LOG=FILE make test`` lists
them, one JSON line per variant and process); a variant missing here is still compiled where it
is used, so the list only costs or saves time. Usage: ``python scripts/warm_kernels.py [-j N]``.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

#: (PlannerConfig fields, record, Taichi CPU threads or None for the default): the longest
#: compiles first.  The thread count is part of Taichi's cache key: the Dask workers and the
#: 1-and-2-thread check run single-threaded.
VARIANTS: list[tuple[dict, bool, int | None]] = [
    ({}, True, None),
    ({}, False, None),
    ({}, False, 1),
    ({"safety_margin_m": 0.3}, False, None),  # tests/test_margin.py (the margin is compiled in)
    ({"collision": "samples"}, False, None),
    ({"lanes": 5}, False, None),
    ({"layers": (5, 10, 10, 2)}, True, None),
    ({"lanes": 4}, False, None),
    ({"layers": (5, 10, 2)}, True, None),
    ({"layers": (5, 10, 2)}, False, None),
    ({"lanes": 1}, False, None),
]


def warm(fields: dict, record: bool, threads: int | None) -> tuple[str, float]:
    """Build one variant's engine and launch every kernel a plan launches (its warm-up)."""
    t0 = time.perf_counter()
    import nnsample as ns
    from nnsample.nn.engine import RolloutEngine
    from nnsample.nn.runtime import reset

    ns.init(arch="cpu", threads=threads)
    cfg = ns.PlannerConfig(n=64, **fields)
    RolloutEngine(cfg, ns.VehicleParams(), cfg.n, record=record).warmup()
    reset()  # Taichi writes the compiled kernels to its offline cache here
    name = f"{fields or 'default'}{' record' if record else ''}"
    return name + (f" {threads} thread(s)" if threads else ""), time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    jobs = ap.parse_args().jobs
    os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")
    t0 = time.perf_counter()
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, max_tasks_per_child=1) as ex:
        futures = [ex.submit(warm, *v) for v in VARIANTS]
        for fut in as_completed(futures):
            name, s = fut.result()
            print(f"warm_kernels: {name}: {s:.0f} s", flush=True)
    print(f"warm_kernels: {len(VARIANTS)} variants in {time.perf_counter() - t0:.0f} s "
          f"on {jobs} processes", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
