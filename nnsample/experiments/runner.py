"""``python -m nnsample run`` and ``sweep``: experiments over seeds into the store
(:mod:`nnsample.experiments.store`), resumable.  The seeds run here one after the other, or one Dask task each
(``--scheduler``, :mod:`nnsample.experiments.cluster`); either way this process writes the store.  A sweep
runs the cartesian product of config grids, each variant stored as ``run --set`` stores it.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path
from typing import Any

import pandas as pd

from nnsample.experiments import registry, store
from nnsample.nn.config import paper_config, quick_config
from nnsample.planning import metrics


def run_experiment(name: str, seeds: int = 10, quick: bool = False, arch: str | None = None,
                   out: Path | None = None, force: bool = False, planner: str = "nn",
                   threads: int | None = None, progress: bool = True,
                   config: Any = None,
                   overrides: dict[str, Any] | None = None, budget: str = "equal-time",
                   store_as: str | None = None, scheduler: str | None = None,
                   time_limit_s: float | None = None, offline: dict | None = None) -> Path:
    """Run ``seeds`` seeds of scenario ``name``; returns ``out/name`` (``out/name--field-value``
    with config ``overrides``, ``out/store_as`` when given).  ``scheduler``: None runs the seeds
    here, one after the other; a Dask scheduler address (or ``"local"``, a LocalCluster) runs
    one task per seed there (:mod:`nnsample.experiments.cluster`).  An offline planner (RRT)
    runs one plan per record group; ``offline``: what its ``plans`` take beside (RRT:
    ``combinations``, ``resume``)."""
    entry = registry.get(planner)
    if entry.plans is not None:  # an offline planner's runs, one per record group (RRT: planner and space)
        plans = entry.prepare_plans(name, seeds, config, overrides, out, force,
                                    **(offline or {}))
    else:
        plans = [store.prepare_run(name, seeds=seeds, quick=quick, arch=arch, out=out,
                                   force=force, planner=planner, threads=threads, config=config,
                                   overrides=overrides, budget=budget, store_as=store_as,
                                   here=scheduler is None, time_limit_s=time_limit_s)]
    execute(plans, scheduler=scheduler, progress=progress, desc=name)
    return plans[0].dirpath


def execute(plans: list[store.RunPlan], scheduler: str | None = None, progress: bool = True,
            desc: str | None = None) -> None:
    """The seeds left in ``plans``: here one after the other (``scheduler`` None), else one
    Dask task each (:func:`nnsample.experiments.cluster.run_plans`)."""
    if scheduler is not None:
        from nnsample.experiments import cluster

        cluster.run_plans(plans, scheduler, progress=progress, desc=desc)
    else:
        bar = None
        if progress:
            from tqdm.auto import tqdm

            total = sum(p.seeds for p in plans)
            bar = tqdm(total=total, initial=total - sum(len(p.todo) for p in plans),
                       desc=desc, unit="seed")
        try:
            for plan in plans:
                for k in plan.todo:
                    store.store_seed(plan, *store.run_seed(plan, k))
                    if bar is not None:
                        bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    for plan in plans:
        if registry.get(plan.planner).record is None:  # an offline run's tables are its own
            store.rebuild(plan.dirpath)


# --- sweeps: the cartesian product of config grids, as ``run --set`` stores each ---------------
def parse_grid(items: list[str]) -> dict[str, list[Any]]:
    """``["n=256,512", "reach_rank=any,earliest"]`` -> ``{"n": [256, 512], ...}``; values are
    cast as ``run --set`` casts them; ``layers`` values are separated by ``;``
    (``layers=5,2,2;5,10,2``)."""
    grid: dict[str, list[Any]] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--grid expects FIELD=V1,V2,..., got {item!r}")
        field, values = (s.strip() for s in item.split("=", 1))
        if field in grid:
            raise ValueError(f"--grid: field {field!r} given twice")
        parts = [v.strip() for v in values.split(";" if field == "layers" else ",")]
        if not field or not values or any(not v for v in parts):
            raise ValueError(f"--grid {item!r}: a field and non-empty values are needed")
        try:
            grid[field] = [store.parse_overrides([f"{field}={v}"])[field] for v in parts]
        except ValueError as exc:
            raise ValueError(f"--grid {item!r}: {exc}".replace("--set: ", "")) from None
        if len(set(map(str, grid[field]))) != len(grid[field]):
            raise ValueError(f"--grid {item!r}: a value is given twice")
    if not grid:
        raise ValueError("sweep needs at least one --grid FIELD=V1,V2,...")
    return grid


def variants(grid: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """The cartesian product of ``grid``: one overrides dict per variant."""
    fields = list(grid)
    return [dict(zip(fields, vs, strict=True)) for vs in itertools.product(*grid.values())]


def sweep(name: str, grid: dict[str, list[Any]], seeds: int, scheduler: str | None = None,
          quick: bool = False, out: Path | None = None, force: bool = False,
          arch: str | None = None, threads: int | None = None,
          progress: bool = True) -> pd.DataFrame:
    """Every (variant, seed) of ``grid`` on scenario ``name``, each variant stored where
    ``run NAME --set ...`` stores it; every variant is prepared (checked) before any seed runs.
    Returns one row per variant: seeds, solved, collisions, mean tau_a, mean path length."""
    base = quick_config() if quick else paper_config()
    for ov in variants(grid):  # every value checked before any store is touched
        base.with_(**ov)
    plans = [store.prepare_run(name, seeds=seeds, quick=quick, arch=arch, out=out, force=force,
                                threads=threads, overrides=ov, here=scheduler is None)
             for ov in variants(grid)]
    execute(plans, scheduler=scheduler, progress=progress, desc=f"sweep {name}")
    rows = []
    for plan in plans:
        summary, traj, _ = store.load_run(plan.dirpath)
        agg = metrics.aggregate(summary, traj)
        rows.append(dict(variant=plan.dirpath.name, seeds=agg["seeds"], solved=agg["solved"],
                         collisions=agg["collisions"], tau_a_mean_s=agg["tau_a_mean_s"],
                         P_mean_m=agg["P_mean_m"]))
    table = pd.DataFrame(rows)
    table.attrs["out"] = str(plans[0].dirpath.parent)
    return table


def sweep_main(name: str, grid_items: list[str], seeds: int, scheduler: str | None = None,
               quick: bool = False, out: Path | None = None, force: bool = False,
               arch: str | None = None, threads: int | None = None) -> int:
    """``python -m nnsample sweep``: run the sweep, print its table and where it is stored."""
    table = sweep(name, parse_grid(grid_items), seeds, scheduler=scheduler, quick=quick, out=out,
                  force=force, arch=arch, threads=threads)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"stored under {table.attrs['out']}")
    sys.stdout.flush()
    return 0
