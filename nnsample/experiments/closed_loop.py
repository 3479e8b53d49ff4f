"""The closed loop of Algorithm 1, one for every online planner (:mod:`nnsample.planning`).

::

    z = z_0, a_{-1} = [0, a_idle], waypoint 0;  planner.reset(problem, vehicle, seed)
    while the mission is not completed and t < time limit:
        m_t       = scenario.perceive(z_t, t T_s)            step 3 (m^z_t = z_t)
        goal      = waypoints[active]                          step 4
        a_t, rep  = planner.act(z_t, a_{t-1}, goal, m_t, road)  step 5 (timed: tau_a)
        z_{t+1}   = f(z_t, a_t)                                step 6 (the plant: float64 Euler)
        if z_{t+1} reaches goal within tolerance: next waypoint (step 7)

A scenario with a ``world`` (a CommonRoad scene) ends by the world's own test instead
(:func:`mission_step`): the run succeeds at the first state the world's goal test accepts;
the planner keeps tracking the last waypoint after reaching it.

A problem with ``standstill`` (a CommonRoad goal velocity ``[lo, 0]``,
:mod:`nnsample.world.commonroad_goal`) ends at rest, whatever the planner: at every step the loop
brakes the state ahead at the vehicle's limit (:func:`brake_end`: ``u_v = clip(-v / T_s)``,
steering held, :func:`nnsample.world.model.brake_control`); once the state where that brake
ends lies in the goal's position and orientation set (:func:`stops_inside`), the loop applies
the brake instead of the planner, to the end of the run (step rows: ``plan_status
"standstill"``, no ``tau_a``).  The step that reaches rest lands exactly on ``v = 0``
(:func:`brake_step`), so that a goal velocity ``[0, 0]`` is met.  What a planner carries between
steps (the NN sampler's warm start, MPPI's nominal sequence) and its fallback are its own
(:mod:`nnsample.nn.planner`, :mod:`nnsample.baselines.mppi`).

:func:`snapshot` runs the NN sampler's loop up to one control step and records what it saw and
sampled there (a :class:`Snapshot`, drawn by :func:`nnsample.plotting.snapshot_figure`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd

from nnsample.common.validation import check_array
from nnsample.experiments import registry
from nnsample.planning.contract import Observation, Report
from nnsample.planning.result import SimResult, final_row, step_row
from nnsample.world.features import reached
from nnsample.world.mission import Scenario
from nnsample.world.model import VehicleParams, brake_control, step

#: the report of a step where the loop braked to a standstill instead of asking the planner
STANDSTILL = Report(False, False, "standstill", np.nan, 0)


def next_waypoint(z: np.ndarray, waypoints: np.ndarray, wp: int, tol) -> tuple[int, bool]:
    """Step 7 of Algorithm 1: the active waypoint after state ``z``, and whether the mission is
    complete."""
    if bool(reached(z, waypoints[wp], tol)):
        wp += 1
    return wp, wp == len(waypoints)


def mission_step(scenario: Scenario, z: np.ndarray, t: float, wp: int, tol
                 ) -> tuple[int, bool, str]:
    """Step 7 for state ``z`` at time ``t``: (active waypoint, mission complete, why).  Without a
    world: :func:`next_waypoint`; with one, its ``goal_reached(z, t)`` decides and the index
    stays on the last waypoint."""
    wps = scenario.mission.waypoints
    if scenario.world is None:
        wp, done = next_waypoint(z, wps, wp, tol)
        return wp, done, "all waypoints reached"
    wp, _ = next_waypoint(z, wps, wp, tol)
    return min(wp, len(wps) - 1), bool(scenario.world.goal_reached(z, t)), \
        scenario.world.success_reason


def brake_step(z: np.ndarray, a: np.ndarray, vp: VehicleParams, ts: float) -> np.ndarray:
    """The plant's step under the brake control ``a`` (:func:`brake_control`); where the brake
    is not at the vehicle's limit (the step that reaches rest, and standing), the speed lands
    exactly on 0: the Euler step leaves rounding of order 1e-16 there (the verifier's model
    check allows 1e-6)."""
    nxt = step(z, a, vp, ts)
    if vp.uv_min <= -float(z[3]) / ts <= vp.uv_max:
        nxt[3] = 0.0
    return nxt


def brake_end(z: np.ndarray, a_prev: np.ndarray, vp: VehicleParams, ts: float
              ) -> tuple[np.ndarray, int]:
    """(state at rest, steps) of braking from ``z`` at the vehicle's limit, steering held."""
    z, a, k = np.array(z, dtype=float), np.asarray(a_prev, float), 0
    while z[3] != 0.0 and k < 100_000:
        a = brake_control(z, a, vp, ts)
        z = brake_step(z, a, vp, ts)
        k += 1
    return z, k


def stops_inside(scenario: Scenario, z: np.ndarray, a_prev: np.ndarray, t: float) -> bool:
    """Whether braking from ``z`` at time ``t`` ends in the world's goal position and
    orientation set (``goal_misses`` names neither)."""
    ts = scenario.ts
    z_end, k = brake_end(z, a_prev, scenario.vehicle, ts)
    return not {"position", "orientation"} & set(scenario.world.goal_misses(z_end, t + k * ts))


def simulate(scenario: Scenario, planner: Any = None, seed: int = 0,
             progress: bool = False) -> SimResult:
    """Run the closed loop for one seed.  ``planner``: an online planner (``reset``, ``act``),
    or the config of a registered one (a :class:`~nnsample.nn.config.PlannerConfig` is the NN
    sampler; None: the NN sampler at the paper's hyperparameters).  To reuse a TSHC engine
    (its compiled kernels and buffers), pass ``NNPlanner(config, tshc=engine)``."""
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {scenario!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    online = registry.online(planner)
    problem = scenario.problem
    vp = scenario.vehicle
    online.reset(problem, vp, int(seed))
    ts, tol = problem.ts, problem.tolerances
    z = np.array(problem.start, dtype=float)
    wps = problem.waypoints
    a_prev = np.array([0.0, vp.a_idle])
    wp = 0
    rows = []
    t_max = problem.max_steps
    success, reason = False, f"time limit {scenario.time_limit_s:g} s reached"
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=t_max, desc=f"{online.name} {scenario.name} seed {seed}", leave=False)
    braking = False
    for t in range(t_max):
        check_array(f"state at t={t}", z, (4,))
        goal = wps[wp]
        if problem.standstill and (braking or stops_inside(scenario, z, a_prev, t * ts)):
            braking = True
            a = brake_control(z, a_prev, vp, ts)
            rows.append(step_row(t * ts, z, a, wp, np.nan, STANDSTILL))
            z = brake_step(z, a, vp, ts)
        else:
            pts = scenario.perceive(z, t * ts)
            t0 = time.perf_counter()
            a, rep = online.act(Observation(t, z, a_prev, wp, goal, pts, scenario.road_bounds))
            tau = time.perf_counter() - t0
            rows.append(step_row(t * ts, z, a, wp, tau, rep))
            z = step(z, a, vp, ts)
        a_prev = a
        if bar is not None:
            bar.update(1)
        wp, done, why = mission_step(scenario, z, (t + 1) * ts, wp, tol)
        if done:
            success, reason = True, why
            break
    if bar is not None:
        bar.close()
    rows.append(final_row(z, wp, len(wps), len(rows) * ts))
    return SimResult(scenario, online.config, int(seed), success, reason, pd.DataFrame(rows),
                     online.name)


@dataclass(frozen=True)
class Snapshot:
    """One control step of a closed loop, as :func:`snapshot` records it and
    :func:`nnsample.plotting.snapshot_figure` draws it: the path driven so far (``executed``: step
    records 0..``step``, the last one the current pose), the planner's inputs at that step, a fan
    of the candidates of its restart ``restart`` (1-based) rolled out (``fan``; row 0 is that
    restart's incumbent), and the winner's prediction."""

    scenario: Scenario
    config: Any
    seed: int
    step: int
    executed: pd.DataFrame
    z: np.ndarray
    goal_index: int
    obstacles: np.ndarray
    fan: Any  # nnsample.nn.rollout.RolloutResult, record=True
    winner: Any  # the same for theta* (one row)
    restart: int = 1  # the restart the fan was drawn in (1-based)


def snapshot(scenario: Scenario, config: Any, seed: int = 0, t_s: float = 3.0,
             n_fan: int = 300, restart: int | None = None) -> Snapshot:
    """Run the NN sampler's closed loop of ``scenario`` (``config``: a
    :class:`~nnsample.nn.config.PlannerConfig`) up to the control step at ``t_s`` (or its last
    step if the mission ends earlier) and record that step: the planner's inputs and theta*, and
    ``n_fan`` candidates of the first batch of restart ``restart`` (1-based; by default the last,
    the batch theta* is chosen in when ``N_iter_max = 1``), drawn as the planner draws them
    (:func:`nnsample.nn.rng.candidates`: row 0 is the incumbent) around that restart's incumbent,
    rolled out with the NumPy twin :func:`nnsample.nn.rollout.rollout_numpy` (``record=True``).
    The incumbent of restart r > 1 is the result of restarts 1..r-1 (``restart_init="chain"``:
    the same planner with ``N_restarts = r - 1``, same keys) or the warm start
    (``"independent"``).  The fan of restart 1 alone, around the warm start, can miss what the
    winner reaches: the warm start is last step's theta*, which may collide with points perceived
    only now.  Cheap: ``t_s / T_s`` planner calls, one more for the incumbent, and one small
    NumPy rollout."""
    from nnsample.nn import rng
    from nnsample.nn.planner import NNPlanner
    from nnsample.nn.rollout import rollout_numpy
    from nnsample.nn.tshc import TSHC

    class _Recording(TSHC):  # the planner's TSHC, keeping each call's inputs and result
        def __init__(self, *args, **kw) -> None:
            super().__init__(*args, **kw)
            self.calls: list = []

        def plan(self, *args, **kw):
            res = super().plan(*args, **kw)
            self.calls.append((args, res))
            return res

    tshc = _Recording(config, scenario.vehicle)
    k = max(int(round(t_s / config.ts)), 0)
    run = simulate(scenario.with_(time_limit_s=(k + 1) * config.ts), NNPlanner(config, tshc=tshc),
                   seed)
    if not tshc.calls:  # NNPlanner.reset replaced it: the config differs from the problem's
        raise ValueError("snapshot: the planner did not plan with the recording TSHC; set T_s and "
                         "the tolerances on the scenario, not on the config")
    (z, a0_prev, goal, pts, theta_ws, seed_, step), res = tshc.calls[-1]
    r = config.n_restarts if restart is None else int(restart)
    if not 1 <= r <= config.n_restarts:
        raise ValueError(f"snapshot: restart must be in 1..{config.n_restarts}, got {restart!r}")
    incumbent = np.asarray(theta_ws, np.float32)
    if r > 1 and config.restart_init == "chain":  # the result of restarts 1..r-1
        earlier = TSHC(replace(config, n_restarts=r - 1), scenario.vehicle)
        incumbent = np.asarray(earlier.plan(z, a0_prev, goal, pts, theta_ws, seed_, step).theta,
                               np.float32)
    common = dict(z0=z, a0_prev=a0_prev, goal=goal, obstacles=pts, vp=scenario.vehicle,
                  record=True, **config.twin_kwargs())
    cand = rng.candidates(rng.step_key(seed_, step, r - 1, 0), incumbent, n_fan,
                          *config.sigma_bounds)
    fan = rollout_numpy(cand, **common)
    winner = rollout_numpy(np.asarray(res.theta, np.float32)[None], **common)
    executed = run.steps.iloc[: step + 1].reset_index(drop=True)
    wp = int(executed["waypoint"].iloc[-1])
    return Snapshot(scenario, config, int(seed), int(step), executed, np.asarray(z, float), wp,
                    np.asarray(pts, float), fan, winner, r)
