"""A run on a CommonRoad scene as a CommonRoad solution: exported, checked for feasibility, scored.

``evaluate(scenario, steps, out_dir=None)`` is the benchmark's one entry point: it writes the run's
step table (:func:`nnsample.planning.result.step_row` columns) as a solution file with vehicle model
KS and vehicle type BMW 320i, runs the drivability checker's solution checks and trajectory
feasibility check on it, and scores it with its cost evaluator (SM1 and JB1).

**The mapping** (paper's model, :mod:`nnsample.world.model`, to CommonRoad's KS).  The paper's
bicycle is KS about the rear axle: its ``v`` is the rear axle's speed and its ``(x, y)`` the point
``l_r`` ahead of the rear axle (the CoG).  CommonRoad's KS state puts its position ``b`` ahead of
the rear axle (the 320i's CoG, ``b = 1.4227 m``) and its wheelbase is ``a + b = 2.5789 m``
against the paper's 2.5 m.  The export keeps the paper's **rear-axle path**, speed and heading:
position ``= rear axle + b (cos phi, sin phi)`` (2.27 cm ahead of the paper's CoG) and steering
angle ``atan(tan(delta) (a + b) / (l_f + l_r))``, the 320i's angle for the paper's curvature.  So
every exported transition is exactly a KS transition of the 320i, and the difference of geometry
moves nothing but the body's reference point.

**Exact states.**  The paper integrates with forward Euler at ``T_s``; KS is checked by exact
integration.  Euler's step keeps the velocity's direction of the step's start: per step it misses
``a_lat T_s^2 / 2`` sideways (3.3 cm at 22 m/s and 2 deg of steering) and ``u_v T_s^2 / 2``
along, over the checker's 2 cm.  The export therefore re-integrates the run's own controls exactly
from its start (:func:`exact_states`): with the steering angle and the acceleration constant over a
step, the rear axle runs along a circular arc of length ``s = v T + u T^2 / 2`` (closed form, any
speed profile, reversing included).  :func:`euler_deviation` is how far the recorded Euler states
lie from these exact ones.  A step table without controls (a peer planner's, ``a0``/``a1`` NaN)
is exported as recorded; KS's steering angle is derived from it as the curvature that turns the
heading from one state to the next over the arc length ``v T + (v' - v) T / 2``.

**Time.**  The solution's time step is the scenario's ``dt``; state ``j`` is at ``t = j dt``
(time step ``initial + j``), the last at or before the run's end.  Where ``dt`` differs from
``T_s``, the exact arc is evaluated at those instants (the steering of the step that holds them);
where ``dt > T_s`` a transition spans several control steps, and KS's inputs, constant over
``dt``, may miss the next state by more than the tolerance (cause ``tolerance``).

**Feasibility** (:class:`Feasibility`).  The drivability checker's own checks, each named where it
fails: ``solved_all_problems``, ``starts_at_correct_state``, ``goal_reached``,
``obstacle_collision`` and ``boundary_collision`` (with the 320i's 4.508 x 1.61 m rectangle, not
the paper's chassis), and ``trajectory_feasibility`` (``state_transition_feasibility`` on every
transition, at its default tolerances: 2 cm, 0.03 rad).  Each failed transition gets a cause
(:func:`transitions`): ``friction_circle`` (``hypot(u, v^2 tan(delta) / l) > a_max``: a model
difference, the paper's model has no friction limit), ``acceleration_limit`` (the 320i's
``a_max``, ``a_max v_switch / v`` above ``v_switch``), ``steering_angle_limit`` (model differences
as well; the first that applies names the transition), or ``tolerance`` (the states themselves do
not follow KS).  KS's steering angle is a state with a bounded rate, the paper's steering is
constant over a step and jumps at the next; the checker ignores the steering of the next state,
so the jumps are reported apart (``steering_jumps``: those faster than the 320i's 0.4 rad/s), a
model difference no check of the checker fails.

**Cost.**  ``CostFunctionEvaluator`` with SM1 (acceleration, steering angle and rate, path length,
velocity and orientation offsets: comfort) and JB1 (the time to the goal: what the planner ranks
first, the earliest arrival; it needs no lane matching, so every solution gets it).  Any other of
CommonRoad's cost functions through :func:`costs`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from nnsample.world.features import wrap_angle
from nnsample.world.mission import Scenario
from nnsample.world.model import VehicleParams, map_controls

COLUMNS = ("t", "x", "y", "phi", "v", "a0", "a1")
VEHICLE = "BMW_320i"  # CommonRoad's vehicle type closest to the paper's car (axles 1.156 / 1.423 m)
COSTS = ("SM1", "JB1")  # SM1: the smoothness cost asked for; JB1: time, the planner's own objective
CAUSES = ("friction_circle", "acceleration_limit", "steering_angle_limit", "tolerance")
MODEL_DIFFERENCES = ("friction_circle", "acceleration_limit", "steering_angle_limit")
SOLUTION_CHECKS = ("solved_all_problems", "starts_at_correct_state", "goal_reached",
                   "obstacle_collision", "boundary_collision")


def _need_commonroad() -> None:
    try:
        import commonroad  # noqa: F401
        import commonroad_dc  # noqa: F401
    except ImportError:
        raise RuntimeError("CommonRoad solutions need commonroad-io and "
                           "commonroad-drivability-checker: pip install -e '.[commonroad]'") from None


def ks_parameters() -> Any:
    """The 320i's parameters as the drivability checker uses them (``vehiclemodels``)."""
    _need_commonroad()
    from commonroad.common.solution import VehicleType
    from commonroad_dc.feasibility.vehicle_dynamics import VehicleParameterMapping

    return VehicleParameterMapping.from_vehicle_type(VehicleType[VEHICLE])


# ----------------------------------------------------------------------------- the step table
def check_steps(steps: Any, ts: float) -> pd.DataFrame:
    """The step table, checked: columns ``t, x, y, phi, v, a0, a1``, at least two rows, ``t = k
    T_s``, finite states; ``a0``/``a1`` either finite on every row but the last, or absent (NaN)
    on every row (a planner that records no controls).  Errors name the field and the value."""
    if not isinstance(steps, pd.DataFrame):
        raise ValueError(f"steps must be a pandas DataFrame, got {type(steps).__name__}")
    missing = [c for c in COLUMNS if c not in steps.columns]
    if missing:
        raise ValueError(f"steps lacks the column(s) {missing}; it has {list(steps.columns)}")
    if len(steps) < 2:
        raise ValueError(f"steps must have at least 2 rows (a step and the final state), got "
                         f"{len(steps)}")
    df = steps.reset_index(drop=True)
    for c in COLUMNS:
        try:
            col = df[c].to_numpy(dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"steps.{c} must be numeric, got dtype {df[c].dtype}") from None
        if c in ("a0", "a1"):
            continue
        bad = np.flatnonzero(~np.isfinite(col))
        if len(bad):
            raise ValueError(f"steps.{c} must be finite, got {col[bad[0]]!r} at row {bad[0]}")
    t = df["t"].to_numpy(float)
    k = np.flatnonzero(np.abs(t - np.arange(len(t)) * ts) > 1e-6)
    if len(k):
        raise ValueError(f"steps.t must be k * T_s (T_s = {ts:g} s) from 0, got t = {t[k[0]]!r} at "
                         f"row {k[0]}")
    a = df[["a0", "a1"]].to_numpy(float)[:-1]
    fin = np.isfinite(a)
    if not (fin.all() or (~fin).all()):
        r, c = np.argwhere(~fin)[0] if fin.any() else np.argwhere(fin)[0]
        raise ValueError(f"steps.{('a0', 'a1')[c]} must be finite on every row but the last, or NaN "
                         f"on all of them, got {a[r, c]!r} at row {r}")
    if fin.all():
        big = np.flatnonzero(np.abs(a).max(axis=1) > 1.0 + 1e-9)
        if len(big):
            raise ValueError(f"steps.a0/a1 must lie in [-1, 1], got {a[big[0]].tolist()} at row "
                             f"{big[0]}")
    return df


def has_controls(steps: pd.DataFrame) -> bool:
    """Whether the table records the applied controls (every row but the last)."""
    return bool(np.isfinite(steps[["a0", "a1"]].to_numpy(float)[:-1]).all())


# ----------------------------------------------------------------------------- integration
def _arc(z: np.ndarray, curv: np.ndarray, acc: np.ndarray, tau: np.ndarray | float,
         lr: float) -> np.ndarray:
    """State ``[x, y, phi, v]`` (the CoG ``lr`` ahead of the rear axle) after ``tau`` at constant
    curvature and acceleration, exactly: the rear axle moves ``s = v tau + acc tau^2 / 2`` along
    a circular arc."""
    z = np.asarray(z, float)
    x, y, phi, v = z[..., 0], z[..., 1], z[..., 2], z[..., 3]
    s = v * tau + 0.5 * acc * tau * tau
    th = curv * s
    phi1 = phi + th
    chord = s * np.sinc(th / (2.0 * np.pi))  # s sin(th/2) / (th/2)
    mid = phi + 0.5 * th
    rx = x - lr * np.cos(phi) + chord * np.cos(mid)
    ry = y - lr * np.sin(phi) + chord * np.sin(mid)
    return np.stack([rx + lr * np.cos(phi1), ry + lr * np.sin(phi1), phi1, v + acc * tau], -1)


def _controls(steps: pd.DataFrame, vp: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """(curvature, acceleration) of every step, from a0/a1 (the paper's map)."""
    a = steps[["a0", "a1"]].to_numpy(float)[:-1]
    delta, uv = map_controls(a, vp)
    return np.tan(delta) / vp.wheelbase, uv


def derived_controls(steps: pd.DataFrame, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """(curvature, acceleration) of every step of a table without controls, from its states:
    ``u = (v' - v) / T_s`` and the curvature that turns ``phi`` into ``phi'`` over the arc length
    ``s = (v + v') T_s / 2`` (0 where the vehicle does not move: the steering is then held)."""
    z = steps[["x", "y", "phi", "v"]].to_numpy(float)
    acc = np.diff(z[:, 3]) / ts
    s = 0.5 * (z[:-1, 3] + z[1:, 3]) * ts
    dphi = np.angle(np.exp(1j * np.diff(z[:, 2])))
    moving = np.abs(s) > 1e-6
    curv = np.where(moving, dphi / np.where(moving, s, 1.0), np.nan)
    last = 0.0
    for k in range(len(curv)):  # hold the previous steering where it cannot be seen
        curv[k] = last = curv[k] if np.isfinite(curv[k]) else last
    return curv, acc


def exact_states(steps: pd.DataFrame, vp: VehicleParams, ts: float) -> np.ndarray:
    """The run's controls integrated exactly from its first state: ``(K + 1, 4)`` states
    ``[x, y, phi, v]`` at the step ends (the recorded states are forward Euler)."""
    z = steps[["x", "y", "phi", "v"]].to_numpy(float)
    curv, acc = _controls(steps, vp)
    out = np.empty_like(z)
    out[0] = z[0]
    for k in range(len(curv)):
        out[k + 1] = _arc(out[k], curv[k], acc[k], ts, vp.lr)
    return out


def euler_deviation(steps: pd.DataFrame, vp: VehicleParams, ts: float) -> dict[str, float]:
    """How far the recorded (Euler) states lie from :func:`exact_states`: max and mean of the
    position (m) and heading (rad) deviation over the states."""
    z = steps[["x", "y", "phi", "v"]].to_numpy(float)
    ex = exact_states(steps, vp, ts)
    dp = np.hypot(z[:, 0] - ex[:, 0], z[:, 1] - ex[:, 1])
    dh = np.abs(np.angle(np.exp(1j * (z[:, 2] - ex[:, 2]))))
    return dict(euler_dev_max_m=float(dp.max()), euler_dev_mean_m=float(dp.mean()),
                euler_dev_phi_max_rad=float(dh.max()), euler_dev_phi_mean_rad=float(dh.mean()))


# ----------------------------------------------------------------------------- KS states
def ks_states(steps: pd.DataFrame, vp: VehicleParams, ts: float, dt: float,
              mapping: str = "exact") -> np.ndarray:
    """The run as the 320i's KS states at ``t = j dt``: ``(J, 5)`` rows ``[x, y, steering angle,
    velocity, orientation]``, the position in CommonRoad's convention (``b`` ahead of the rear
    axle), the orientation wrapped to (-pi, pi] as the scene's goal test takes it.  ``mapping``:
    ``"exact"`` (the controls integrated exactly; a table without controls: its states as
    recorded) or ``"euler"`` (the recorded states and steering, before the fix)."""
    if mapping not in ("exact", "euler"):
        raise ValueError(f"mapping must be 'exact' or 'euler', got {mapping!r}")
    p = ks_parameters()
    wb = p.a + p.b
    z_rec = steps[["x", "y", "phi", "v"]].to_numpy(float)
    if has_controls(steps):
        curv, acc = _controls(steps, vp)
        base = exact_states(steps, vp, ts) if mapping == "exact" else z_rec
    else:
        curv, acc = derived_controls(steps, ts)
        base = z_rec
    n_ctl = len(curv)
    t_end = n_ctl * ts
    n = int(math.floor(t_end / dt + 1e-9))
    t = np.arange(n + 1) * dt
    k = np.minimum(np.floor(t / ts + 1e-9).astype(int), n_ctl - 1)
    tau = t - k * ts
    if mapping == "euler":
        if abs(dt - ts) > 1e-12:
            raise ValueError(f"mapping 'euler' reads the recorded states: dt must equal T_s = {ts:g}, "
                             f"got dt = {dt!r}")
        z = base
    else:
        z = _arc(base[k], curv[k], acc[k], tau, vp.lr)
    phi = z[:, 2]
    off = p.b - vp.lr  # the rear axle stays put: position b ahead of it instead of l_r
    steer = np.arctan(wb * curv[k])
    return np.column_stack([z[:, 0] + off * np.cos(phi), z[:, 1] + off * np.sin(phi), steer,
                            z[:, 3], wrap_angle(phi)])


def trajectory(ks: np.ndarray, initial_time_step: int = 0) -> Any:
    """The KS states as a commonroad-io ``Trajectory`` of ``KSState``."""
    _need_commonroad()
    from commonroad.scenario.state import KSState
    from commonroad.scenario.trajectory import Trajectory

    states = [KSState(time_step=int(initial_time_step + j), position=np.array(r[:2], float),
                      steering_angle=float(r[2]), velocity=float(r[3]), orientation=float(r[4]))
              for j, r in enumerate(np.asarray(ks, float))]
    return Trajectory(initial_time_step=int(initial_time_step), state_list=states)


# ----------------------------------------------------------------------------- feasibility
@dataclass(frozen=True)
class Feasibility:
    """The drivability checker's verdict on one solution.

    ``failed``: the checks that failed (:data:`SOLUTION_CHECKS` and ``trajectory_feasibility``);
    ``first_step``: the scenario time step of the first infeasible transition's start (None where
    every transition is feasible); ``causes``: failed transitions per cause (:data:`CAUSES`);
    ``model_difference``: True where every failed transition fails a limit the paper's model
    does not have (friction circle, acceleration or steering bound of the 320i);
    ``steering_jumps``: transitions whose steering changes faster than the 320i's steering rate
    (not checked by the checker); ``detail``: what failed, in words."""

    feasible: bool
    failed: tuple[str, ...]
    first_step: int | None
    detail: str
    causes: tuple[tuple[str, int], ...] = ()
    failed_steps: tuple[int, ...] = ()
    model_difference: bool = False
    steering_jumps: int = 0


def transitions(ks: np.ndarray, dt: float, initial_time_step: int = 0) -> pd.DataFrame:
    """Every transition of the KS states through ``state_transition_feasibility`` (default
    tolerances), beside what it needs: ``steering_rate`` and ``acceleration`` (from the states),
    the lateral acceleration ``v^2 tan(delta) / l``, the friction-circle value ``hypot(u, a_lat)``
    and the 320i's limits; ``cause`` names why an infeasible one fails (module docstring)."""
    _need_commonroad()
    import commonroad_dc.feasibility.feasibility_checker as fc
    from commonroad.common.solution import VehicleType
    from commonroad_dc.feasibility.vehicle_dynamics import VehicleDynamics

    vd = VehicleDynamics.KS(VehicleType[VEHICLE])
    p = vd.parameters
    wb = p.a + p.b
    traj = trajectory(ks, initial_time_step)
    rows = []
    for j, (x0, x1) in enumerate(zip(traj.state_list[:-1], traj.state_list[1:], strict=True)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ok, u = fc.state_transition_feasibility(x0, x1, vd, dt)
        v0, d0 = float(ks[j, 3]), float(ks[j, 2])
        acc = (float(ks[j + 1, 3]) - v0) / dt
        rate = (float(ks[j + 1, 2]) - d0) / dt
        lat = v0 * v0 * math.tan(d0) / wb
        pos_lim = p.longitudinal.a_max * (p.longitudinal.v_switch / v0
                                          if v0 > p.longitudinal.v_switch else 1.0)
        cause = ""
        if not ok:
            if abs(d0) > p.steering.max:
                cause = "steering_angle_limit"
            elif acc > pos_lim or acc < -p.longitudinal.a_max:
                cause = "acceleration_limit"
            elif math.hypot(acc, lat) > p.longitudinal.a_max:
                cause = "friction_circle"
            else:
                cause = "tolerance"
        rows.append(dict(time_step=initial_time_step + j, feasible=bool(ok), cause=cause, v=v0,
                         steering=d0, steering_rate=rate, acceleration=acc, lat_acc=lat,
                         friction=math.hypot(acc, lat), a_max=p.longitudinal.a_max,
                         acc_limit=pos_lim, steering_rate_max=p.steering.v_max,
                         rec_steering_rate=float(u.steering_angle_speed),
                         rec_acceleration=float(u.acceleration)))
    return pd.DataFrame(rows)


def trajectory_verdict(table: pd.DataFrame) -> Feasibility:
    """:class:`Feasibility` of the ``trajectory_feasibility`` check alone, from
    :func:`transitions` (for a trajectory without a scene: experiments 1-5)."""
    bad = table[~table["feasible"]]
    jumps = int((table["steering_rate"].abs() > table["steering_rate_max"] + 1e-9).sum())
    if bad.empty:
        return Feasibility(True, (), None, "every transition feasible", steering_jumps=jumps)
    counts = tuple((c, int((bad["cause"] == c).sum())) for c in CAUSES if (bad["cause"] == c).any())
    r = bad.iloc[0]
    detail = (f"trajectory_feasibility: {len(bad)} of {len(table)} transitions infeasible "
              f"({', '.join(f'{c} {n}' for c, n in counts)}); first at time step "
              f"{int(r.time_step)}: {r.cause}, v = {r.v:.2f} m/s, steering {r.steering:.4f} rad, "
              f"acceleration {r.acceleration:.3f} m/s^2, lateral {r.lat_acc:.2f} m/s^2 "
              f"(a_max {r.a_max:g})")
    model = all(c in MODEL_DIFFERENCES for c, _n in counts)
    return Feasibility(False, ("trajectory_feasibility",), int(r.time_step), detail, counts,
                       tuple(int(s) for s in bad["time_step"]), model, jumps)


def check_trajectory(steps: pd.DataFrame, vehicle: VehicleParams | None = None, ts: float = 0.1,
                     mapping: str = "exact") -> tuple[Feasibility, pd.DataFrame]:
    """``trajectory_feasibility`` of any run as the 320i's KS states at ``dt = T_s``, with no
    scene (experiments 1-5): the verdict and the :func:`transitions` table."""
    vehicle = vehicle or VehicleParams()
    steps = check_steps(steps, ts)
    table = transitions(ks_states(steps, vehicle, ts, ts, mapping), ts)
    return trajectory_verdict(table), table


# ----------------------------------------------------------------------------- the solution
def _world(scenario: Scenario) -> Any:
    from nnsample.world.commonroad import CommonRoadWorld

    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {type(scenario).__name__}")
    if not isinstance(scenario.world, CommonRoadWorld):
        raise ValueError(f"scenario {scenario.name!r} is not a CommonRoad scene (its world is "
                         f"{type(scenario.world).__name__}); build it with "
                         "nnsample.world.commonroad.from_commonroad")
    return scenario.world


def _cost_id(cost_id: str) -> Any:
    from commonroad.common.solution import CostFunction

    if cost_id not in CostFunction.__members__:
        raise ValueError(f"cost_id must be one of {list(CostFunction.__members__)}, got {cost_id!r}")
    return CostFunction[cost_id]


def solution(scenario: Scenario, steps: pd.DataFrame, cost_id: str = "SM1",
             mapping: str = "exact") -> Any:
    """The run as a commonroad-io ``Solution`` (KS, BMW 320i, one planning problem)."""
    _need_commonroad()
    from commonroad.common.solution import PlanningProblemSolution, Solution, VehicleModel, VehicleType

    world = _world(scenario)
    steps = check_steps(steps, scenario.ts)
    ks = ks_states(steps, scenario.vehicle, scenario.ts, world.dt, mapping)
    pps = PlanningProblemSolution(planning_problem_id=world.problem.planning_problem_id,
                                  vehicle_model=VehicleModel.KS,
                                  vehicle_type=VehicleType[VEHICLE],
                                  cost_function=_cost_id(cost_id),
                                  trajectory=trajectory(ks, world.t0_step))
    return Solution(world.cr.scenario_id, [pps])


def write_solution(scenario: Scenario, steps: pd.DataFrame, path: str | Path,
                   cost_id: str = "SM1", mapping: str = "exact") -> Path:
    """Write the run's solution XML to ``path`` (a file; its folder is made) and return it."""
    from commonroad.common.solution import CommonRoadSolutionWriter

    sol = solution(scenario, steps, cost_id, mapping)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    CommonRoadSolutionWriter(sol).write_to_file(output_path=str(path.parent), filename=path.name,
                                                overwrite=True)
    return path


def check_solution(scenario: Scenario, sol: Any) -> Feasibility:
    """Every solution check of ``commonroad_dc.feasibility.solution_checker`` (one planning
    problem: the run's, so ``ego_collision`` has nothing to check) and the trajectory
    feasibility of every transition.  A check that raises anything but its own exception is
    counted as failed, its error in ``detail``."""
    _need_commonroad()
    from commonroad.planning.planning_problem import PlanningProblemSet
    from commonroad_dc.feasibility import solution_checker as sc

    world = _world(scenario)
    pps_set = PlanningProblemSet([world.problem])
    failed, notes = [], []
    for name in SOLUTION_CHECKS:
        fn = getattr(sc, name)
        args = (pps_set, sol) if name == "solved_all_problems" else (
            (sol, pps_set) if name == "starts_at_correct_state" else (world.cr, pps_set, sol))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = fn(*args)
            ok = bool(res) if name in ("solved_all_problems", "starts_at_correct_state",
                                       "goal_reached") else not res
        except sc.SolutionCheckerException as exc:
            ok = False
            notes.append(f"{name}: {str(exc).splitlines()[0]}")
        except Exception as exc:  # the checker itself broke on this scene: not a pass either
            ok = False
            notes.append(f"{name}: the check raised {type(exc).__name__}: {exc}")
        if not ok:
            failed.append(name)
    traj = sol.planning_problem_solutions[0].trajectory
    ks = np.array([[*s.position, s.steering_angle, s.velocity, s.orientation]
                   for s in traj.state_list])
    tv = trajectory_verdict(transitions(ks, world.dt, traj.initial_time_step))
    failed += list(tv.failed)
    if not tv.feasible:
        notes.append(tv.detail)
    detail = "; ".join(notes) if notes else "every check passed"
    return Feasibility(not failed, tuple(failed), tv.first_step, detail, tv.causes,
                       tv.failed_steps, tv.model_difference and failed == ["trajectory_feasibility"],
                       tv.steering_jumps)


def costs(scenario: Scenario, sol: Any, cost_ids: tuple[str, ...] = COSTS) -> dict[str, float]:
    """``cost_<ID>`` of the solution by the drivability checker's ``CostFunctionEvaluator`` (NaN
    where the evaluator cannot score it, e.g. no lanelet under the trajectory)."""
    _need_commonroad()
    from commonroad.common.solution import VehicleType
    from commonroad_dc.costs.evaluation import CostFunctionEvaluator

    world = _world(scenario)
    traj = sol.planning_problem_solutions[0].trajectory
    out = {}
    for cid in cost_ids:
        ev = CostFunctionEvaluator(_cost_id(cid), VehicleType[VEHICLE])
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = ev.evaluate_pp_solution(world.cr, world.problem, traj)
            out[f"cost_{cid}"] = float(res.total_costs)
        except Exception as exc:  # the evaluator's own failure (route matching): no score
            out[f"cost_{cid}"] = math.nan
            out[f"cost_{cid}_error"] = f"{type(exc).__name__}: {exc}"
    return out


def evaluate(scenario: Scenario, steps: pd.DataFrame, out_dir: str | Path | None = None,
             mapping: str = "exact", name: str | None = None) -> dict[str, Any]:
    """One run, scored as CommonRoad scores a planner: the verdict (:func:`check_solution`;
    ``first_infeasible_step`` is a time step of the scenario), ``cost_SM1`` and ``cost_JB1``, the
    Euler deviation (NaN for a table without controls) and (``out_dir`` given) the solution file
    ``out_dir/solution_<name or scenario.name>.xml``.  Every transition goes through the
    checker's optimiser (about 0.1 s each)."""
    world = _world(scenario)
    steps = check_steps(steps, scenario.ts)
    sol = solution(scenario, steps, COSTS[0], mapping)
    verdict = check_solution(scenario, sol)
    out: dict[str, Any] = dict(
        feasible=verdict.feasible, failed_checks=";".join(verdict.failed),
        first_infeasible_step=verdict.first_step,
        infeasible_transitions=len(verdict.failed_steps),
        causes=";".join(f"{c}:{n}" for c, n in verdict.causes),
        model_difference=verdict.model_difference, steering_jumps=verdict.steering_jumps,
        detail=verdict.detail, mapping=mapping, vehicle_model="KS", vehicle_type=VEHICLE,
        dt=world.dt)
    out.update(costs(scenario, sol))
    if has_controls(steps):
        out.update(euler_deviation(steps, scenario.vehicle, scenario.ts))
    else:
        out.update(euler_dev_max_m=math.nan, euler_dev_mean_m=math.nan,
                   euler_dev_phi_max_rad=math.nan, euler_dev_phi_mean_rad=math.nan)
    out["solution_path"] = None
    if out_dir is not None:
        from commonroad.common.solution import CommonRoadSolutionWriter

        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        fname = f"solution_{name or scenario.name}.xml"
        CommonRoadSolutionWriter(sol).write_to_file(output_path=str(d), filename=fname,
                                                    overwrite=True)
        out["solution_path"] = str(d / fname)
    return out
