"""MPPI behind the online planning contract (:mod:`nnsample.planning`), driven by the one closed
loop (:func:`nnsample.closed_loop.simulate`): the same plant, perception, waypoint switching and
step records as the NN sampler.

What is applied: MPPI's updated nominal ``U[0]``.  The nominal sequence is rolled out once more
(``H`` extra rollout-steps); if it collides, the lowest-cost sampled sequence replaces it when that
one is collision-free; when no sample is collision-free the fallback is applied (hold the steering,
brake to standstill, :func:`nnsample.model.brake_control`) and the step is flagged, as in the NN
loop.  ``plan_status`` / ``plan_value`` / ``reached_in_prediction`` describe the applied
sequence's rollout (reached: reach step; free: min distance over the horizon; collided: collision
step).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ...closed_loop import SimResult
from ...mission import Scenario
from ...model import VehicleParams, brake_control, rate_limit_steering
from ...planning import Observation, Problem, Report, adopt
from .budget import resolve_budget
from .config import MPPIConfig
from .model import (
    STATUS_COLLIDED,
    STATUS_REACHED,
    RolloutModel,
    _torch,
    action_sequence,
    make_controller,
    set_action_sequence,
)


class MPPIPlanner:
    """MPPI behind the online contract (:mod:`nnsample.planning`): ``reset`` seeds torch and
    builds the model and the controller; ``act`` is one MPPI update and what it applies."""

    name = "mppi"

    def __init__(self, config: MPPIConfig | None = None) -> None:
        if config is not None and not isinstance(config, MPPIConfig):
            raise ValueError(f"config must be an MPPIConfig, got {config!r}")
        self.config = config or MPPIConfig()
        self.model: RolloutModel | None = None

    def reset(self, problem: Problem, vehicle: VehicleParams, seed: int) -> None:
        self.config = cfg = adopt(self.config, problem)
        torch = _torch()
        torch.set_num_threads(cfg.threads)
        torch.manual_seed(int(seed))
        self.model = RolloutModel(cfg, vehicle)
        self.ctrl = make_controller(self.model, cfg, vehicle)
        self.vehicle = vehicle

    def act(self, obs: Observation) -> tuple[np.ndarray, Report]:
        if self.model is None:
            raise RuntimeError("MPPIPlanner.act before reset")
        model, ctrl, cfg, vp = self.model, self.ctrl, self.config, self.vehicle
        torch = model.torch
        z, a_prev = obs.z, obs.a_prev
        with torch.no_grad():
            model.set_step(obs.goal, obs.points)
            ctrl.command(model.initial_state(z, a_prev[0]))
            status, value = model.evaluate(z, a_prev[0], action_sequence(ctrl))
            work = cfg.K * cfg.horizon + cfg.horizon
            if status == STATUS_COLLIDED:  # the best collision-free sample, where there is one
                cost = torch.where(model.last_collided, torch.inf, ctrl.cost_total)
                best = int(torch.argmin(cost))
                if bool(torch.isfinite(cost[best])):
                    set_action_sequence(ctrl, ctrl.perturbed_action[best].clone())
                    status, value = model.evaluate(z, a_prev[0], action_sequence(ctrl))
                    work += cfg.horizon
            u = action_sequence(ctrl)[0].to(torch.float64).numpy()
        fallback = status == STATUS_COLLIDED
        if fallback:
            a = brake_control(z, a_prev, vp, cfg.ts)
        else:
            a0 = float(rate_limit_steering(a_prev[0] + model.rate * float(u[0]), a_prev[0],
                                           model.rate))
            a = np.array([a0, float(np.clip(u[1], -1.0, 1.0))])
        return a, Report(status == STATUS_REACHED, fallback, status, value, work)


def config_for(scenario: Scenario, budget: str | int = "equal-time", horizon: int = 200,
               quick: bool = False, **mppi_kw: Any) -> MPPIConfig:
    """The MPPIConfig of a budget on ``scenario`` (an explicit ``K=`` in ``mppi_kw`` wins; the
    budget name is then only validated)."""
    if "K" in mppi_kw:
        resolve_budget(budget, quick=True)
        K = mppi_kw.pop("K")
        label = f"K{K}" if isinstance(K, int | np.integer) else str(budget)
    else:
        label, K = resolve_budget(budget, quick=quick, scenario=scenario.name)
    unknown = set(mppi_kw) - {f for f in MPPIConfig.__dataclass_fields__}
    if unknown:
        raise ValueError(f"unknown MPPI setting(s) {sorted(unknown)}")
    return MPPIConfig(K=K, horizon=horizon, budget=label, **mppi_kw)


def simulate(scenario: Scenario, seed: int = 0, budget: str | int = "equal-time",
             horizon: int = 200, progress: bool = False, quick: bool = False,
             **mppi_kw: Any) -> SimResult:
    """The closed loop (:func:`nnsample.closed_loop.simulate`) with MPPI at ``budget``."""
    from ...closed_loop import simulate as closed_loop

    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {scenario!r}")
    cfg = config_for(scenario, budget, horizon, quick, **mppi_kw)
    return closed_loop(scenario, MPPIPlanner(cfg), seed=seed, progress=progress)


def versions() -> dict[str, str]:
    """torch and pytorch-mppi versions and torch's CPU code paths (what a replay on another CPU
    depends on: see ``nnsample/__init__.py``), for run.json."""
    torch = _torch()
    return dict(torch_version=torch.__version__, pytorch_mppi_version=_mppi_version(),
                torch_cpu_capability=torch.backends.cpu.get_cpu_capability(),
                mkl_cbwr=os.environ.get("MKL_CBWR", ""))


def _mppi_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pytorch-mppi")
    except PackageNotFoundError:  # pragma: no cover
        return "unknown"
