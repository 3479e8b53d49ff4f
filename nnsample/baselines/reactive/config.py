"""The reactive planner's settings: :class:`ReactiveConfig`.

Its planning and sampling fields are ``commonroad-reactive-planner`` 2025.1's own defaults
(``commonroad_rp.utility.config``: ``PlanningConfiguration``, ``SamplingConfiguration``), under
the same names, but for two.  The horizon ``time_steps_computation`` is 20 steps (2 s), the value
of every configuration the package ships (``configurations/*.yaml``, its tutorial's); none uses
the dataclass's 60 (6 s).  At 60, with the scenario's car, every one of 8874 samples of the first
cycle of the package's own ZAM_Over-1_1 collided or broke a limit, and that cycle took 190 s (20
steps: a plan in 2.4 s).  ``continuous_collision_check`` is on (the package's default is off): a
run is judged collision-free by the drivability checker between the time steps too
(:meth:`~nnsample.world.commonroad.CommonRoadWorld.verify`), and the package offers that check
(the swept boxes of ``trajectory_preprocess_obb_sum``); off, it passed between two steps through
an obstacle on 2 of 12 scenes (ARG_Carcarana-4_5_T-1, USA_Peach-4_8_T-1).  What is not here,
and why:

* the time step is the scenario's ``T_s`` (0.1 s, the package's default too) and must equal the
  scene's ``dt``: the planner checks collisions at the scene's own time steps;
* the vehicle is the scenario's (:class:`~nnsample.world.model.VehicleParams`, the car the NN
  sampler drives and the verifier checks), not the package's BMW 320i
  (:mod:`nnsample.baselines.reactive.planner` maps it);
* the package's debug settings: its multiprocessing is off (the order in which its worker
  processes return feasible samples would break ties between equal costs differently from run
  to run; one process keeps the run deterministic), its logger at ERROR, no plots;
* ``sampling_method`` 1 (fixed intervals; 2 needs CommonRoad-Reach) and ``longitudinal_mode``
  ``"velocity_keeping"`` (``"stopping"`` needs a stop position the loop would have to choose).

Two fields are the adapter's own: the route planner's reference path is extended straight past
its last point by ``extend_ahead_m`` and before its first by ``extend_behind_m``, so that the
planning horizon and the start's rear axle lie in the curvilinear
projection domain (see the planner module).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

#: the kinematic constraints the package can check (its own names)
CONSTRAINTS = ("velocity", "acceleration", "kappa", "kappa_dot", "yaw_rate")


def _int(name: str, value, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or int(value) < low:
        raise ValueError(f"ReactiveConfig.{name} must be an integer >= {low}, got {value!r}")


def _num(name: str, value, low: float = -math.inf, strict: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating) \
            or not math.isfinite(value) or value < low or (strict and value == low):
        bound = f"> {low:g}" if strict else (f">= {low:g}" if low > -math.inf else "finite")
        raise ValueError(f"ReactiveConfig.{name} must be a number {bound}, got {value!r}")


@dataclass(frozen=True)
class ReactiveConfig:
    """Settings of CommonRoad's reactive planner (its defaults; module docstring)."""

    time_steps_computation: int = 20  #: planning horizon in steps of T_s (2 s; module docstring)
    replanning_frequency: int = 3  #: replan every this many steps, follow the plan in between
    continuous_collision_check: bool = True  #: also between the steps (module docstring)
    low_vel_mode_threshold: float = 4.0  #: m/s: below it, lateral motion is sampled over s
    constraints_to_check: tuple[str, ...] = CONSTRAINTS
    standstill_lookahead: int = 10  #: steps ahead at which a plan counts as standing still
    safety_margin_dynamic_obstacles: float = 0.0  #: m: dynamic obstacles are inflated by this
    num_sampling_levels: int = 4  #: the package samples levels 1 .. num_sampling_levels - 1
    t_min: float = 0.4  #: s: the shortest sampled end time (the longest: the horizon)
    max_deceleration_ratio: float = 0.125  #: share of a_max below the current speed sampled
    d_min: float = -3.0  #: m: lateral end offsets sampled around the reference path
    d_max: float = 3.0
    vel_init_samples: int = 3  #: velocity samples at the first level
    pos_init_samples: int = 3  #: lateral-offset samples at the first level
    extend_ahead_m: float = 200.0  #: the reference path's straight extension past its end
    extend_behind_m: float = 10.0  #: and before its start

    def __post_init__(self) -> None:
        _int("time_steps_computation", self.time_steps_computation, 2)
        _int("replanning_frequency", self.replanning_frequency, 1)
        if self.replanning_frequency > self.time_steps_computation:
            raise ValueError(f"ReactiveConfig.replanning_frequency must be <= "
                             f"time_steps_computation ({self.time_steps_computation}), got "
                             f"{self.replanning_frequency!r}")
        if not isinstance(self.continuous_collision_check, bool):
            raise ValueError(f"ReactiveConfig.continuous_collision_check must be a bool, got "
                             f"{self.continuous_collision_check!r}")
        _num("low_vel_mode_threshold", self.low_vel_mode_threshold, 0.0)
        cons = self.constraints_to_check
        if isinstance(cons, list):
            cons = tuple(cons)
            object.__setattr__(self, "constraints_to_check", cons)
        if not isinstance(cons, tuple) or any(c not in CONSTRAINTS for c in cons) \
                or len(set(cons)) != len(cons):
            raise ValueError(f"ReactiveConfig.constraints_to_check must be distinct names among "
                             f"{CONSTRAINTS}, got {self.constraints_to_check!r}")
        _int("standstill_lookahead", self.standstill_lookahead, 0)
        if self.standstill_lookahead > self.time_steps_computation:
            raise ValueError(f"ReactiveConfig.standstill_lookahead must be <= "
                             f"time_steps_computation ({self.time_steps_computation}), got "
                             f"{self.standstill_lookahead!r}")
        _num("safety_margin_dynamic_obstacles", self.safety_margin_dynamic_obstacles, 0.0)
        _int("num_sampling_levels", self.num_sampling_levels, 2)
        _num("t_min", self.t_min, 0.0, strict=True)
        horizon = 0.1 * self.time_steps_computation
        if self.t_min > horizon + 1e-9:
            raise ValueError(f"ReactiveConfig.t_min must be <= the horizon ({horizon:g} s at "
                             f"T_s = 0.1 s), got {self.t_min!r}")
        _num("max_deceleration_ratio", self.max_deceleration_ratio, 0.0, strict=True)
        if self.max_deceleration_ratio > 1.0:
            raise ValueError(f"ReactiveConfig.max_deceleration_ratio must be in (0, 1], got "
                             f"{self.max_deceleration_ratio!r}")
        _num("d_min", self.d_min)
        _num("d_max", self.d_max)
        if not self.d_min < self.d_max:
            raise ValueError(f"ReactiveConfig.d_min must be < d_max, got d_min={self.d_min!r}, "
                             f"d_max={self.d_max!r}")
        _int("vel_init_samples", self.vel_init_samples, 1)
        _int("pos_init_samples", self.pos_init_samples, 1)
        _num("extend_ahead_m", self.extend_ahead_m, 0.0)
        _num("extend_behind_m", self.extend_behind_m, 0.0)

    def with_(self, **kw) -> ReactiveConfig:
        return replace(self, **kw)
