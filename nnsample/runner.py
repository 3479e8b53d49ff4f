"""``python -m nnsample run``: experiments over seeds, saved per seed, resumable.

Layout of ``DIR/NAME/``: ``seeds/seed_K.csv`` (the step records) and ``seeds/seed_K.json`` (the
summary row), each written to a temporary name and renamed, so a run stopped at any point leaves
only complete seeds; ``summary.csv``, ``trajectories.csv`` and ``run.json`` are rebuilt from them
after every seed.  A rerun skips finished seeds (same settings) unless ``force``.  The seeds
run here one after the other, or one Dask task each (``--scheduler``, :mod:`nnsample.cluster`);
either way this process writes the store.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from . import metrics, scenarios
from .closed_loop import SimResult, simulate
from .mission import Scenario
from .paths import REPO
from .sampler import LEGACY_FIELDS, PlannerConfig

TRAJ_COLUMNS = ["seed", "t", "x", "y", "phi", "v", "a0", "a1", "waypoint"]


def paper_config() -> PlannerConfig:
    """n = 20480, H = 200, N_restarts = 15, N_iter_max = 1 (the paper's Table)."""
    return PlannerConfig()


def quick_config() -> PlannerConfig:
    """CI / interactive tries: n = 512, everything else as the paper."""
    return PlannerConfig(n=512)


def git_commit() -> str:
    """The short commit, ``+dirty`` when the code that makes results (the package, the build
    settings) differs from it; results being written (``data/``, ``figures/``) and the notebooks'
    text do not count."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                             capture_output=True, text=True, timeout=10, check=False)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                                "nnsample", "pyproject.toml"],
                               cwd=REPO, capture_output=True, text=True, timeout=10, check=False)
        c = out.stdout.strip() or "unknown"
        return c + ("+dirty" if dirty.stdout.strip() else "")
    except OSError:
        return "unknown"


def config_dict(cfg: Any) -> dict[str, Any]:
    from dataclasses import asdict, is_dataclass

    return asdict(cfg) if is_dataclass(cfg) else dict(cfg)


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def check_out_dir(out: Path) -> Path:
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--out {str(out)!r} is not writable: {exc.strerror or exc}") from None
    return out


def save_seed(dirpath: Path, result: SimResult, extra: dict | None = None) -> dict:
    seeds = dirpath / "seeds"
    seeds.mkdir(parents=True, exist_ok=True)
    row = metrics.summarize(result)
    if extra:
        row.update(extra)
    _atomic_write(seeds / f"seed_{result.seed}.csv", result.steps.to_csv(index=False))
    _atomic_write(seeds / f"seed_{result.seed}.json", json.dumps(row, default=float) + "\n")
    return row


def rebuild(dirpath: Path) -> pd.DataFrame:
    rows, trajs = [], []
    for js in sorted((dirpath / "seeds").glob("seed_*.json"), key=lambda p: int(p.stem[5:])):
        csv = js.with_suffix(".csv")
        if not csv.exists():
            continue
        rows.append(json.loads(js.read_text()))
        df = pd.read_csv(csv)
        df.insert(0, "seed", rows[-1]["seed"])
        trajs.append(df)
    summary = pd.DataFrame(rows)
    if len(rows):
        _atomic_write(dirpath / "summary.csv", summary.to_csv(index=False))
        traj = pd.concat(trajs, ignore_index=True)
        _atomic_write(dirpath / "trajectories.csv", traj[TRAJ_COLUMNS].to_csv(index=False))
    return summary


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """``["reach_rank=any", "n=4096", "layers=5,10,2"]`` -> PlannerConfig field overrides."""
    from dataclasses import fields

    known = {f.name for f in fields(PlannerConfig)} - {"tolerances", "normalisation"}
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set expects FIELD=VALUE, got {item!r}")
        k, v = (s.strip() for s in item.split("=", 1))
        if k not in known:
            raise ValueError(f"--set: unknown PlannerConfig field {k!r}; known: {sorted(known)}")
        if k == "layers":
            out[k] = tuple(int(x) for x in v.split(","))
        elif k == "v_bounds":  # LO,HI in m/s
            try:
                out[k] = tuple(float(x) for x in v.split(","))
            except ValueError:
                raise ValueError(f"--set v_bounds expects LO,HI (m/s), got {v!r}") from None
        elif v in ("True", "False", "true", "false"):
            out[k] = v.lower() == "true"
        else:
            for cast in (int, float):
                try:
                    out[k] = cast(v)
                    break
                except ValueError:
                    continue
            else:
                out[k] = v
    return out


def variant_name(name: str, overrides: dict[str, Any] | None) -> str:
    if not overrides:
        return name
    parts = [f"{k}-{'-'.join(map(str, v)) if isinstance(v, tuple) else v}"
             for k, v in sorted(overrides.items())]
    return name + "--" + "--".join(parts)


def run_experiment(name: str, seeds: int = 10, quick: bool = False, arch: str | None = None,
                   out: Path | None = None, force: bool = False, planner: str = "nn",
                   threads: int | None = None, progress: bool = True,
                   config: PlannerConfig | None = None,
                   overrides: dict[str, Any] | None = None, budget: str = "equal-time",
                   store_as: str | None = None, scheduler: str | None = None) -> Path:
    """Run ``seeds`` seeds of scenario ``name``; returns ``out/name`` (``out/name--field-value``
    with config ``overrides``, ``out/store_as`` when given).  ``scheduler``: None runs the seeds
    here, one after the other; a Dask scheduler address (or ``"local"``, a LocalCluster) runs
    one task per seed there (:mod:`nnsample.cluster`)."""
    plan = prepare_run(name, seeds=seeds, quick=quick, arch=arch, out=out, force=force,
                       planner=planner, threads=threads, config=config, overrides=overrides,
                       budget=budget, store_as=store_as, here=scheduler is None)
    execute([plan], scheduler=scheduler, progress=progress, desc=name)
    return plan.dirpath


# --- one run's seeds: prepare, run one, store one; the same for serial and Dask runs ---------
@dataclass
class RunPlan:
    """A prepared run: its store, what one seed runs, and the seeds left to run."""

    name: str
    dirpath: Path
    scenario: Scenario
    cfg: Any  # PlannerConfig (the NN planner) or None (MPPI builds its own)
    planner: str
    quick: bool
    budget: str
    arch: str | None
    threads: int | None
    seeds: int
    todo: list[int]


def prepare_run(name: str, seeds: int = 10, quick: bool = False, arch: str | None = None,
                out: Path | None = None, force: bool = False, planner: str = "nn",
                threads: int | None = None, config: PlannerConfig | None = None,
                overrides: dict[str, Any] | None = None, budget: str = "equal-time",
                store_as: str | None = None, here: bool = True) -> RunPlan:
    """Check the settings against the store, write ``run.json`` and list the seeds left
    (all with ``force``).  ``here``: the seeds run in this process, which initialises Taichi;
    otherwise workers do (the backend in ``run.json`` is then theirs, see :func:`record_backend`)."""
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds <= 0:
        raise ValueError(f"--seeds must be a positive integer, got {seeds!r}")
    scenario = scenarios.get(name)
    if planner not in ("nn", "mppi"):
        raise ValueError(f"--planner must be 'nn' or 'mppi', got {planner!r}")
    if out is None:
        out = REPO / ("tmp/quick" if quick else "data")
        if planner == "mppi":  # pragma: no cover - needs the optional torch extra
            from .baselines import mppi

            stored = mppi.storage_budget(budget, name, quick)
            if stored != budget:  # the same run: made (or resumed) as the other budget
                print(f"{name}: MPPI {budget} has the same K as {stored}; the one run is "
                      f"{stored}'s, under mppi/{stored}", file=sys.stderr)
                budget = stored
            out = out / "mppi" / stored
    out = check_out_dir(Path(out))
    dirpath = out / (store_as or variant_name(scenario.name, overrides))  # a safe folder name
    dirpath.mkdir(parents=True, exist_ok=True)
    from .runtime import current, init

    info = current()
    if here and planner == "nn" and (info is None or (arch is not None and info.arch != arch)
                                     or (threads is not None and info.threads != threads)):
        info = init(arch=arch, threads=threads)
    cfg = config or (quick_config() if quick else paper_config())
    if scenario.layers is not None:
        cfg = cfg.with_(layers=tuple(scenario.layers))
    if scenario.tolerances is not None:
        cfg = cfg.with_(tolerances=scenario.tolerances)
    if overrides:
        cfg = cfg.with_(**overrides)
    settings = dict(scenario=name, planner=planner, quick=quick, seeds=seeds,
                    budget=budget if planner == "mppi" else None,
                    config=config_dict(cfg) if planner == "nn" else None)
    extra_meta: dict[str, Any] = {}
    if planner == "mppi":  # pragma: no cover - needs the optional torch extra
        from .baselines import mppi

        label, K = mppi.resolve_budget(budget, quick=quick, scenario=name)
        mcfg = mppi.MPPIConfig(K=K, budget=label)
        settings.update(K=K, time_limit_s=scenario.time_limit_s, config=config_dict(mcfg),
                        nn_nominal_K=mppi.NN_NOMINAL_K)
        extra_meta = mppi.versions()
        extra_meta["threads"] = mcfg.threads
    run_json = dirpath / "run.json"
    if run_json.exists() and not force:
        old = json.loads(run_json.read_text())
        no_points = (len(scenario.obstacle_points) == 0 and len(scenario.hidden_points) == 0
                     and scenario.road_bounds is None and scenario.world is None)

        def _norm(d):
            # more (or fewer) seeds extend the same run: the per-seed files are independent
            d = {k: v for k, v in (d or {}).items() if v is not None and k != "seeds"}
            if isinstance(d.get("config"), dict) and planner == "nn":
                # fields a run.json predates had their legacy values (the collision check at
                # the samples only, the pre-study readings); without obstacle points or road
                # bounds the collision check makes no difference
                c = {**LEGACY_FIELDS, **d["config"]}
                if no_points:
                    c.pop("collision")
                d["config"] = c
            return d

        if _norm(old.get("settings")) != _norm(json.loads(json.dumps(settings, default=str))):
            if any((dirpath / "seeds").glob("seed_*.json")):
                raise ValueError(
                    f"{dirpath} holds results with other settings; pass --force to overwrite "
                    f"(old: {old.get('settings')})")
    if force and (dirpath / "seeds").exists():
        for f in (dirpath / "seeds").iterdir():
            f.unlink()
    if here:
        backend = None if info is None or planner != "nn" else dict(
            arch=info.arch, threads=info.threads, device=info.device, source=info.source)
    else:  # until the first seed comes back with its worker's (record_backend)
        backend = None if planner != "nn" else dict(arch=arch, threads=threads, device=None,
                                                    source="dask workers")
    meta = dict(settings=settings, package_version=_version(), git_commit=git_commit(),
                machine=dict(node=platform.node(), platform=platform.platform(),
                             python=platform.python_version(), cpu_count=os.cpu_count()),
                backend=backend, started=None, **extra_meta)
    _atomic_write(run_json, json.dumps(json.loads(json.dumps(meta, default=str)), indent=1) + "\n")
    todo = [k for k in range(seeds) if force or not (dirpath / "seeds" / f"seed_{k}.json").exists()]
    return RunPlan(name=name, dirpath=dirpath, scenario=scenario,
                   cfg=cfg if planner == "nn" else None, planner=planner, quick=quick,
                   budget=budget, arch=arch, threads=threads, seeds=seeds, todo=todo)


def run_seed(plan: RunPlan, k: int) -> tuple[SimResult, float]:
    """Seed ``k`` of ``plan`` (Taichi already initialised); the result and its wall time."""
    t0 = time.perf_counter()
    if plan.planner == "nn":
        res = simulate(plan.scenario, plan.cfg, seed=k)
    else:  # pragma: no cover - needs the optional torch extra
        from .baselines import mppi

        res = mppi.simulate(plan.scenario, seed=k, quick=plan.quick, budget=plan.budget)
    return res, time.perf_counter() - t0


def store_seed(plan: RunPlan, result: SimResult, wall_s: float) -> None:
    """Seed files (atomic), then the run's tables: after every seed, so a stop loses none."""
    save_seed(plan.dirpath, result, dict(wall_s=wall_s))
    rebuild(plan.dirpath)


def record_backend(plan: RunPlan, backend: dict[str, Any]) -> None:
    """``run.json``'s backend: that of the worker which ran a seed of a Dask run."""
    run_json = plan.dirpath / "run.json"
    meta = json.loads(run_json.read_text())
    meta["backend"] = backend
    _atomic_write(run_json, json.dumps(json.loads(json.dumps(meta, default=str)), indent=1) + "\n")


def execute(plans: list[RunPlan], scheduler: str | None = None, progress: bool = True,
            desc: str | None = None) -> None:
    """The seeds left in ``plans``: here one after the other (``scheduler`` None), else one
    Dask task each (:func:`nnsample.cluster.run_plans`)."""
    if scheduler is not None:
        from . import cluster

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
                    store_seed(plan, *run_seed(plan, k))
                    if bar is not None:
                        bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    for plan in plans:
        rebuild(plan.dirpath)
# --- end of the shared seed path ---------------------------------------------------------------


def load(dirpath: Path) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    dirpath = Path(dirpath)
    return (pd.read_csv(dirpath / "summary.csv"), pd.read_csv(dirpath / "trajectories.csv"),
            json.loads((dirpath / "run.json").read_text()))


def _version() -> str:
    from . import __version__

    return __version__
