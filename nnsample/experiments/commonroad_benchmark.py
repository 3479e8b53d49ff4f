"""``python -m nnsample benchmark commonroad``: the NN sampler and its peers on the benchmark scenes.

The scenes are those of ``data/commonroad/benchmark/MANIFEST.csv`` (35 files of CommonRoad's public
repositories, each with its source and licence).  Each (planner variant, scene) is one run of the
store, made exactly as ``python -m nnsample run commonroad:FILE --planner P [--set ...]`` makes it,
under ``OUT/<variant>/<scene>/``: resumable per scene and seed, one Dask task per seed with
``--scheduler``.  The variants:

* ``nn``: the NN sampler at the paper's hyperparameters (the paper's chassis check, no margin)
  with the stage-6 default's virtual velocity constraint, kappa = 1/s (:data:`NN_PINNED`): the
  benchmark was run with it, before stage 8 of the fidelity study raised the default to 2/s;
* ``nn-margin-0.3``: the same with ``safety_margin_m = 0.3`` (the chassis inflated by 0.3 m);
* ``reactive``: CommonRoad's reactive planner (``commonroad-reactive-planner``).

Every run ends when the goal's time window does, or after :data:`TIME_CAP_S` of simulated time
if that comes first (``run.json`` records the cap as ``time_limit_s``).

What makes a run *solved*, and its scores (solution file, feasibility, cost, clearance), are
computed afterwards from the stored runs by :mod:`nnsample.studies.commonroad_benchmark`.  A scene
that cannot be set up (the loader refuses it) is not skipped: it is a row that says why.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nnsample.common.paths import REPO
from nnsample.experiments import registry, runner, store
from nnsample.nn.config import STAGE6

SCENES_DIR = REPO / "data" / "commonroad" / "benchmark"
MANIFEST = SCENES_DIR / "MANIFEST.csv"
OUT = REPO / "data" / "benchmark" / "commonroad"
#: the scenes of the quick benchmark (``--quick``; notebook 19 in quick mode): two short ones, a
#: three-lane road and a two-lane road with a car ahead
QUICK_SCENES = ("ZAM_Tutorial-1_1_T-1", "DEU_IV21-1_2_T-1")
MARGIN_M = 0.3  # the margin variant's: a driver's lateral clearance to a kerb or a parked car
#: every run ends by this simulated time at the latest (the goal's time window may end later:
#: ZAM_Loading_Bay's runs to 1000 s); a goal not reached by then is not reached
TIME_CAP_S = 30.0


@dataclass(frozen=True)
class Variant:
    """One planner as the benchmark runs it: its registry name and config overrides."""

    label: str
    planner: str
    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def margin_m(self) -> float:
        return float(dict(self.overrides).get("safety_margin_m", 0.0))


#: what the NN variants fix beyond the default: the stage-6 default's kappa, with which every
#: stored run of theirs was made (drop it, and rerun with --force, to benchmark today's default)
NN_PINNED = tuple(STAGE6.items())
VARIANTS: dict[str, Variant] = {v.label: v for v in (
    Variant("nn", "nn", NN_PINNED),
    Variant(f"nn-margin-{MARGIN_M:g}", "nn", (("safety_margin_m", MARGIN_M),) + NN_PINNED),
    Variant("reactive", "reactive"),
)}


@dataclass(frozen=True)
class Scene:
    """A benchmark scene: its file, the planning problem (None: the file's only one), its name
    (the file's stem, ``-p<ID>`` with a problem) and where it came from."""

    file: Path
    problem: int | None
    name: str
    source: str
    licence: Path

    @property
    def spec(self) -> str:
        """The scenario name ``scenarios.get`` takes."""
        rel = self.file.relative_to(REPO) if self.file.is_relative_to(REPO) else self.file
        return f"commonroad:{rel}" + ("" if self.problem is None else f":{self.problem}")


def load_manifest(path: Path = MANIFEST) -> list[Scene]:
    """The scenes of a manifest (columns file, planning_problem, source_repository, source_path,
    source_commit, licence; paths relative to the manifest's folder), each file and licence
    checked to exist."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"benchmark manifest {str(path)!r} does not exist")
    out = []
    with path.open(newline="") as f:
        for i, row in enumerate(csv.DictReader(f), start=2):
            missing = {"file", "planning_problem", "source_repository", "licence"} - set(row)
            if missing:
                raise ValueError(f"{path}: no column {sorted(missing)[0]!r}")
            file = (path.parent / row["file"]).resolve()
            lic = (path.parent / row["licence"]).resolve()
            for what, p in (("file", file), ("licence", lic)):
                if not p.exists():
                    raise ValueError(f"{path}, line {i}: {what} {row[what]!r} does not exist")
            pid = row["planning_problem"].strip()
            if pid and not pid.isdigit():
                raise ValueError(f"{path}, line {i}: planning_problem must be an integer, got {pid!r}")
            problem = int(pid) if pid else None
            name = file.stem.removesuffix(".cr") + ("" if problem is None else f"-p{problem}")
            out.append(Scene(file, problem, name, f"{row['source_repository']}:{row.get('source_path', '')}",
                             lic))
    names = [s.name for s in out]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"{path}: scene names must be unique, got {sorted(dup)[0]!r} twice")
    return out


def select(scenes: list[Scene], names: list[str] | None) -> list[Scene]:
    """The scenes named (all where ``names`` is None); an unknown name is an error naming it."""
    if not names:
        return scenes
    by = {s.name: s for s in scenes}
    unknown = [n for n in names if n not in by]
    if unknown:
        raise ValueError(f"--scenes: unknown scene {unknown[0]!r}; known: {', '.join(by)}")
    return [by[n] for n in names]


def variants(labels: list[str] | None) -> list[Variant]:
    """The variants named (all where ``labels`` is None)."""
    if not labels:
        return list(VARIANTS.values())
    unknown = [v for v in labels if v not in VARIANTS]
    if unknown:
        raise ValueError(f"--planners: unknown variant {unknown[0]!r}; known: {', '.join(VARIANTS)}")
    return [VARIANTS[v] for v in labels]


def prepare(scenes: list[Scene], chosen: list[Variant], seeds: int, quick: bool, out: Path,
            force: bool = False, here: bool = True) -> tuple[list[store.RunPlan], list[dict]]:
    """The runs left to do, and one row per (variant, scene) that could not be set up."""
    plans, failed = [], []
    for v in chosen:
        entry = registry.get(v.planner)
        for sc in scenes:
            kw = dict(seeds=seeds, quick=quick, out=Path(out) / v.label, force=force,
                      planner=v.planner, overrides=dict(v.overrides) or None, store_as=sc.name,
                      time_limit_s=TIME_CAP_S)
            try:
                if entry.plans is not None:
                    raise ValueError(f"planner {v.planner!r} stores its runs in its own record "
                                     "format; the benchmark takes planners whose seeds are step tables")
                plans.append(store.prepare_run(sc.spec, here=here, **kw))
            except (ValueError, RuntimeError) as exc:  # the loader (or the planner) refused it
                failed.append(dict(variant=v.label, scene=sc.name, reason=str(exc)))
    return plans, failed


def run(scenes: list[str] | None = None, planners: list[str] | None = None, seeds: int = 1,
        quick: bool = False, out: Path | None = None, force: bool = False,
        scheduler: str | None = None, progress: bool = True,
        manifest: Path = MANIFEST) -> tuple[Path, list[dict]]:
    """Run what is left of the benchmark; returns its folder and the scenes that could not be set
    up.  ``quick``: the planners' quick settings on :data:`QUICK_SCENES` unless ``scenes`` names
    others, into ``tmp/quick/benchmark/commonroad`` unless ``out`` is given."""
    all_scenes = load_manifest(manifest)
    chosen = select(all_scenes, scenes or (list(QUICK_SCENES) if quick else None))
    out = Path(out) if out is not None else (REPO / "tmp" / "quick" / "benchmark" / "commonroad"
                                             if quick else OUT)
    plans, failed = prepare(chosen, variants(planners), seeds, quick, out, force,
                            here=scheduler is None)
    own = [p for p in plans if registry.get(p.planner).taichi]
    foreign = [p for p in plans if not registry.get(p.planner).taichi]
    runner.execute(own, scheduler=scheduler, progress=progress, desc="benchmark commonroad")
    if scheduler is not None:
        runner.execute(foreign, scheduler=scheduler, progress=progress, desc="benchmark commonroad")
    else:
        for plan in foreign:
            for k in plan.todo:
                run_isolated(plan, k)
    return out, failed


def _run_and_store(plan: store.RunPlan, k: int) -> None:
    store.store_seed(plan, *store.run_seed(plan, k))


def run_isolated(plan: store.RunPlan, k: int) -> int:
    """Seed ``k`` of a peer whose native code may crash the process (the reactive planner's
    curvilinear frame and collision checker are C++): run in a child process; a crash is
    recorded in the run's ``crashed.json`` (seed -> how it ended), not fatal to the benchmark.
    Returns the child's exit code."""
    import multiprocessing as mp

    proc = mp.get_context("spawn").Process(target=_run_and_store, args=(plan, k))
    proc.start()
    proc.join()
    path = plan.dirpath / "crashed.json"
    crashed = json.loads(path.read_text()) if path.exists() else {}
    if proc.exitcode != 0:
        how = (f"killed by signal {-proc.exitcode}" if proc.exitcode < 0
               else f"exit code {proc.exitcode}")
        crashed[str(k)] = f"planner crashed ({how})"
    else:
        crashed.pop(str(k), None)
    if crashed:
        path.write_text(json.dumps(crashed, indent=1) + "\n")
    elif path.exists():
        path.unlink()
    return proc.exitcode


def crashes(dirpath: Path) -> dict[int, str]:
    """The seeds of a run whose planner crashed (:func:`run_isolated`), with how."""
    path = Path(dirpath) / "crashed.json"
    return {int(k): v for k, v in json.loads(path.read_text()).items()} if path.exists() else {}
