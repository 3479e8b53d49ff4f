"""RRT baselines on OMPL (issue 4): behaviour with small iteration budgets."""

import argparse
import math

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("ompl")

from nnsample import scenarios  # noqa: E402
from nnsample.baselines import rrt  # noqa: E402
from nnsample.collision import collides, halfplanes  # noqa: E402
from nnsample.model import VehicleParams, step  # noqa: E402

SMALL = rrt.RRTConfig(iterations=2000, rrtstar_iterations=100, control_iterations=1500)


@pytest.fixture(scope="module")
def exp1():
    return scenarios.get("exp1")


@pytest.fixture(scope="module")
def exp5():
    return scenarios.get("exp5-2wp")


def test_reeds_shepp_rrt_solves_exp1_within_the_vehicle_curvature(exp1):
    res = rrt.plan(exp1, "RRT", "reedsshepp", SMALL, seed=0)
    assert res.success, res.reason
    assert res.iterations > 0 and math.isfinite(res.plan_time_s)
    assert res.metrics["max_curvature_ratio"] <= 1.0 + 1e-6
    assert res.metrics["max_slip_deg"] < 1.0
    end = res.steps[["x", "y", "phi"]].to_numpy()[-1]
    assert abs(end[0]) <= 1.0 and abs(end[1]) <= 0.25
    assert abs(math.remainder(end[2] - math.pi, 2 * math.pi)) <= math.radians(10)


def test_dubins_path_has_no_cusps(exp1):
    for planner in ("RRT", "RRTConnect"):
        res = rrt.plan(exp1, planner, "dubins", SMALL, seed=1)
        assert res.success, res.reason
        assert res.metrics["cusps"] == 0
        assert np.all(res.steps["v"].to_numpy()[:-1] > 0)  # forward only
        assert res.metrics["max_curvature_ratio"] <= 1.0 + 1e-6


def test_state_validity_rejects_a_pose_on_an_obstacle_point(exp5):
    chk = rrt.ValidityChecker(exp5, margin_m=8.0)
    p = exp5.obstacle_points[0, :2]
    assert not chk.valid_cog(p[0], p[1], 0.3)
    lr = exp5.vehicle.lr
    assert not chk.valid_rear(p[0] - lr * math.cos(0.3), p[1] - lr * math.sin(0.3), 0.3)
    assert chk.valid_cog(0.0, 2.0, 0.0)  # the start
    assert not chk.valid_cog(chk.bounds[1] + 1.0, 0.0, 0.0)  # outside the planning box


def test_scalar_check_equals_project_collides(exp5):
    chk = rrt.ValidityChecker(exp5, margin_m=8.0)
    hp = halfplanes(VehicleParams().chassis)
    pts = exp5.obstacle_points[:, :2]
    rng = np.random.default_rng(0)
    near = pts[rng.integers(0, len(pts), 3000)] + rng.uniform(-2.5, 2.5, (3000, 2))
    poses = np.column_stack([near, rng.uniform(-math.pi, math.pi, 3000)])
    ref = collides(poses, pts, hp).any(axis=-1)
    ours = np.array([chk.colliding_cog(*p) for p in poses])
    assert ref.any() and (~ref).any()
    np.testing.assert_array_equal(ours, ref)
    np.testing.assert_array_equal(chk.colliding_poses(poses), ref)


def test_seeds_reproduce_exactly(exp1):
    a = rrt.plan(exp1, "RRT", "se2", SMALL, seed=3)
    rrt.plan(exp1, "RRTConnect", "reedsshepp", SMALL, seed=7)  # something in between
    b = rrt.plan(exp1, "RRT", "se2", SMALL, seed=3)
    c = rrt.plan(exp1, "RRT", "se2", SMALL, seed=4)
    pd.testing.assert_frame_equal(a.steps, b.steps, check_exact=True)
    assert a.iterations == b.iterations
    assert not (len(a.steps) == len(c.steps) and np.array_equal(a.steps["x"], c.steps["x"]))


def test_control_rrt_respects_rate_limit_and_the_model(exp1):
    cfg = SMALL
    res = rrt.plan(exp1, "RRT", "control", cfg, seed=0)
    s = res.steps
    a = s[["a0", "a1"]].to_numpy()[:-1]
    assert len(a) > 10
    assert np.all(np.abs(a) <= 1.0 + 1e-12)
    a0 = np.concatenate([[0.0], a[:, 0]])  # a0 starts at 0 (carried in the state)
    assert np.max(np.abs(np.diff(a0))) <= 0.05 + 1e-12
    # the states are the paper's model driven by these controls
    vp = exp1.vehicle
    z = np.array(exp1.mission.start, float)
    for t in range(len(a)):
        np.testing.assert_allclose(s[["x", "y", "phi", "v"]].to_numpy()[t], z, atol=1e-9)
        z = step(z, a[t], vp, cfg.ts)
    assert res.metrics["max_steer_rate_ratio"] <= 1.0 + 1e-9
    assert res.metrics["max_curvature_ratio"] <= 1.0 + 1e-9
    assert res.metrics["jaggedness"] > 0
    assert res.iterations_total == cfg.control_iterations or res.success


def test_rrtstar_keeps_its_budget_and_reports_the_first_solution(exp1):
    res = rrt.plan(exp1, "RRTstar", "reedsshepp", SMALL, seed=0)
    assert res.success, res.reason
    assert res.iterations_total == SMALL.rrtstar_iterations
    assert 0 < res.iterations <= res.iterations_total


def test_geometric_metrics_on_known_paths():
    vp = VehicleParams()
    R = rrt.turning_radius(vp)
    th = np.linspace(0, math.pi, 400)
    xr, yr = R * np.sin(th), R * (1 - np.cos(th))  # rear axle on a full-lock circle
    x, y = xr + vp.lr * np.cos(th), yr + vp.lr * np.sin(th)
    m = rrt.geometric_metrics(x, y, th, vp, speed=5 / 3.6, ts=0.1)
    assert m["cusps"] == 0 and abs(m["max_curvature_ratio"] - 1.0) < 1e-6
    assert m["max_steer_rate_ratio"] == pytest.approx(0.0, abs=1e-6)
    # straight forward then straight back: one cusp, no curvature
    xs = np.concatenate([np.linspace(0, 2, 50), np.linspace(2, 0, 50)[1:]])
    m = rrt.geometric_metrics(xs, 0 * xs, 0 * xs, vp, 1.0, 0.1)
    assert m["cusps"] == 1 and m["max_curvature_ratio"] == 0.0
    # turning on the spot (about the rear axle): infinite curvature
    ph = np.linspace(0, 1, 5)
    m = rrt.geometric_metrics(vp.lr * np.cos(ph), vp.lr * np.sin(ph), ph, vp, 1.0, 0.1)
    assert math.isinf(m["max_curvature_ratio"])
    # straight, then full lock at once: steering jumps by delta_max within one step
    xs = np.linspace(0, 3, 151)
    xa = np.concatenate([xs, 3 + R * np.sin(th[1:100])])
    ya = np.concatenate([0 * xs, R * (1 - np.cos(th[1:100]))])
    pa = np.concatenate([0 * xs, th[1:100]])
    m = rrt.geometric_metrics(xa + vp.lr * np.cos(pa), ya + vp.lr * np.sin(pa), pa, vp, 1.0, 0.1)
    assert m["max_steer_rate_ratio"] == pytest.approx(vp.delta_max / (vp.delta_rate_max * 0.1))


def test_control_metrics_jaggedness():
    vp = VehicleParams()
    df = pd.DataFrame(dict(x=[0.0, 1.0, 2.0, 3.0], y=0.0, phi=0.0, v=[1.0, 1.0, 1.0, 1.0],
                           a0=[0.0, 0.05, 0.0, np.nan], a1=[0.0, 0.5, 0.5, np.nan]))
    m = rrt.control_metrics(df, vp, 0.1)
    assert m["path_len_m"] == pytest.approx(3.0)
    assert m["jaggedness"] == pytest.approx((0.05 + 0.5 + 0.05) / 3.0)
    assert m["max_steer_rate_ratio"] == pytest.approx(1.0)
    assert m["cusps"] == 0


def _args(**kw):
    from nnsample import cli_rrt

    ap = argparse.ArgumentParser()
    cli_rrt.add_parser(ap.add_subparsers())
    argv = ["rrt"]
    for k, v in kw.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    return ap.parse_args(argv)


def test_cli_bad_input_names_the_field(tmp_path):
    from nnsample import cli_rrt

    with pytest.raises(ValueError, match="experiment.*exp9"):
        cli_rrt.main(_args(experiment="exp9"))
    with pytest.raises(ValueError, match="seeds.*0"):
        cli_rrt.main(_args(experiment="exp1", seeds=0))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="out"):
        cli_rrt.main(_args(experiment="exp1", seeds=1, out=blocker / "sub"))
    with pytest.raises(ValueError, match="space"):
        rrt.plan(scenarios.get("exp1"), "RRT", "hyperbolic")
    with pytest.raises(ValueError, match="RRTConfig.iterations"):
        rrt.RRTConfig(iterations=0)


def test_cli_writes_summary_and_paths(tmp_path, capsys):
    from nnsample import cli_rrt

    args = _args(experiment="exp5-2wp", seeds=1, out=tmp_path, iterations=1500,
                 rrtstar_iterations=30, control_iterations=300)
    args.quiet = True
    assert cli_rrt.main(args) == 0
    d = tmp_path / "rrt" / "exp5-2wp"
    summary = pd.read_csv(d / "summary.csv")
    assert list(summary.columns) == rrt.SUMMARY_COLUMNS
    assert len(summary) == len(rrt.COMBINATIONS)
    paths = pd.read_csv(d / "paths.csv")
    assert {"planner", "space", "seed", "t", "x", "y", "phi", "v", "a0", "a1"} <= set(paths)
    rs = summary[(summary.planner == "RRT") & (summary.space == "reedsshepp")].iloc[0]
    assert bool(rs.success)
    dub = summary[summary.space == "dubins"]
    assert (dub.cusps.fillna(0) == 0).all()
