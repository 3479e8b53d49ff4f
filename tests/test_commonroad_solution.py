"""CommonRoad solutions of runs: the export (KS, BMW 320i) reads back, the drivability checker's
feasibility verdict names what fails, the costs, the exact re-integration of the paper's Euler
states, and the committed ZAM run as the real case."""

import math

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("commonroad")
pytest.importorskip("commonroad_dc")
pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

from commonroad.common.solution import CommonRoadSolutionReader  # noqa: E402

import nnsample as ns  # noqa: E402
from nnsample.common.paths import REPO  # noqa: E402
from nnsample.world import commonroad_solution as cs  # noqa: E402
from nnsample.world.model import VehicleParams, step  # noqa: E402

ZAM = "commonroad:data/commonroad/ZAM_Tutorial-1_1_T-1.xml"
VP = VehicleParams()


@pytest.fixture(scope="module")
def zam():
    return ns.scenarios.get(ZAM)


#: the step tables of seeds 0 and 2 of data/commonroad-ZAM_Tutorial-1_1_T-1 as committed at 41f0a65
#: (the runs issue 31 read; the committed runs have since been rerun with the new goal mapping)
ZAM_RUNS = REPO / "tests" / "data" / "zam_runs_41f0a65"


def _zam_run(seed):
    return pd.read_csv(ZAM_RUNS / f"seed_{seed}.csv")


@pytest.fixture(scope="module")
def zam_seed0():
    return _zam_run(0)


def _drive(z0, controls, vp=VP, ts=0.1):
    """A step table driven by the paper's Euler model with the given (a0, a1) per step."""
    z, rows = np.asarray(z0, float), []
    for k, a in enumerate(controls):
        rows.append(dict(t=k * ts, x=z[0], y=z[1], phi=z[2], v=z[3], a0=a[0], a1=a[1]))
        z = step(z, np.asarray(a, float), vp, ts)
    rows.append(dict(t=len(controls) * ts, x=z[0], y=z[1], phi=z[2], v=z[3], a0=np.nan,
                     a1=np.nan))
    return pd.DataFrame(rows)


def _hold(vp=VP):
    return -1.0 - 2.0 * vp.uv_min / (vp.uv_max - vp.uv_min)  # a1 of zero acceleration


def _turn(v=8.0, n=30):
    """Steering ramped at the paper's rate to 0.3 and held, at speed v."""
    a0 = [min(0.05 * k, 0.3) for k in range(n)]
    return _drive([0.0, 0.0, 0.0, v], [(a, _hold()) for a in a0])


# ----------------------------------------------------------------------------- integration
def test_euler_deviation_zero_straight_positive_in_a_turn():
    straight = _drive([0.0, 0.0, 0.3, 10.0], [(0.0, _hold())] * 20)
    dev = cs.euler_deviation(straight, VP, 0.1)
    assert dev["euler_dev_max_m"] == pytest.approx(0.0, abs=1e-9)
    assert dev["euler_dev_phi_max_rad"] == pytest.approx(0.0, abs=1e-12)
    turn = cs.euler_deviation(_turn(), VP, 0.1)
    assert turn["euler_dev_max_m"] > 0.05 and turn["euler_dev_mean_m"] > 0.0
    # accelerating straight: Euler misses u T^2 / 2 per step, summed
    acc = _drive([0.0, 0.0, 0.0, 5.0], [(0.0, 1.0)] * 10)
    miss = 0.5 * VP.uv_max * 0.01 * 10
    assert cs.euler_deviation(acc, VP, 0.1)["euler_dev_max_m"] == pytest.approx(miss, rel=1e-9)


def test_exact_states_follow_a_circle_at_constant_steering():
    """Constant steering and speed: the rear axle stays on the circle of radius l / tan(delta)."""
    n, a0 = 40, 0.5
    ex = cs.exact_states(_drive([0.0, 0.0, 0.0, 6.0], [(a0, _hold())] * n), VP, 0.1)
    r = VP.wheelbase / math.tan(a0 * VP.delta_max)
    rear = ex[:, :2] - VP.lr * np.column_stack([np.cos(ex[:, 2]), np.sin(ex[:, 2])])
    start = rear[0]
    d = np.hypot(rear[:, 0] - start[0], rear[:, 1] - (start[1] + r))
    assert np.allclose(d, r, atol=1e-9)
    assert ex[-1, 2] == pytest.approx(6.0 * n * 0.1 / r, rel=1e-12)


def test_ks_states_at_a_finer_dt_interleave_the_step_ends():
    steps = _turn()
    a = cs.ks_states(steps, VP, 0.1, 0.1)
    b = cs.ks_states(steps, VP, 0.1, 0.05)
    assert len(b) == 2 * len(a) - 1
    assert np.allclose(b[::2], a, atol=1e-9)
    p = cs.ks_parameters()
    # the rear axle is the paper's: position b ahead of it, steering of the same curvature
    z = cs.exact_states(steps, VP, 0.1)
    e = np.column_stack([np.cos(z[:, 2]), np.sin(z[:, 2])])
    assert np.allclose(a[:, :2] - p.b * e, z[:, :2] - VP.lr * e, atol=1e-12)
    k = np.tan(steps["a0"].to_numpy()[:-1] * VP.delta_max) / VP.wheelbase
    assert np.allclose(np.tan(a[:-1, 2]) / (p.a + p.b), k, atol=1e-12)


# ----------------------------------------------------------------------------- feasibility
def test_hand_built_turn_is_feasible_exact_and_not_as_euler():
    """At 8 m/s and up to 12 deg the exact states pass every transition; the same run read as
    its Euler states fails on tolerance (the sideways a_lat T^2 / 2 Euler misses)."""
    steps = _turn()
    ok, table = cs.check_trajectory(steps, VP, 0.1, "exact")
    assert ok.feasible and ok.failed == () and ok.first_step is None
    assert table["feasible"].all() and len(table) == len(steps) - 1
    bad, _ = cs.check_trajectory(steps, VP, 0.1, "euler")
    assert not bad.feasible and bad.failed == ("trajectory_feasibility",)
    assert dict(bad.causes).keys() == {"tolerance"} and not bad.model_difference


def test_impossible_acceleration_names_the_check_and_step():
    """A table without controls (a peer's) whose speed jumps by 3 m/s in one step (30 m/s^2)."""
    def straight(v):
        x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.1)])
        return pd.DataFrame(dict(t=np.arange(len(v)) * 0.1, x=x, y=0.0, phi=0.0, v=v,
                                 a0=np.nan, a1=np.nan))

    ok, _ = cs.check_trajectory(straight(np.full(13, 10.0)), VP, 0.1)
    assert ok.feasible
    v, table = cs.check_trajectory(straight(np.r_[np.full(6, 10.0), np.full(7, 13.0)]), VP, 0.1)
    assert not v.feasible and v.failed == ("trajectory_feasibility",)
    assert v.first_step == 5 and v.failed_steps == (5,)
    assert v.causes == (("acceleration_limit", 1),) and v.model_difference
    assert "acceleration_limit" in v.detail and "time step 5" in v.detail
    assert table.loc[5, "acceleration"] == pytest.approx(30.0)


def test_friction_circle_at_full_lock_is_a_model_difference():
    """Full lock at 10 m/s: 33 m/s^2 sideways, feasible for the paper's model, not for KS."""
    steps = _drive([0.0, 0.0, 0.0, 10.0], [(min(0.05 * k, 1.0), _hold()) for k in range(30)])
    v, table = cs.check_trajectory(steps, VP, 0.1)
    assert not v.feasible and dict(v.causes).get("friction_circle", 0) > 0
    assert v.model_difference and "friction_circle" in v.detail
    first = table.loc[table["time_step"] == v.first_step].iloc[0]
    assert first["friction"] > first["a_max"]


def test_derived_controls_of_a_table_without_them():
    """A peer's table (a0, a1 NaN) with the exact states of a turn: the derived curvature and
    acceleration reproduce it, and it is feasible as recorded."""
    steps = _turn()
    z = cs.exact_states(steps, VP, 0.1)
    peer = steps.copy()
    peer[["x", "y", "phi", "v"]] = z
    peer[["a0", "a1"]] = np.nan
    curv, acc = cs.derived_controls(peer, 0.1)
    want = np.tan(steps["a0"].to_numpy()[:-1] * VP.delta_max) / VP.wheelbase
    assert np.allclose(curv, want, atol=1e-9) and np.allclose(acc, 0.0, atol=1e-9)
    v, _ = cs.check_trajectory(peer, VP, 0.1)
    assert v.feasible


# ----------------------------------------------------------------------------- the real case
def test_committed_zam_run_exported_checked_and_scored(zam, zam_seed0, tmp_path):
    r = cs.evaluate(zam, zam_seed0, out_dir=tmp_path)
    assert r["feasible"] and r["failed_checks"] == "" and r["first_infeasible_step"] is None
    for c in cs.COSTS:
        assert math.isfinite(r[f"cost_{c}"]) and r[f"cost_{c}"] > 0
    assert r["cost_JB1"] == pytest.approx(3.5)  # JB1 is the time: 35 steps of 0.1 s
    assert 0.0 < r["euler_dev_max_m"] < 0.2
    sol = CommonRoadSolutionReader.open(r["solution_path"])
    pps = sol.planning_problem_solutions[0]
    assert pps.vehicle_model.name == "KS" and pps.vehicle_type.name == "BMW_320i"
    assert pps.planning_problem_id == zam.world.problem.planning_problem_id
    assert str(sol.scenario_id) == str(zam.world.cr.scenario_id)
    ks = cs.ks_states(cs.check_steps(zam_seed0, 0.1), zam.vehicle, 0.1, zam.world.dt)
    back = np.array([[*s.position, s.steering_angle, s.velocity, s.orientation]
                     for s in pps.trajectory.state_list])
    assert back.shape == ks.shape and np.allclose(back, ks, rtol=0, atol=1e-9)
    assert [s.time_step for s in pps.trajectory.state_list] == list(range(len(ks)))


def test_committed_zam_run_read_as_euler_states_fails_on_tolerance(zam, zam_seed0):
    """The issue's finding and its cause: 7 of 35 transitions, all where |a0| = 0.05 at 22 m/s
    (6.5 m/s^2 sideways: Euler misses 3.3 cm > 2 cm), none a limit of the 320i."""
    r = cs.evaluate(zam, zam_seed0, mapping="euler")
    assert not r["feasible"] and r["failed_checks"] == "trajectory_feasibility"
    assert r["infeasible_transitions"] == 7 and r["causes"] == "tolerance:7"
    assert r["first_infeasible_step"] == 0 and not r["model_difference"]


def test_committed_zam_swerve_fails_the_friction_circle_a_model_difference(zam, tmp_path):
    """Seed 2 steers 4 deg at 22 m/s: 13.7 m/s^2 sideways, over the 320i's 11.5 (the paper's
    model has no friction limit).  Named as such, with its first step; the file still written."""
    steps = _zam_run(2)
    r = cs.evaluate(zam, steps)
    assert not r["feasible"] and r["failed_checks"] == "trajectory_feasibility"
    assert r["causes"] == "friction_circle:9" and r["model_difference"]
    assert r["first_infeasible_step"] == 1 and "friction_circle" in r["detail"]
    path = cs.write_solution(zam, steps, tmp_path / "sub" / "s.xml", cost_id="JB1")
    back = CommonRoadSolutionReader.open(str(path))
    assert back.planning_problem_solutions[0].cost_function.name == "JB1"
    assert len(back.planning_problem_solutions[0].trajectory.state_list) == len(steps)


def test_goal_missed_is_named(zam, zam_seed0):
    """The run cut before the goal: goal_reached fails, the trajectory stays feasible."""
    r = cs.evaluate(zam, zam_seed0.iloc[:21].reset_index(drop=True))
    assert not r["feasible"] and r["failed_checks"] == "goal_reached"
    assert r["first_infeasible_step"] is None


def test_solution_steps_are_the_scenarios_when_dt_differs(zam_seed0, tmp_path):
    """The ZAM scene at dt = 0.2 s: the run's 3.5 s become 18 states at the scenario's steps 0..17
    (every other step end); its goal interval now lies at 7 s, so the run misses it."""
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad.common.file_writer import CommonRoadFileWriter, OverwriteExistingFile

    cr, pps = CommonRoadFileReader(str(REPO / "data" / "commonroad" / "ZAM_Tutorial-1_1_T-1.xml")
                                   ).open()
    cr.dt = 0.2
    out = tmp_path / "dt02.xml"
    CommonRoadFileWriter(cr, pps, "t", "t", "t", set(), decimal_precision=12).write_to_file(
        str(out), OverwriteExistingFile.ALWAYS)
    sc = ns.scenarios.get(f"commonroad:{out}")
    r = cs.evaluate(sc, zam_seed0, out_dir=tmp_path)
    states = CommonRoadSolutionReader.open(r["solution_path"]).planning_problem_solutions[0]
    assert [s.time_step for s in states.trajectory.state_list] == list(range(18))
    at_01 = cs.ks_states(cs.check_steps(zam_seed0, 0.1), sc.vehicle, 0.1, 0.1)
    back = np.array([[*s.position, s.steering_angle, s.velocity, s.orientation]
                     for s in states.trajectory.state_list])
    assert np.allclose(back, at_01[::2], atol=1e-9)
    assert "goal_reached" in r["failed_checks"].split(";")


# ----------------------------------------------------------------------------- errors
def test_bad_input_names_the_field(zam, zam_seed0, tmp_path):
    exp1 = ns.scenarios.get("exp1")
    with pytest.raises(ValueError, match="not a CommonRoad scene"):
        cs.evaluate(exp1, zam_seed0)
    with pytest.raises(ValueError, match=r"lacks the column\(s\) \['a1'\]"):
        cs.evaluate(zam, zam_seed0.drop(columns="a1"))
    bad = zam_seed0.copy()
    bad.loc[3, "t"] = 0.35
    with pytest.raises(ValueError, match=r"steps\.t must be k \* T_s .* got t = 0\.35 at row 3"):
        cs.evaluate(zam, bad)
    bad = zam_seed0.copy()
    bad.loc[4, "v"] = np.inf
    with pytest.raises(ValueError, match=r"steps\.v must be finite, got inf at row 4"):
        cs.evaluate(zam, bad)
    bad = zam_seed0.copy()
    bad.loc[2, "a0"] = np.nan
    with pytest.raises(ValueError, match=r"steps\.a0 must be finite .* got nan at row 2"):
        cs.evaluate(zam, bad)
    bad = zam_seed0.copy()
    bad.loc[2, "a1"] = 1.5
    with pytest.raises(ValueError, match=r"steps\.a0/a1 must lie in \[-1, 1\].* at row 2"):
        cs.evaluate(zam, bad)
    with pytest.raises(ValueError, match="at least 2 rows"):
        cs.evaluate(zam, zam_seed0.iloc[:1])
    with pytest.raises(ValueError, match="mapping must be 'exact' or 'euler', got 'rk4'"):
        cs.evaluate(zam, zam_seed0, mapping="rk4")
    with pytest.raises(ValueError, match="cost_id must be one of"):
        cs.write_solution(zam, zam_seed0, tmp_path / "s.xml", cost_id="XX9")
