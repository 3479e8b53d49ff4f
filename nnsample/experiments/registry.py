"""Every planner by name, in one place: the store, the runner, replay and the CLI choose a planner
only through :data:`PLANNERS` and :func:`get`.

An :class:`Entry` names, as ``"module:attribute"`` paths, what a planner is made of: its config
class, the planner class (built as ``PlannerClass(config)``), how a named run sets its config
(``run_config``) and what versions it records.  The paths are resolved when first used, here and
nowhere else, so that a planner whose optional extra is not installed (``mppi``: torch,
``rrt``: OMPL, ``reactive``: commonroad-reactive-planner) is listed but only fails, with the
extra's name, when it is asked for.
"""

from __future__ import annotations

import importlib
from dataclasses import asdict, dataclass, fields, is_dataclass
from typing import Any

from nnsample.nn.config import paper_config, quick_config
from nnsample.planning.contract import OfflinePlanner, OnlinePlanner
from nnsample.world import scenarios
from nnsample.world.features import Normalisation, Tolerances


@dataclass(frozen=True)
class RunConfig:
    """What a named run of one planner records: its ``config``, the extra ``settings`` of
    ``run.json`` (beside scenario, planner, quick, seeds), extra provenance (``meta``: library
    versions) and where the run is stored (``out``: None for the default)."""

    config: Any
    settings: dict
    meta: dict
    out: Any = None
    budget: str | None = None


@dataclass(frozen=True)
class Entry:
    """One planner: ``kind`` ``"online"`` (driven by the closed loop) or ``"offline"``
    (``plan(scenario, seed) -> SimResult``); the rest are ``"module:attribute"`` paths."""

    name: str
    kind: str
    summary: str
    config: str
    planner: str
    run_config: str | None = None  # an online planner's named-run config (Entry.prepare)
    versions: str | None = None
    extra: str | None = None
    legacy: str | None = None  # a dict of fields older run.json files lack, with their values
    taichi: bool = False  # runs on the Taichi runtime (nnsample.init), recorded as the backend
    record: str | None = None  # its own seed record and tables (None: the online planners')
    plans: str | None = None  # an offline planner's prepared runs, one per record group
    report: str | None = None  # an offline planner's table after ``run NAME --planner NAME``

    def _load(self, path: str) -> Any:
        module, attr = path.split(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except ModuleNotFoundError as exc:
            if self.extra is None or exc.name is None or exc.name.startswith("nnsample"):
                raise
            raise ModuleNotFoundError(
                f"planner {self.name!r} needs the optional extra {self.extra!r} "
                f"(pip install -e '.[{self.extra}]'; missing module {exc.name!r})") from None

    def config_class(self) -> type:
        return self._load(self.config)

    def make(self, config: Any = None, **variant: Any) -> Any:
        """The planner with ``config`` (None: the config class's defaults); ``variant``: what an
        offline planner is built with beside it (RRT: ``planner``, ``space``)."""
        return self._load(self.planner)(config, **variant)

    def write_record(self, plan: Any, result: Any) -> None:
        """Store one seed of ``plan`` in this planner's own record format."""
        self._load(self.record)(plan, result)

    def prepare_plans(self, name: str, seeds: int, config: Any, overrides: dict | None,
                      out: Any, force: bool, **kw: Any) -> list:
        """An offline planner's prepared runs (one :class:`~nnsample.experiments.store.RunPlan`
        per record group)."""
        return self._load(self.plans)(name, seeds, config, overrides, out, force, **kw)

    def prepare(self, name: str, scenario: Any, quick: bool, config: Any,
                overrides: dict | None, budget: str | None, out: Any) -> RunConfig:
        """The config and ``run.json`` settings of a named run (``run NAME --planner ...``)."""
        if self.run_config is None:
            raise ValueError(f"planner {self.name!r} is {self.kind}: its runs are prepared by its "
                             f"registry entry's plans (nnsample.experiments.runner.run_experiment)")
        return self._load(self.run_config)(name, scenario, quick, config, overrides, budget, out)

    def run_and_report(self, name: str, seeds: int, out: Any, overrides: dict | None,
                       force: bool, **kw: Any) -> int:
        """An offline planner's ``run NAME``: its runs, then its table."""
        return self._load(self.report)(name, seeds, out=out, overrides=overrides, force=force,
                                       **kw)

    def library_versions(self) -> dict:
        """The versions of the libraries a run of this planner depends on, for run.json."""
        return self._load(self.versions)() if self.versions else {}

    def legacy_fields(self) -> dict:
        return dict(self._load(self.legacy)) if self.legacy else {}

    def config_from_dict(self, d: dict) -> Any:
        """The config a ``run.json`` records (fields it predates take their legacy values)."""
        cls = self.config_class()
        d = {**self.legacy_fields(), **d}
        for key, kind in (("tolerances", Tolerances), ("normalisation", Normalisation)):
            if isinstance(d.get(key), dict):
                d[key] = kind(**d[key])
        types = {f.name: f.type for f in fields(cls)}
        for key, value in list(d.items()):
            if isinstance(value, list) and "tuple" in str(types.get(key, "")):
                d[key] = tuple(value)
        return cls(**d)


ENTRIES: dict[str, Entry] = {e.name: e for e in (
    Entry("nn", "online", "the NN sampler: TSHC in the parameter space of the network (the paper)",
          config="nnsample.nn.config:PlannerConfig", planner="nnsample.nn.planner:NNPlanner",
          run_config="nnsample.experiments.registry:nn_run_config", legacy="nnsample.nn.config:LEGACY_FIELDS",
          taichi=True),
    Entry("mppi", "online", "MPPI on pytorch-mppi: sampling control sequences",
          config="nnsample.baselines.mppi.config:MPPIConfig",
          planner="nnsample.baselines.mppi.planner:MPPIPlanner",
          run_config="nnsample.experiments.mppi.budget:run_settings",
          versions="nnsample.baselines.mppi.planner:versions", extra="mppi"),
    Entry("rrt", "offline", "OMPL's RRT family, geometric and kinodynamic (one config each)",
          config="nnsample.baselines.rrt.config:RRTConfig",
          planner="nnsample.baselines.rrt.planner:RRTPlanner",
          versions="nnsample.baselines.rrt.planner:versions", extra="rrt",
          record="nnsample.experiments.rrt.protocol:store_seed",
          plans="nnsample.experiments.rrt.protocol:prepare",
          report="nnsample.experiments.rrt.protocol:report"),
    Entry("reactive", "offline", "CommonRoad's reactive planner (sampling in the Frenet frame), "
          "CommonRoad scenes only",
          config="nnsample.baselines.reactive.config:ReactiveConfig",
          planner="nnsample.baselines.reactive.planner:ReactivePlanner",
          run_config="nnsample.experiments.registry:reactive_run_config",
          versions="nnsample.baselines.reactive.planner:versions", extra="commonroad"),
)}
PLANNERS = tuple(ENTRIES)
ONLINE = tuple(n for n, e in ENTRIES.items() if e.kind == "online")


def get(name: str) -> Entry:
    """The registry entry of planner ``name``."""
    if name not in ENTRIES:
        raise ValueError(f"planner must be one of {PLANNERS}, got {name!r}")
    return ENTRIES[name]


def make(name: str, config: Any = None) -> Any:
    """The planner ``name`` with ``config`` (None: its defaults)."""
    return get(name).make(config)


def entry_of(config: Any) -> Entry | None:
    """The entry whose config class ``config`` is an instance of (None if none is)."""
    path = f"{type(config).__module__}:{type(config).__qualname__}"
    return next((e for e in ENTRIES.values() if e.config == path), None)


def online(planner: Any) -> OnlinePlanner:
    """``planner`` as an online planner: an online planner as it is; a registered online
    planner's config builds that planner (None: the NN sampler at the paper's settings)."""
    if planner is None:
        return make("nn")
    if isinstance(planner, OnlinePlanner):
        return planner
    entry = entry_of(planner)
    if entry is not None and entry.kind == "online":
        return entry.make(planner)
    if isinstance(planner, OfflinePlanner) or (entry is not None and entry.kind == "offline"):
        raise ValueError(f"{type(planner).__name__} is an offline planner: call its "
                         f"plan(scenario, seed), not the closed loop")
    raise ValueError(f"planner must be an online planner (reset, act) or the config of one "
                     f"({', '.join(ONLINE)}), got {planner!r}")


def nn_run_config(name: str, scenario: Any, quick: bool, config: Any, overrides: dict | None,
                  budget: str | None, out: Any) -> RunConfig:
    """A named NN run's config: the experiment's own NN settings
    (:func:`nnsample.world.scenarios.nn_config`) on the paper's hyperparameters (n = 512 in quick
    mode), the scenario's tolerances, then ``overrides``."""
    cfg = scenarios.nn_config(name, config or (quick_config() if quick else paper_config()))
    if scenario.tolerances is not None:
        cfg = cfg.with_(tolerances=scenario.tolerances)
    if overrides:
        cfg = cfg.with_(**overrides)
    return RunConfig(cfg, {}, {})


def reactive_run_config(name: str, scenario: Any, quick: bool, config: Any,
                        overrides: dict | None, budget: str | None, out: Any) -> RunConfig:
    """A named run of the reactive planner: ``config`` (default: its package's defaults,
    :class:`~nnsample.baselines.reactive.config.ReactiveConfig`), then ``overrides``; ``quick``
    changes nothing (it has no sample count to cut).  Its seeds are stored as the online
    planners' are, one step table each."""
    cfg = config if config is not None else get("reactive").config_class()()
    if overrides:
        cfg = cfg.with_(**overrides)
    return RunConfig(cfg, {}, {})


def config_dict(cfg: Any) -> dict[str, Any]:
    """A planner config as ``run.json`` records it."""
    return asdict(cfg) if is_dataclass(cfg) else dict(cfg)
