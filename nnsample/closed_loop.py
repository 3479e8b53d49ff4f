"""The closed loop of Algorithm 1.

::

    z = z_0, a_{-1} = [0, a_idle], theta* = 0, waypoint 0
    while the mission is not completed and t < time limit:
        m_t       = scenario.perceive(z_t, t T_s)            step 3 (m^z_t = z_t)
        goal      = waypoints[active]                          step 4
        theta*    = TSHC(z_t, a_{t-1}, goal, m_t, theta*_ws)   step 5 (timed: tau_a)
        a_t       = rate_limit(X(s_t, theta*))  or the fallback when no candidate is collision-free
        z_{t+1}   = f(z_t, a_t)                                step 6 (the plant: float64 Euler)
        if z_{t+1} reaches goal within tolerance: next waypoint (step 7)

A scenario with a ``world`` (a CommonRoad scene) ends by the world's own test instead
(:func:`mission_step`): the run succeeds at the first state the world's goal test accepts;
the planner keeps tracking the last waypoint after reaching it.

Choices the paper leaves open: theta is 0 at t = 0 (``theta_init``); the warm start
``theta*_ws`` is the last theta* that reached the goal in prediction
(``warm_start="last_reached"``, the paper's words) or the last collision-free theta*
(``"last_best"``).  Fallback (no collision-free candidate; the step is
flagged): an *evasive* control -- the first control of the candidate whose collision comes
latest (the ranking's best among colliding candidates), so that the next replanning, with the
points then in view, can find a free way; if even that collides at once (the pose is already in
collision), hold the steering ``a[0] = a_{t-1}[0]`` and brake towards standstill,
``u_v = clip(-v / T_s, u_min, u_max)``.  (Hold-and-brake alone was tried first: at 50 km/h in
experiment 3 it kept turning into the road bound while braking.)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import network
from .features import feature_vector, reached
from .mission import Scenario
from .model import rate_limit_steering, step
from .rollout import COLLIDED, STATUS_NAMES
from .sampler import Planner, PlannerConfig
from .validation import check_array


@dataclass
class SimResult:
    scenario: Scenario
    config: PlannerConfig
    seed: int
    success: bool
    reason: str
    steps: pd.DataFrame

    @property
    def sim_time_s(self) -> float:
        return float(self.steps["t"].iloc[-1])


def step_row(t: float, z: np.ndarray, a: np.ndarray, wp: int, tau: float, reached_pred: bool,
             fallback: bool, status: str, value: float, work: int) -> dict:
    """One step record (a row of ``SimResult.steps``): state, applied control, planner report."""
    return dict(t=t, x=z[0], y=z[1], phi=z[2], v=z[3], a0=a[0], a1=a[1], waypoint=wp,
                tau_a_s=tau, reached_in_prediction=reached_pred, fallback=fallback,
                plan_status=status, plan_value=value, work=work)


def final_row(z: np.ndarray, wp: int, n_waypoints: int, t: float) -> dict:
    """The last step record: the final state, no control."""
    return step_row(t, z, (np.nan, np.nan), min(wp, n_waypoints - 1), np.nan, False, False, "",
                    np.nan, 0)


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


def fallback_control(z: np.ndarray, a_prev: np.ndarray, vp, ts: float) -> np.ndarray:
    uv = min(max(-z[3] / ts, vp.uv_min), vp.uv_max)
    a1 = 2.0 * (uv - vp.uv_min) / (vp.uv_max - vp.uv_min) - 1.0
    return np.array([a_prev[0], a1])


def applied_control(z, goal, a_prev, theta, config: PlannerConfig, vp) -> np.ndarray:
    s = feature_vector(np.asarray(z, float), np.asarray(goal, float), a_prev[0],
                       config.normalisation)
    o = network.forward(s, np.asarray(theta, dtype=np.float64), config.layers, config.output)
    a0 = float(rate_limit_steering(o[0], a_prev[0], vp.rate_limit(config.ts)))
    return np.array([a0, float(o[1])])


def simulate(scenario: Scenario, config: PlannerConfig | None = None, seed: int = 0,
             planner: Planner | None = None, progress: bool = False) -> SimResult:
    """Run the closed loop of Algorithm 1 for one seed; see the module docstring."""
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {scenario!r}")
    config = config or PlannerConfig()
    if scenario.layers is not None and tuple(scenario.layers) != config.layers:
        config = config.with_(layers=tuple(scenario.layers))
    if scenario.tolerances is not None and scenario.tolerances != config.tolerances:
        config = config.with_(tolerances=scenario.tolerances)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    vp = scenario.vehicle
    if planner is None or planner.config != config or planner.vehicle != vp:
        planner = Planner(config, vp)
    ts = config.ts
    z = np.array(scenario.mission.start, dtype=float)
    wps = scenario.mission.waypoints
    a_prev = np.array([0.0, vp.a_idle])
    theta_ws = config.initial_theta(int(seed))
    wp = 0
    rows = []
    t_max = int(math.ceil(scenario.time_limit_s / ts - 1e-9))
    success, reason = False, f"time limit {scenario.time_limit_s:g} s reached"
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=t_max, desc=f"{scenario.name} seed {seed}", leave=False)
    for t in range(t_max):
        check_array(f"state at t={t}", z, (4,))
        goal = wps[wp]
        pts = scenario.perceive(z, t * ts)
        t0 = time.perf_counter()
        res = planner.plan(z, a_prev[0], goal, pts, theta_ws, seed, t)
        tau = time.perf_counter() - t0
        fallback = res.status == COLLIDED
        if fallback and res.value < 1:
            a = fallback_control(z, a_prev, vp, ts)
        elif fallback:
            a = applied_control(z, goal, a_prev, res.theta, config, vp)
        else:
            a = applied_control(z, goal, a_prev, res.theta, config, vp)
            if res.reached or config.warm_start == "last_best":
                theta_ws = res.theta.copy()
        rows.append(step_row(t * ts, z, a, wp, tau, res.reached, fallback,
                             STATUS_NAMES[res.status], res.value, res.work))
        z = step(z, a, vp, ts)
        a_prev = a
        if bar is not None:
            bar.update(1)
        wp, done, why = mission_step(scenario, z, (t + 1) * ts, wp, config.tolerances)
        if done:
            success, reason = True, why
            break
    if bar is not None:
        bar.close()
    rows.append(final_row(z, wp, len(wps), len(rows) * ts))
    df = pd.DataFrame(rows)
    return SimResult(scenario, config, int(seed), success, reason, df)
