"""CommonRoad's reactive planner on a CommonRoad scene: :class:`ReactivePlanner`, an offline
planner (``plan(scenario, seed) -> SimResult``).

**Why offline.**  The package plans on the whole CommonRoad scene, not on what the online
contract's :class:`~nnsample.planning.contract.Observation` carries (perceived points): its route
comes from the lanelet network, its collision checker holds every obstacle's occupancy over the
horizon, and it advances its own state (rear axle, steering angle, acceleration, and the Frenet
state it carries between cycles) along its own plan.  Behind ``reset/act`` the closed loop would
integrate the paper's Euler model from controls derived from that plan, so the drive would be
neither the package's nor a tracking of it.  :meth:`ReactivePlanner.plan` runs the package's own
loop instead (its ``run_planner`` example): plan, follow the plan's states for
``replanning_frequency`` steps, plan again from where it is.

**The vehicle** is the scenario's (:class:`~nnsample.world.model.VehicleParams`): axles
``wb_front_axle = l_f``, ``wb_rear_axle = l_r``, steering ``+-delta_max`` at
``delta_rate_max``, and one acceleration bound ``a_max = min(-u_v_min, u_v_max)`` (the package
has one bound for both signs; the paper's car brakes at 7.3 and accelerates at 3.75 m/s^2, so
braking is held to 3.75), no switching velocity (the paper's bound does not fall with speed).
The package checks a rectangle centred at the centre of gravity; it is the chassis' bounding box
made symmetric about the CoG (the paper's chassis reaches 1.8 m ahead and 2.0 m behind, so
4.0 x 2.0 m: 0.2 m more in front than the chassis the verifier checks).

**States.**  The package's positions are the rear axle's; each row is at the centre of gravity,
``(x, y) + l_r (cos phi, sin phi)``, with the same heading and speed (the rear axle moves along
the heading without slip, and the paper's ``v`` is that speed, as in its kinematic bicycle).
``a0 = delta / delta_max`` (``delta``: the plan's steering angle at the row) and ``a1`` the
paper's affine map of the plan's acceleration (``-1 at u_v_min, +1 at u_v_max``); the package
plans polynomials, not held controls, so these describe the plan and do not reproduce the rows
through :func:`nnsample.world.model.step`.  ``tau_a_s`` is the wall time of the replanning at
that step (also when it failed), NaN on steps that only follow a plan; a step between two
replannings carries the report of the plan it follows (``reached`` / ``free``, the predicted
step at which the goal is reached).

**Failures.**  A replanning that finds no feasible trajectory (or that raises) is followed by the
rest of the last plan (``fallback``, ``plan_status = "previous plan"``), replanning at every step;
without a plan left, an emergency stop (hold the steering, brake at ``u_v_min``:
:func:`~nnsample.world.model.brake_control` on the paper's model, the online planners' last
resort, ``plan_status = "emergency stop"``) until a replanning succeeds; the state it replans
from carries the braking clipped to the planner's ``a_max`` (the paper's acceleration is a
control without a rate limit, and the package's samples start at the state's acceleration).
A scene it cannot set up (no route, a reference path the curvilinear frame refuses, a start
outside it, a scene ``dt`` other than ``T_s``) returns a
:class:`~nnsample.planning.result.SimResult` with ``success=False`` and ``reason = "planner
failed: ..."``.

**Compatibility.**  The package expects ``convert_to_cartesian_coords`` to return None outside the
projection domain (a sample there is infeasible); ``commonroad-clcs`` 2025.2 raises instead, which
aborts the whole cycle.  :class:`_Frame` restores the None.  The route planner's reference path
ends at the goal lanelet's end, and the horizon reaches beyond it: it is extended straight
(``ReactiveConfig.extend_ahead_m`` / ``extend_behind_m``), then smoothed and resampled as the
package's ``create_coordinate_system`` does.

Success is the closed loop's: the first step whose state ``world.goal_reached(z, t)``
(``GoalRegion.is_reached``) accepts.  The planner has no randomness (it samples a fixed grid):
the seed is recorded, nothing depends on it.
"""

from __future__ import annotations

import copy
import logging
import math
import time
import warnings
from importlib.metadata import PackageNotFoundError, version
from typing import Any

import numpy as np
import pandas as pd
from commonroad_clcs.config import CLCSParams, ProcessingOption, ResamplingOption
from commonroad_clcs.pycrccosy import (
    CartesianProjectionDomainError,
    CurvilinearProjectionDomainLateralError,
    CurvilinearProjectionDomainLongitudinalError,
)
from commonroad_rp.reactive_planner import ReactivePlanner as _Package
from commonroad_rp.state import ReactivePlannerState
from commonroad_rp.utility.config import ReactivePlannerConfiguration
from commonroad_rp.utility.utils_coordinate_system import CoordinateSystem, create_initial_ref_path

from nnsample.baselines.reactive.config import ReactiveConfig
from nnsample.planning.contract import Report
from nnsample.planning.result import SimResult, final_row, step_row
from nnsample.world.commonroad import CommonRoadWorld
from nnsample.world.mission import Scenario
from nnsample.world.model import VehicleParams, brake_control, step

_DOMAIN_ERRORS = (CartesianProjectionDomainError, CurvilinearProjectionDomainLateralError,
                  CurvilinearProjectionDomainLongitudinalError)


class SetupError(Exception):
    """A scene the planner cannot set up (its message is the ``reason`` after "planner failed: ")."""


class _Frame(CoordinateSystem):
    """The package's curvilinear frame, returning None outside the projection domain (module
    docstring, *Compatibility*)."""

    def convert_to_cartesian_coords(self, s: float, d: float, *args: Any) -> Any:
        try:
            return super().convert_to_cartesian_coords(s, d, *args)
        except _DOMAIN_ERRORS:
            return None


def frame_of(reference: np.ndarray) -> CoordinateSystem:
    """The curvilinear frame of ``reference`` smoothed and resampled with the settings of the
    package's ``create_coordinate_system`` (cubic smoothing spline, factor 2; adaptive resampling,
    0.5 to 1 m)."""
    params = CLCSParams(processing_option=ProcessingOption.SPLINE_SMOOTHING)
    params.spline.degree_spline = 3
    params.spline.smoothing_factor = 2.0
    params.resampling.option = ResamplingOption.ADAPTIVE
    params.resampling.min_step = 0.5
    params.resampling.max_step = 1.0
    return _Frame(reference, preprocess_reference=True, clcs_params=params)


def reference_path(world: CommonRoadWorld, cfg: ReactiveConfig) -> np.ndarray:
    """The route planner's reference path (its shortest route, fewest lane changes) extended
    straight by ``cfg.extend_behind_m`` before its start and ``cfg.extend_ahead_m`` past its end
    (points every 2 m)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = np.asarray(create_initial_ref_path(world.cr.lanelet_network, world.problem), float)
    except Exception as exc:  # the route planner raises ValueError, AssertionError, IndexError ...
        raise SetupError(f"no route ({type(exc).__name__}: {exc})") from None
    ref = ref[np.r_[True, np.any(np.diff(ref, axis=0) != 0.0, axis=1)]]
    if len(ref) < 2:
        raise SetupError(f"no route (the reference path has {len(ref)} distinct point(s))")

    def unit(e: np.ndarray) -> np.ndarray:
        return e / float(np.hypot(*e))

    ahead = np.arange(2.0, cfg.extend_ahead_m + 1e-9, 2.0)
    behind = np.arange(cfg.extend_behind_m, 1e-9, -2.0)
    return np.vstack([ref[0] - np.outer(behind, unit(ref[1] - ref[0])), ref,
                      ref[-1] + np.outer(ahead, unit(ref[-1] - ref[-2]))])


def package_config(cfg: ReactiveConfig, world: CommonRoadWorld, vp: VehicleParams, ts: float
                   ) -> ReactivePlannerConfiguration:
    """The package's configuration: ``cfg``'s fields, the scenario's vehicle (module docstring),
    the debug settings of :mod:`.config`, and the scene (a copy of its planning problem: the
    package writes into the initial state)."""
    rp = ReactivePlannerConfiguration()
    pl, sa, ve, db = rp.planning, rp.sampling, rp.vehicle, rp.debug
    pl.dt = ts
    for name in ("time_steps_computation", "replanning_frequency", "continuous_collision_check",
                 "low_vel_mode_threshold", "standstill_lookahead",
                 "safety_margin_dynamic_obstacles"):
        setattr(pl, name, getattr(cfg, name))
    pl.constraints_to_check = list(cfg.constraints_to_check)
    pl.planning_horizon = ts * cfg.time_steps_computation
    for name in ("num_sampling_levels", "t_min", "max_deceleration_ratio", "d_min", "d_max",
                 "vel_init_samples", "pos_init_samples"):
        setattr(sa, name, getattr(cfg, name))
    ch = np.abs(np.asarray(vp.chassis, float))
    ve.length, ve.width = 2.0 * float(ch[:, 0].max()), 2.0 * float(ch[:, 1].max())
    ve.wb_front_axle, ve.wb_rear_axle = vp.lf, vp.lr
    ve.a_max = min(-vp.uv_min, vp.uv_max)
    ve.v_switch = math.inf
    ve.delta_min, ve.delta_max = -vp.delta_max, vp.delta_max
    ve.v_delta_min, ve.v_delta_max = -vp.delta_rate_max, vp.delta_rate_max
    ve.wheelbase = vp.lf + vp.lr
    ve.kappa_max = math.tan(vp.delta_max) / ve.wheelbase
    db.multiproc, db.logging_level = False, "ERROR"
    db.show_plots = db.save_plots = db.draw_traj_set = False
    problem = copy.deepcopy(world.problem)
    ist = problem.initial_state
    for name in ("acceleration", "yaw_rate"):
        if getattr(ist, name, None) is None:
            setattr(ist, name, 0.0)
    rp.update(scenario=world.cr, planning_problem=problem)
    return rp


def cog(state: Any, vp: VehicleParams) -> np.ndarray:
    """``[x, y, phi, v]`` at the centre of gravity of a package state (rear axle)."""
    phi = float(state.orientation)
    return np.array([float(state.position[0]) + vp.lr * math.cos(phi),
                     float(state.position[1]) + vp.lr * math.sin(phi), phi, float(state.velocity)])


def controls(state: Any, vp: VehicleParams) -> np.ndarray:
    """The paper's normalised controls describing a package state (module docstring)."""
    delta = float(state.steering_angle) if state.steering_angle is not None else math.nan
    acc = float(state.acceleration) if state.acceleration is not None else math.nan
    return np.array([delta / vp.delta_max,
                     2.0 * (acc - vp.uv_min) / (vp.uv_max - vp.uv_min) - 1.0])


def rear_state(z: np.ndarray, a: np.ndarray, vp: VehicleParams, time_step: int
               ) -> ReactivePlannerState:
    """A package state (rear axle) for the CoG state ``z`` driven with controls ``a``."""
    delta = float(a[0]) * vp.delta_max
    acc = vp.uv_min + 0.5 * (float(a[1]) + 1.0) * (vp.uv_max - vp.uv_min)
    c, s = math.cos(z[2]), math.sin(z[2])
    return ReactivePlannerState(
        time_step=int(time_step), position=np.array([z[0] - vp.lr * c, z[1] - vp.lr * s]),
        orientation=float(z[2]), velocity=float(z[3]), acceleration=acc, steering_angle=delta,
        yaw_rate=float(z[3]) * math.tan(delta) / vp.wheelbase)


def versions() -> dict[str, str]:
    """The versions of the reactive planner and the CommonRoad packages it runs on, for run.json."""
    out = {}
    for pkg in ("commonroad-reactive-planner", "commonroad-route-planner", "commonroad-clcs",
                "commonroad-drivability-checker", "commonroad-io"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:  # pragma: no cover
            out[pkg] = "unknown"
    return out


class ReactivePlanner:
    """CommonRoad's reactive planner (``commonroad-reactive-planner``) behind the offline contract
    of :mod:`nnsample.planning`; see the module docstring."""

    name = "reactive"

    def __init__(self, config: ReactiveConfig | None = None) -> None:
        config = ReactiveConfig() if config is None else config
        if not isinstance(config, ReactiveConfig):
            raise ValueError(f"config must be a ReactiveConfig, got {config!r}")
        self.config = config

    def plan(self, scenario: Scenario, seed: int = 0) -> SimResult:
        if not isinstance(scenario, Scenario) or not isinstance(scenario.world, CommonRoadWorld):
            what = (f"{scenario.name!r} (world: {type(scenario.world).__name__})"
                    if isinstance(scenario, Scenario) else repr(scenario))
            raise ValueError(f"the reactive planner plans CommonRoad scenes only (a Scenario whose "
                             f"world is a CommonRoadWorld, from nnsample.world.commonroad."
                             f"from_commonroad), got {what}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        return _Run(self, scenario, int(seed)).result()


class _Run:
    """One run of :meth:`ReactivePlanner.plan`: the package's replanning loop, recorded as rows."""

    def __init__(self, owner: ReactivePlanner, scenario: Scenario, seed: int) -> None:
        self.owner, self.sc, self.seed = owner, scenario, seed
        self.cfg, self.world, self.vp = owner.config, scenario.world, scenario.vehicle
        self.ts = scenario.ts
        self.rows: list[dict] = []
        self.info: dict[str, Any] = dict(replans=0, replan_failures=0, fallback_steps=0,
                                         emergency_steps=0, failure_reasons={}, deterministic=True,
                                         versions=versions())
        self.tau: list[float] = []

    # -- setup
    def _setup(self) -> _Package:
        if abs(self.world.dt - self.ts) > 1e-9:
            raise SetupError(f"the scene's dt = {self.world.dt:g} s differs from T_s = {self.ts:g} s "
                             f"(the planner checks collisions at the scene's time steps)")
        t0 = time.perf_counter()
        rp_cfg = package_config(self.cfg, self.world, self.vp, self.ts)
        ref = reference_path(self.world, self.cfg)
        try:
            with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
                warnings.simplefilter("ignore")  # a straight path: curvature 0, radius inf
                frame = frame_of(ref)
        except Exception as exc:  # AssertionError of the CLCS's checks, its C++ errors
            raise SetupError(f"reference path refused by the curvilinear frame "
                             f"({type(exc).__name__}: {exc})") from None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                pkg = _Package(rp_cfg)
        except Exception as exc:
            raise SetupError(f"the package refused the scene (collision checker, initial state: "
                             f"{type(exc).__name__}: {exc})") from None
        logging.getLogger("RP_LOGGER").setLevel(logging.ERROR)
        pkg.set_reference_path(coordinate_system=frame)
        try:
            pkg.reset(initial_state_cart=pkg.x_0, collision_checker=pkg.collision_checker,
                      coordinate_system=frame)
        except Exception as exc:
            raise SetupError(f"the start is outside the reference path's frame "
                             f"({type(exc).__name__}: {exc})") from None
        self.info["setup_time_s"] = time.perf_counter() - t0
        self.info["reference_path_m"] = float(frame.length())
        return pkg

    # -- one replanning
    def _replan(self, pkg: _Package) -> tuple[Any, float, str]:
        """(the package's output or None, wall time, why it failed)."""
        t0 = time.perf_counter()
        why = ""
        try:
            pkg.set_desired_velocity(current_speed=pkg.x_0.velocity)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                out = pkg.plan()
            if not out:
                out, why = None, "no feasible trajectory"
        except Exception as exc:  # projection errors, the package's asserts
            out, why = None, f"{type(exc).__name__}: {exc}"
        return out, time.perf_counter() - t0, why

    def _predicts_goal(self, states: list, k: int) -> tuple[bool, float]:
        for i, st in enumerate(states):
            if self.world.goal_reached(cog(st, self.vp), (k + i) * self.ts):
                return True, float(k + i)
        return False, math.nan

    def _fail(self, reason: str) -> SimResult:
        start = np.asarray(self.sc.problem.start, float)
        steps = pd.DataFrame([final_row(start, 0, len(self.sc.problem.waypoints), 0.0)])
        return SimResult(self.sc, self.cfg, self.seed, False, f"planner failed: {reason}", steps,
                         self.owner.name, info=self.info)

    def result(self) -> SimResult:
        try:
            pkg = self._setup()
        except SetupError as exc:
            return self._fail(str(exc))
        problem, vp, ts = self.sc.problem, self.vp, self.ts
        freq = self.cfg.replanning_frequency
        state = pkg.x_0
        z = np.asarray(problem.start, float)  # = cog(state) up to rounding
        plan_states: list | None = None
        plan_rep = None
        lon = lat = None
        j = 0  # index of the current state in plan_states
        replan_due = True
        success, reason = False, f"time limit {self.sc.time_limit_s:g} s reached"
        for k in range(problem.max_steps):
            tau, rep = math.nan, None
            if replan_due or plan_states is None or j >= freq:
                out, tau, why = self._replan(pkg)
                self.tau.append(tau)
                if out is not None:
                    self.info["replans"] += 1
                    plan_states, lon, lat = list(out[0].state_list), out[1], out[2]
                    j, replan_due = 0, False
                    reach, value = self._predicts_goal(plan_states, k)
                    plan_rep = Report(reach, False, "reached" if reach else "free", value, 0)
                    rep = plan_rep
                else:
                    self.info["replan_failures"] += 1
                    fr = self.info["failure_reasons"]
                    fr[why] = fr.get(why, 0) + 1
                    replan_due = True
            following = plan_states is not None and j + 1 < len(plan_states)
            if following:
                a = controls(plan_states[j], vp)
                if rep is None and replan_due:  # the replanning failed: the last plan's rest
                    rep = Report(False, True, "previous plan", math.nan, 0)
                    self.info["fallback_steps"] += 1
                elif rep is None:  # between replannings: the plan made at the last one
                    rep = plan_rep
                self.rows.append(step_row(k * ts, z, a, 0, tau, rep))
                state = plan_states[j + 1]
                curv = (lon[j + 1], lat[j + 1])
                j += 1
                z = cog(state, vp)
            else:  # no plan left: emergency stop on the paper's model
                plan_states = None
                a_prev = controls(state, vp)
                a_prev = np.array([float(np.clip(np.nan_to_num(a_prev[0]), -1.0, 1.0)), vp.a_idle])
                a = brake_control(z, a_prev, vp, ts)
                self.info["emergency_steps"] += 1
                self.rows.append(step_row(k * ts, z, a, 0, tau,
                                          Report(False, True, "emergency stop", math.nan, 0)))
                z = step(z, a, vp, ts)
                state = rear_state(z, a, vp, int(state.time_step) + 1)
                # the paper's u_v has no rate limit: the next replanning may start from the
                # planner's own bound (from -7.3 m/s^2 every sample would break it)
                a_max = pkg.vehicle_params.a_max
                state.acceleration = float(np.clip(state.acceleration, -a_max, a_max))
                curv = None
                replan_due = True
            try:
                pkg.reset(initial_state_cart=state, initial_state_curv=curv,
                          collision_checker=pkg.collision_checker,
                          coordinate_system=pkg.coordinate_system)
            except Exception as exc:  # a state outside the frame: no replanning from it
                why = f"{type(exc).__name__}: {exc}"
                fr = self.info["failure_reasons"]
                fr[why] = fr.get(why, 0) + 1
                pkg.x_0, pkg.x_0_cl = state, None
            if self.world.goal_reached(z, (k + 1) * ts):
                success, reason = True, self.world.success_reason
                break
        self.rows.append(final_row(z, 0, len(problem.waypoints), len(self.rows) * ts))
        own = [float(t) for t in pkg.planning_times]
        self.info.update(
            replan_attempts=len(self.tau),
            plan_time_mean_s=float(np.mean(own)) if own else math.nan,
            plan_time_max_s=float(np.max(own)) if own else math.nan,
            tau_mean_s=float(np.mean(self.tau)) if self.tau else math.nan,
            tau_max_s=float(np.max(self.tau)) if self.tau else math.nan)
        return SimResult(self.sc, self.cfg, self.seed, success, reason, pd.DataFrame(self.rows),
                         self.owner.name, info=self.info)
