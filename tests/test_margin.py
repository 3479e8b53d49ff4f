"""The safety margin (``PlannerConfig.safety_margin_m``): the chassis inflated by m metres (its
mitred offset) in the kernel, the NumPy twin and the verifier alike; bad values refused.

Every Taichi test here builds the one margin variant (NN-[5,2,2], 8 lanes, swept, no recording,
m = MARGIN), so that the suite compiles a single new kernel (``scripts/warm_kernels.py``)."""

import json
import math
import shutil

import numpy as np
import pandas as pd
import pytest

import nnsample as ns
from nnsample.common.paths import REPO
from nnsample.experiments import registry
from nnsample.nn.config import LEGACY_FIELDS
from nnsample.nn.rollout import COLLIDED, REACHED, rollout_numpy
from nnsample.nn.tshc import rollout_taichi
from nnsample.world import verify
from nnsample.world.collision import (
    chassis_radius,
    checked_chassis,
    clearance,
    collides,
    halfplanes,
    inflate,
)

MARGIN = 0.3
VP = ns.VehicleParams()


@pytest.fixture(scope="module")
def cfg(ti_cpu):
    return ns.PlannerConfig(n=64, safety_margin_m=MARGIN)


# ------------------------------------------------------------------ the field and its geometry
@pytest.mark.parametrize("bad", [-0.1, -1e-12, math.nan, math.inf, True, "0.3", None])
def test_bad_margins_refused(bad):
    with pytest.raises(ValueError, match=r"PlannerConfig\.safety_margin_m") as e:
        ns.PlannerConfig(safety_margin_m=bad)
    assert repr(bad) in str(e.value)


def test_default_and_legacy_runs_have_no_margin():
    assert ns.PlannerConfig().safety_margin_m == 0.0 and LEGACY_FIELDS["safety_margin_m"] == 0.0
    legacy = REPO / "data" / "default-stage3" / "exp1" / "run.json"  # recorded before the field
    old = json.loads(legacy.read_text())["settings"]["config"]
    assert "safety_margin_m" not in old  # a run.json from before the field
    assert registry.get("nn").config_from_dict(old).safety_margin_m == 0.0


def test_zero_margin_is_the_chassis_bit_for_bit():
    hp, r = checked_chassis(VP.chassis, 0.0)
    assert np.array_equal(hp, halfplanes(VP.chassis)) and r == chassis_radius(VP.chassis)
    assert np.array_equal(inflate(VP.chassis, 0.0), np.asarray(VP.chassis))


@pytest.mark.parametrize("poly", [VP.chassis, [(2.0, 0.0), (1.0, 1.5), (-1.0, 1.5), (-2.0, 0.0),
                                               (-1.0, -1.5), (1.0, -1.5)]])
def test_inflated_polygon_is_the_mitred_offset(poly):
    """Every edge of the inflated polygon lies ``m`` outside the chassis edge it came from, its
    half-planes are the chassis' with offsets + m, and the radius is its farthest vertex."""
    hp, r = checked_chassis(poly, MARGIN)
    big = inflate(poly, MARGIN)
    h0 = halfplanes(poly)
    assert np.allclose(hp[:, :2], h0[:, :2]) and np.allclose(hp[:, 2], h0[:, 2] + MARGIN)
    assert np.allclose(halfplanes(big), hp, atol=1e-12)
    assert r == pytest.approx(float(np.max(np.hypot(*big.T))))
    if len(poly) == 4:  # the rectangle's corners move by m sqrt 2
        assert np.allclose(np.hypot(*(big - np.asarray(poly)).T), MARGIN * math.sqrt(2))


def test_engine_compiles_and_parametrises_the_inflated_chassis(cfg):
    """The kernel's half-planes and its radius (the swept margin's r_c, the grid's reach) are
    the inflated chassis'; at m = 0 the chassis' own."""
    from nnsample.nn import stages as ST
    from nnsample.nn.engine import kernel_params

    hp, r = checked_chassis(VP.chassis, MARGIN)
    args = (VP, np.zeros(4), 0.0, np.ones(4))
    assert kernel_params(cfg, *args)[ST.P_RC] == np.float32(r)
    assert kernel_params(cfg.with_(safety_margin_m=0.0), *args)[ST.P_RC] == np.float32(
        chassis_radius(VP.chassis))
    assert r > chassis_radius(VP.chassis) + MARGIN  # the mitred corner, beyond a disk's reach


def _probes(pose):
    """(world point, distance to the chassis, inside the mitred offset?) at the rectangle's
    four edges (their middles and off-centre) and its corners along the bisector, at 0.25 and
    0.35 m; ``pose`` the chassis pose."""
    out = []
    c, s = math.cos(pose[2]), math.sin(pose[2])

    def world(q):
        return np.array([pose[0] + c * q[0] - s * q[1], pose[1] + s * q[0] + c * q[1]])

    for d in (0.25, 0.35):
        for q in ((1.8 + d, 0.0), (1.8 + d, 0.7), (0.3, 1.0 + d), (-1.5, 1.0 + d),
                  (-2.0 - d, -0.4), (-0.9, -1.0 - d)):
            out.append((world(q), d, d < MARGIN))
    # beyond a corner along its bisector: a disk of radius m would stop at 0.3, the mitre
    # reaches 0.3 sqrt 2 = 0.424
    for d in (0.35, 0.40, 0.45):
        for corner, sx, sy in (((1.8, 1.0), 1, 1), ((-2.0, -1.0), -1, -1), ((1.8, -1.0), 1, -1)):
            q = (corner[0] + sx * d / math.sqrt(2), corner[1] + sy * d / math.sqrt(2))
            out.append((world(q), d, d < MARGIN * math.sqrt(2)))
    return out


POSE = np.array([3.0, -2.0, 0.7])


def test_a_point_collides_iff_it_is_inside_the_margin_numpy():
    hp, _ = checked_chassis(VP.chassis, MARGIN)
    for p, d, inside in _probes(POSE):
        assert clearance(POSE, p[None], VP.chassis) == pytest.approx(d, abs=1e-9)
        assert bool(collides(POSE, p[None], hp)[0]) == inside, (p, d)
        assert not collides(POSE, p[None], halfplanes(VP.chassis))[0]  # all outside the chassis


def test_a_point_collides_iff_it_is_inside_the_margin_kernel_and_twin(cfg):
    """The start pose's check of the kernel and of the twin (every candidate COLLIDED at step 0)
    with one point at distance d: iff d < m off an edge, inside the mitre beyond a corner."""
    z0 = np.r_[POSE, 0.0]
    theta = np.zeros((8, 18))
    goal = np.array([20.0, 0.0, 0.0, 0.0])
    for p, d, inside in _probes(POSE):
        obs = np.array([[p[0], p[1], 0.0, 0.0]])
        t = rollout_taichi(theta, z0, 0.0, goal, obs, cfg)
        n = rollout_numpy(theta, z0, 0.0, goal, obs, vp=VP, **cfg.twin_kwargs())
        for r in (t, n):
            start_hit = bool(np.all(r.status == COLLIDED) and np.all(r.steps == 0))
            assert start_hit == inside, (p, d, r.status, r.steps)


def _scene(r, m_static=120, m_moving=20):
    """Static points (enough for the kernel's grid) and moving ones around the start."""
    st = np.column_stack([r.uniform(-12, 12, m_static), r.uniform(-12, 12, m_static),
                          np.zeros(m_static), np.zeros(m_static)])
    st = st[np.hypot(st[:, 0], st[:, 1]) > 3.5]  # the start pose stays free, with its margin
    mv = np.column_stack([r.uniform(-15, 15, m_moving), r.uniform(-15, 15, m_moving),
                          r.uniform(-3, 3, m_moving), r.uniform(0, 3, m_moving)])
    mv = mv[np.hypot(mv[:, 0], mv[:, 1]) > 4.0]
    return np.vstack([mv, st])


@pytest.mark.parametrize("bound", [None, 40])
def test_kernel_matches_twin_with_a_margin(cfg, bound):
    """Random networks among static (gridded) and moving points: the kernel's statuses, steps
    and collision steps are the twin's with the same margin; the margin makes a difference (the
    twin without it differs), so a kernel that ignored it would fail."""
    c = cfg.with_(n=256)
    r = np.random.default_rng(31)
    theta = r.normal(size=(c.n, 18)) * 0.7
    obs = _scene(r)
    z0, goal = np.array([0.5, -0.3, 0.2, 2.0]), np.array([6.0, 3.0, 1.0, 0.0])
    t = rollout_taichi(theta, z0, 0.1, goal, obs, c, bound=bound)
    n = rollout_numpy(theta, z0, 0.1, goal, obs, vp=VP, bound=bound, **c.twin_kwargs())
    assert np.array_equal(t.status, n.status) and np.array_equal(t.steps, n.steps)
    stepv = np.isin(t.status, [REACHED, COLLIDED])
    assert np.array_equal(t.value[stepv], n.value[stepv])
    z = rollout_numpy(theta, z0, 0.1, goal, obs, vp=VP, bound=bound,
                      **c.with_(safety_margin_m=0.0).twin_kwargs())
    hit_m, hit_0 = n.status == COLLIDED, z.status == COLLIDED
    assert np.all(hit_m | ~hit_0)  # whatever collides without the margin collides with it
    assert (hit_m & ~hit_0).sum() + (hit_m & hit_0 & (n.value < z.value)).sum() >= 5


def test_kernel_matches_twin_with_a_margin_fast_points(cfg):
    """Points crossing at 20-30 m/s: the swept chords against the inflated chassis (its radius
    in the swept margin) agree between the kernel and the twin."""
    c = cfg.with_(n=128, horizon=60)
    r = np.random.default_rng(14)
    theta = r.normal(size=(c.n, 18)) * 0.5
    m = 12
    obs = np.column_stack([r.uniform(3, 30, m), r.uniform(-30, -5, m), np.full(m, math.pi / 2),
                           r.uniform(20, 30, m)])
    z0, goal = np.array([0.0, 0.0, 0.0, 8.0]), np.array([30.0, 0.0, 0.0, 8.0])
    t = rollout_taichi(theta, z0, 0.0, goal, obs, c)
    n = rollout_numpy(theta, z0, 0.0, goal, obs, vp=VP, **c.twin_kwargs())
    assert np.array_equal(t.status, n.status) and np.array_equal(t.steps, n.steps)
    assert (n.status == COLLIDED).sum() > 10


# ------------------------------------------------------------------ closed loop and verifier
def narrow_gates() -> ns.Scenario:
    """A straight drive at 5 m/s past two cones 0.25 m off each side of the chassis' straight
    path: without a margin the straight line passes them at 0.25 m, with 0.3 m it must swerve."""
    pts = np.array([[10.0, 1.25, 0.0, 0.0], [20.0, -1.25, 0.0, 0.0]])
    return ns.Scenario("narrow-gates", ns.Mission([0.0, 0.0, 0.0, 5.0], [[32.0, 0.0, 0.0, 5.0]]),
                       obstacle_points=pts, time_limit_s=20.0)


def test_closed_loop_keeps_the_margin_by_the_verifier(cfg):
    sc = narrow_gates()
    res = ns.simulate(sc, cfg.with_(n=512), seed=0)
    assert res.success, res.reason
    success, clear, problems = verify.verify_steps(sc, res.steps, claimed_success=res.success)
    assert success and not problems, problems
    assert clear >= MARGIN - verify.MARGIN_TOL_M, clear
    assert verify.kept_margin(clear, MARGIN)
    # the straight line would not have kept it: the margin is what moved the car
    straight = pd.DataFrame(dict(t=[0.0], x=[10.0], y=[0.0], phi=[0.0], v=[5.0], a0=[np.nan],
                                 a1=[np.nan]))
    assert verify.verify_steps(sc, straight)[1] == pytest.approx(0.25)


def test_verifier_reports_the_margin_apart_from_collisions(tmp_path):
    """A committed run re-read with a margin in its run.json: the same verdict (no collision,
    ok), the margin not kept where the clearance is below it; runs without the field: 0."""
    src = REPO / "data" / "exp5-3wp"
    d = tmp_path / "exp5-3wp"
    (d / "seeds").mkdir(parents=True)
    for f in ("seed_0.json", "seed_0.csv"):
        shutil.copy(src / "seeds" / f, d / "seeds" / f)
    meta = json.loads((src / "run.json").read_text())
    (d / "run.json").write_text(json.dumps(meta))
    [v0] = verify.verify_dir(d)
    assert v0.margin_m == 0.0 and v0.margin_kept and v0.ok
    meta["settings"]["config"]["safety_margin_m"] = v0.min_clearance_m + 0.01
    (d / "run.json").write_text(json.dumps(meta))
    [v1] = verify.verify_dir(d)
    assert v1.ok and not v1.problems and v1.min_clearance_m == v0.min_clearance_m
    assert not v1.margin_kept and "NOT kept" in v1.line()
    row = verify.verdict_row(v1)
    assert row["margin_kept"] is False and row["margin_m"] == pytest.approx(v1.margin_m)
    assert verify.kept_margin(0.2995, 0.3) and not verify.kept_margin(0.298, 0.3)
    assert verify.kept_margin(0.0, 0.0) and verify.kept_margin(math.inf, 0.3)


def test_margin_verdict_is_refined_between_the_checks():
    """A corner that passes 1 cm from a point in the middle of a turning step, between two of
    the verifier's checks (5 cm apart): the sampled clearance is 2 cm; with a margin the
    verifier resamples near it and finds the 1 cm, so a 1.5 cm margin is not kept."""
    from nnsample.world.model import step as plant

    z0, a = np.array([0.0, 0.0, 0.0, 5.0]), np.array([1.0, VP.a_idle])
    z1 = plant(z0, a, VP, 0.1)

    def corner(f):  # the front-right corner at the interpolated pose, as the verifier moves it
        x, y, phi = (1 - f) * z0[:3] + f * z1[:3]
        c, s = math.cos(phi), math.sin(phi)
        return np.array([x + 1.8 * c + 1.0 * s, y + 1.8 * s - 1.0 * c])

    u = corner(0.5 + 1e-4) - corner(0.5 - 1e-4)
    p = corner(0.5) + 0.01 * np.array([u[1], -u[0]]) / np.hypot(*u)
    sc = ns.Scenario("corner", ns.Mission(z0, [[20.0, 0.0, 0.0, 0.0]]),
                     obstacle_points=[[p[0], p[1], 0.0, 0.0]])
    df = pd.DataFrame(dict(t=[0.0, 0.1], x=[z0[0], z1[0]], y=[z0[1], z1[1]], phi=[z0[2], z1[2]],
                           v=[z0[3], z1[3]], a0=[a[0], np.nan], a1=[a[1], np.nan]))
    sampled = verify.verify_steps(sc, df)[1]
    refined = verify.verify_steps(sc, df, margin_m=0.015)[1]
    assert sampled > 0.018 and refined == pytest.approx(0.01, abs=verify.MARGIN_TOL_M / 2)
    assert verify.kept_margin(sampled, 0.015) and not verify.kept_margin(refined, 0.015)


# ------------------------------------------------------------------ issue 31's U-turn
def uturn_7m() -> ns.Scenario:
    """Issue 31's U-turn: a road 7 m wide (y in [-3.5, 3.5]) between walls of static points
    every 1 m (x in [-20, 30]); from rest in the right lane heading +x to rest in the left lane
    heading -x, 60 s.  With today's default (n = 20480, seed 0) the run ends unsolved at the
    time limit (601 records), its plans FREE at every step, passing wall point (0, 3.5) at
    7.05e-7 m (step 448)."""
    xs = np.arange(-20.0, 30.0 + 1e-9, 1.0)
    pts = [[x, y, 0.0, 0.0] for y in (-3.5, 3.5) for x in xs]
    return ns.Scenario("uturn-7m", ns.Mission([0.0, -1.75, 0.0, 0.0], [[0.0, 1.75, math.pi, 0.0]]),
                       obstacle_points=np.array(pts), time_limit_s=60.0)


#: the run's closest record (step 448 of today's default at n = 20480, seed 0), float64 as stored
UTURN_CLOSEST = np.array([0.0006605900591527313, 1.6966952236642971, 1.5106174908516894,
                          -0.00044426162360153894])


def test_uturn_closest_pose_is_a_near_miss_not_a_contact(ti_cpu):
    """The U-turn's clearance of 0.000 m is a near-miss: the front bumper stops 0.7 micrometres
    short of wall point (0, 3.5) (shapely, float64), no point is inside the chassis, and the
    planner's checks (the kernel's float32 start-pose check, the twin's) agree; a margin of
    1 mm would have counted it as a collision."""
    import shapely
    from shapely.geometry import Polygon

    from nnsample.world.model import chassis_world

    sc = uturn_7m()
    pts = sc.obstacle_points
    poly = Polygon(chassis_world(UTURN_CLOSEST, VP))
    d = shapely.distance(poly, shapely.points(pts[:, :2]))
    assert 5e-7 < d.min() < 1e-6 and np.argmin(d) == list(map(tuple, pts[:, :2])).index((0.0, 3.5))
    assert not shapely.contains_properly(poly, shapely.points(pts[:, :2])).any()
    c = ns.PlannerConfig(n=8)
    theta = np.zeros((8, 18))
    t = rollout_taichi(theta, UTURN_CLOSEST, 1.0, sc.mission.waypoints[0], pts, c)
    n = rollout_numpy(theta, UTURN_CLOSEST, 1.0, sc.mission.waypoints[0], pts, vp=VP,
                      **c.twin_kwargs())
    for r in (t, n):  # the start pose is free by both (a contact would mark every candidate)
        assert not np.all((r.status == COLLIDED) & (r.steps == 0))
    hp, _ = checked_chassis(VP.chassis, 1e-3)
    assert collides(UTURN_CLOSEST[:3], pts[:, :2], hp).any()
