"""Closed loop (Algorithm 1): experiment 1 solved with a reduced budget, checked from the records."""

import math

import numpy as np
import pytest

import nnsample as ns
from nnsample.planning import metrics
from nnsample.world import model
from nnsample.world.features import reached


@pytest.fixture(scope="module")
def exp1_runs(ti_cpu):
    sc = ns.scenarios.get("exp1")
    cfg = ns.PlannerConfig(n=512)
    return [ns.simulate(sc, cfg, seed=s) for s in (0, 1)]


def test_exp1_reaches_goal_without_collision(exp1_runs):
    for r in exp1_runs:
        df = r.steps
        assert r.success, r.reason
        final = df[["x", "y", "phi", "v"]].iloc[-1].to_numpy()
        assert reached(final, np.array([0, 0, math.pi, 0]))  # recomputed from the states
        assert not reached(df[["x", "y", "phi", "v"]].iloc[-2].to_numpy(), np.array([0, 0, math.pi, 0]))
        s = metrics.summarize(r)
        assert s["collisions"] == 0 and s["fallbacks"] == 0
        # a turn in place either reverses or drives at least half a circle of the smallest
        # turning radius L / tan(delta_max)
        vp = r.scenario.vehicle
        if s["reversals"] == 0:
            assert s["path_len_m"] >= math.pi * vp.wheelbase / math.tan(vp.delta_max)
        assert s["reversals"] == len(metrics.moves(df["v"].to_numpy())) - 1


def test_records_respect_actuator_limits(exp1_runs):
    vp = ns.VehicleParams()
    for r in exp1_runs:
        df = r.steps.iloc[:-1]
        a0 = np.r_[0.0, df["a0"].to_numpy()]
        assert np.all(np.abs(np.diff(a0)) <= vp.rate_limit(0.1) + 1e-12)
        assert np.all(np.abs(df[["a0", "a1"]].to_numpy()) <= 1.0)
        # the plant: each recorded state follows from the previous one and its control
        z = df[["x", "y", "phi", "v"]].to_numpy()
        nxt = model.step(z[:-1], df[["a0", "a1"]].to_numpy()[:-1], vp, 0.1)
        assert np.allclose(nxt, z[1:], atol=1e-12)
        assert (df["tau_a_s"] > 0).all()


def test_step_record_columns(exp1_runs):
    cols = {"t", "x", "y", "phi", "v", "a0", "a1", "waypoint", "tau_a_s", "reached_in_prediction",
            "fallback"}
    assert cols <= set(exp1_runs[0].steps.columns)


def test_boxed_in_car_falls_back_cleanly(ti_cpu):
    # points closing in on the car from every side at 1 m/s: every candidate collides
    ang = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    pts = np.column_stack([3.0 * np.cos(ang), 3.0 * np.sin(ang), ang + math.pi, np.full(24, 1.0)])
    sc = ns.Scenario("boxed", ns.Mission([0, 0, 0, 0], [[10, 0, 0, 0]]), obstacle_points=pts,
                     time_limit_s=3.0)
    r = ns.simulate(sc, ns.PlannerConfig(n=64, n_restarts=2), seed=0)
    assert not r.success and "time limit" in r.reason
    steps = r.steps.iloc[:-1]
    fb = steps["fallback"]
    assert fb.any() and (steps.loc[fb, "plan_status"] == "collided").all()
    # evasive while the collision is still ahead; once the pose itself collides: hold the
    # steering and brake towards standstill
    now = steps[fb & (steps["plan_value"] == 0)]
    assert len(now) and len(steps[fb & (steps["plan_value"] > 0)])
    a = now[["a0", "a1"]].to_numpy()
    vp = sc.vehicle
    want = np.clip(-now["v"].to_numpy() / 0.1, vp.uv_min, vp.uv_max)
    assert np.allclose(model.map_controls(a, vp)[1], want, atol=1e-9)
    prev_a0 = steps["a0"].shift(1).fillna(0.0)[now.index]
    assert np.allclose(now["a0"], prev_a0)


def test_custom_mission_from_a_notebook_cell(ti_cpu):
    mission = ns.Mission(start=[0, 2, 0, 0], waypoints=[[4, 2, 0, 0]])
    sc = ns.Scenario(name="my-lot", mission=mission, obstacle_points=None, road_bounds=None,
                     time_limit_s=15)
    r = ns.simulate(sc, ns.PlannerConfig(n=256), seed=0)
    assert r.success


def test_snapshot_draws_the_fan_of_the_batch_theta_star_is_chosen_in():
    """The overview figure's fan is the last restart's batch (row 0: its incumbent, the result of
    the restarts before it), so it is no better than the winner; restart 1's is around the warm
    start.  NumPy twin, n = 64, three steps."""
    from nnsample.experiments import closed_loop
    from nnsample.world import scenarios

    cfg = ns.PlannerConfig(n=64, backend="numpy")
    sc = scenarios.get("exp3-explicit")
    last = closed_loop.snapshot(sc, cfg, seed=0, t_s=0.2, n_fan=16)
    assert last.restart == cfg.n_restarts and len(last.fan.status) == 16
    assert int(last.winner.status[0]) <= int(last.fan.status[0])  # REACHED < FREE < COLLIDED
    first = closed_loop.snapshot(sc, cfg, seed=0, t_s=0.2, n_fan=16, restart=1)
    assert first.restart == 1 and first.step == last.step
    with pytest.raises(ValueError, match="restart must be in"):
        closed_loop.snapshot(sc, cfg, seed=0, t_s=0.0, n_fan=4, restart=0)
