"""Every Taichi kernel against its NumPy twin (float32 tolerance)."""

import math

import numpy as np
import pytest
import taichi as ti
from hypothesis import given
from hypothesis import strategies as st

import nnsample as ns
from nnsample.nn import fastmath, network, rng
from nnsample.nn.rollout import COLLIDED, FREE, PRUNED, REACHED, rollout_numpy
from nnsample.nn.tshc import TSHC, rollout_taichi
from nnsample.world.features import deviations
from nnsample.world.model import VehicleParams, rate_limit_steering, step

VP = VehicleParams()


@pytest.fixture(scope="module")
def cfg(ti_cpu):
    return ns.PlannerConfig(n=64, lanes=8)


def _numpy(theta, z0, a0, goal, obs, cfg, **kw):
    return rollout_numpy(theta, z0, a0, goal, obs, vp=VP, **{**cfg.twin_kwargs(), **kw})


def test_fastmath_against_numpy(ti_cpu):
    x = np.linspace(-40, 40, 4001).astype(np.float32)
    out = {k: np.zeros_like(x) for k in ("tanh", "sin", "cos", "tan", "wrap", "log")}
    xl = np.linspace(1e-7, 1, 4001).astype(np.float32)

    @ti.kernel
    def k(x: ti.types.ndarray(), xl: ti.types.ndarray(), t: ti.types.ndarray(),
          s: ti.types.ndarray(), c: ti.types.ndarray(), tn: ti.types.ndarray(),
          w: ti.types.ndarray(), lg: ti.types.ndarray()):
        for i in x:
            t[i] = fastmath.tanh_fast(x[i])
            s[i], c[i] = fastmath.sincos_fast(x[i])
            tn[i] = fastmath.tan_small(x[i] * 0.0174)
            w[i] = fastmath.wrap_pi(x[i])
            lg[i] = fastmath.log_fast(xl[i])

    k(x, xl, out["tanh"], out["sin"], out["cos"], out["tan"], out["wrap"], out["log"])
    xd = x.astype(np.float64)
    assert np.max(np.abs(out["tanh"] - np.tanh(xd))) < 1e-6
    small = np.abs(xd) < 8  # headings of a few turns: float32 argument reduction error grows with |x|
    for f, g in (("sin", np.sin), ("cos", np.cos)):
        err = np.abs(out[f] - g(xd))
        assert err[small].max() < 2e-6 and err.max() < 2e-5, (f, err[small].max(), err.max())
    assert np.max(np.abs(out["tan"] - np.tan(xd * 0.0174))) < 2e-6
    w = out["wrap"]
    assert np.all(w > -math.pi - 1e-5) and np.all(w <= math.pi + 1e-5)
    assert np.max(np.abs(np.cos(w) - np.cos(xd))) < 1e-5
    assert np.max(np.abs(out["log"] - np.log(xl.astype(np.float64)))) < 1e-6


def test_sincos_pi_branch_free_polynomials(ti_cpu):
    """The Box-Muller angle's sin/cos on [-pi, pi] (and their NumPy mirror)."""
    x = np.linspace(-math.pi, math.pi, 20001).astype(np.float32)
    s, c = np.zeros_like(x), np.zeros_like(x)

    @ti.kernel
    def k(x: ti.types.ndarray(), s: ti.types.ndarray(), c: ti.types.ndarray()):
        for i in x:
            s[i], c[i] = fastmath.sincos_pi(x[i])

    k(x, s, c)
    xd = x.astype(np.float64)
    assert np.abs(s - np.sin(xd)).max() < 1e-6 and np.abs(c - np.cos(xd)).max() < 1e-6
    sn, cn = fastmath.sincos_pi_np(xd)
    assert np.abs(sn - np.sin(xd)).max() < 1e-6 and np.abs(cn - np.cos(xd)).max() < 1e-6


def test_lane_forms_with_seeds_are_the_scalar_forms_bit_for_bit(ti_cpu):
    """``log_lanes``, ``sincos_pi_lanes`` and ``exp_lanes`` (the draws' math, with vectoriser
    seeds) give every lane the bits of the scalar form, and call the seed hook where stated."""
    r = np.random.default_rng(3)
    m, L = 512, 8
    u = r.uniform(2.0**-24, 1.0, (m, L)).astype(np.float32)
    a = r.uniform(-math.pi, math.pi, (m, L)).astype(np.float32)
    e = r.uniform(-12.0, 12.0, (m, L)).astype(np.float32)
    got, ref = np.zeros((m, L, 4), np.float32), np.zeros((m, L, 4), np.float32)
    calls = np.zeros(1, np.int32)

    @ti.func
    def count(sink: ti.template(), v):
        ti.atomic_add(sink[0], 1)

    @ti.kernel
    def k(u: ti.types.ndarray(), a: ti.types.ndarray(), e: ti.types.ndarray(),
          got: ti.types.ndarray(), ref: ti.types.ndarray(), calls: ti.types.ndarray()):
        for i in range(m):
            lg = fastmath.log_lanes(ti.Vector([u[i, l] for l in ti.static(range(L))]), count, calls)
            s, c = fastmath.sincos_pi_lanes(ti.Vector([a[i, l] for l in ti.static(range(L))]),
                                            count, calls)
            ex = fastmath.exp_lanes(ti.Vector([e[i, l] for l in ti.static(range(L))]), count, calls)
            for l in ti.static(range(L)):
                got[i, l, 0], got[i, l, 1], got[i, l, 2], got[i, l, 3] = lg[l], s[l], c[l], ex[l]
                ref[i, l, 0] = fastmath.log_fast(u[i, l])
                ref[i, l, 1], ref[i, l, 2] = fastmath.sincos_pi(a[i, l])
                ref[i, l, 3] = fastmath.exp_fast(e[i, l])

    k(u, a, e, got, ref, calls)
    assert np.array_equal(got.view(np.uint32), ref.view(np.uint32))
    assert np.all(np.isfinite(got))
    # a seed every SEED_EVERY Horner steps: log's 8, sin's 6, cos's 7 and exp's 5 (by index)
    every = fastmath.SEED_EVERY
    per_row = sum(i % every == 0 for i in (*range(1, 9), *range(5, -1, -1), *range(6, -1, -1),
                                           *range(1, 6)))
    assert per_row > 0 and calls[0] == m * per_row


def test_exp_fast_is_expf_to_float32(ti_cpu):
    """The call-free exp of the sigma draws (and its NumPy mirror), over the range it serves
    (log-uniform sigma in [1e-4, 1e4]) and beyond."""
    x = np.linspace(-20.0, 20.0, 40001).astype(np.float32)
    out = np.zeros_like(x)

    @ti.kernel
    def k(x: ti.types.ndarray(), out: ti.types.ndarray()):
        for i in x:
            out[i] = fastmath.exp_fast(x[i])

    k(x, out)
    ref = np.exp(x.astype(np.float64))
    assert np.max(np.abs(out - ref) / ref) < 3e-7  # about 2 float32 ulps
    assert np.max(np.abs(fastmath.exp_fast_np(x) - ref) / ref) < 1e-7


@given(st.integers(0, 2**32 - 1), st.integers(0, 10**6), st.integers(0, 100), st.integers(0, 9))
def test_step_key_scalar_path_equals_the_array_mix(seed, step, restart, iteration):
    h = rng.C6
    for w in (seed, step, restart, iteration):
        h = rng.mix(h, w)
    assert rng.step_key(seed, step, restart, iteration) == int(rng.fmix(h))


def test_candidates_same_as_numpy(ti_cpu):
    cfg = ns.PlannerConfig(n=300)
    e = TSHC(cfg).engine
    theta = np.linspace(-1, 1, cfg.n_params).astype(np.float32)
    e.theta_inc.from_numpy(theta)
    key = rng.step_key(7, 3, 2, 0)
    prm = e.params(np.zeros(4), 0.0, np.ones(4))
    e.generate(prm, key, cfg.n)
    got = e.cand.to_numpy()[:, :cfg.n].T
    ref = rng.candidates(key, theta, cfg.n, cfg.sigma_min, cfg.sigma_max)
    assert np.array_equal(got[0], theta)
    assert np.allclose(got, ref, rtol=1e-5, atol=1e-5)
    # the draws look like N(0, sigma^2): standardised residuals ~ N(0, 1)
    sig = rng.sigma(key, np.arange(cfg.n, dtype=np.uint64), cfg.n_params, cfg.sigma_min, cfg.sigma_max)
    z = (ref[1:] - theta) / sig[1:, None]
    assert abs(z.mean()) < 0.05 and abs(z.std() - 1) < 0.05
    assert np.all((sig >= cfg.sigma_min) & (sig <= cfg.sigma_max))


def _moving_obstacles(r, m=20):
    return np.column_stack([r.uniform(-15, 15, m), r.uniform(-15, 15, m), r.uniform(-3, 3, m),
                            r.uniform(0, 3, m)])


@pytest.mark.parametrize("with_obstacles", [False, True])
@pytest.mark.parametrize("bound", [None, 40])
@pytest.mark.parametrize("kappa,horizon,frame,output", [(0.0, 200, "predicted", "tanh"),
                                                        (1.0, 100, "predicted", "tanh"),
                                                        (0.0, 200, "start", "tanh"),
                                                        (0.0, 120, "predicted", "clip")])
def test_rollout_statuses_match_numpy(cfg, with_obstacles, bound, kappa, horizon, frame, output):
    # random networks' float32 and float64 rollouts part after ~150 steps; the virtual velocity
    # constraint is a threshold on the state, so it is compared over the steps where they agree
    cfg = cfg.with_(v_virtual=kappa, horizon=horizon, feature_frame=frame, output=output)
    r = np.random.default_rng(1 + with_obstacles)
    theta = r.normal(size=(cfg.n, 18)) * 0.7
    obs = _moving_obstacles(r) if with_obstacles else np.zeros((0, 4))
    z0, goal = np.array([0.5, -0.3, 0.2, 2.0]), np.array([5.0, 3.0, 1.0, 0.0])
    t = rollout_taichi(theta, z0, 0.1, goal, obs, cfg, bound=bound)
    n = _numpy(theta, z0, 0.1, goal, obs, cfg, bound=bound)
    assert np.array_equal(t.status, n.status)
    assert np.array_equal(t.steps, n.steps)
    stepv = np.isin(t.status, [REACHED, COLLIDED])
    assert np.array_equal(t.value[stepv], n.value[stepv])
    free = t.status == FREE
    assert np.allclose(t.value[free], n.value[free], rtol=1e-4, atol=1e-6)
    assert t.work == n.steps.sum()
    if bound is not None:
        assert np.all(t.status != FREE) and np.all(t.steps <= bound)
        assert (t.status == PRUNED).any()
    if kappa > 0 and not with_obstacles:  # only the virtual constraint can discard here
        assert (t.status == COLLIDED).any()


def test_whole_rollouts_h200_with_moving_obstacles(cfg):
    """Whole trajectories over H = 200, compared step by step with the NumPy model."""
    r = np.random.default_rng(5)
    theta = r.normal(size=(cfg.n, 18)) * 0.3
    obs = _moving_obstacles(r)
    obs[:, :2] += np.where(np.abs(obs[:, :2]) < 4, 8.0, 0.0)
    z0, goal = np.array([0.0, 0.0, 0.3, 1.0]), np.array([20.0, 5.0, 0.0, 3.0])
    t = rollout_taichi(theta, z0, 0.0, goal, obs, cfg, record=True)
    n = _numpy(theta, z0, 0.0, goal, obs, cfg, record=True)
    assert np.array_equal(t.status, n.status) and np.array_equal(t.steps, n.steps)
    assert np.array_equal(np.isnan(t.traj), np.isnan(n.traj))
    long = t.steps == cfg.horizon
    assert long.sum() > 5  # some rollouts run the whole horizon
    # shadowing: every recorded step of the kernel is the NumPy twin's step from the same state
    for i in np.nonzero(t.steps > 0)[0]:
        k = t.steps[i]
        zs, a = t.traj[i, : k + 1], t.ctrl[i, :k]
        s = np.concatenate([deviations(zs[:-1], goal) * [1 / 30, 1 / 3.5, 1 / (2 * math.pi), 3.6 / 120],
                            np.r_[0.0, a[:-1, 0]][:, None]], 1)
        o = network.forward(s, theta[i], cfg.layers)
        a0 = rate_limit_steering(o[:, 0], np.r_[0.0, a[:-1, 0]], 0.05)
        assert np.allclose(a[:, 0], a0, atol=2e-5) and np.allclose(a[:, 1], o[:, 1], atol=2e-5)
        nxt = step(zs[:-1], a, VP, cfg.ts)
        assert np.allclose(zs[1:], nxt, rtol=1e-5, atol=1e-4)
    # and the free-running trajectories agree to float32 accuracy over the first 50 steps
    d = np.abs(t.traj[:, :51] - n.traj[:, :51])
    assert np.nanmax(d) < 1e-3


@given(st.integers(0, 2**31), st.floats(0.05, 1.5))
def test_best_key_is_numpy_argmin(ti_cpu, seed, scale):
    cfg = ns.PlannerConfig(n=40, lanes=8, horizon=60)
    r = np.random.default_rng(seed)
    theta = r.normal(size=(cfg.n, 18)) * scale
    z0 = np.array([0.0, 0.0, 0.0, 1.0])
    goal = np.array([r.uniform(1, 6), r.uniform(-1, 1), 0.0, 1.0])
    t = rollout_taichi(theta, z0, 0.0, goal, np.zeros((0, 4)), cfg)
    assert t.best == int(t.key.min())


@pytest.mark.parametrize("lanes", [1, 4, 5])
def test_lanes_do_not_change_results(lanes):
    """1, 4 and 5 lanes against 8 (5: a lane count that does not divide n); 16 lanes take
    about 10 minutes to compile on the 2-core CI machine, so they are not part of the suite."""
    base = ns.PlannerConfig(n=50, lanes=8)
    r = np.random.default_rng(9)
    theta = r.normal(size=(50, 18)) * 0.6
    obs = _moving_obstacles(r)
    args = (np.array([0.0, 0.0, 0.0, 2.0]), 0.0, np.array([6.0, 2.0, 0.5, 0.0]), obs)
    a = rollout_taichi(theta, *args, base)
    b = rollout_taichi(theta, *args, base.with_(lanes=lanes))
    assert np.array_equal(a.status, b.status) and np.array_equal(a.steps, b.steps)
    assert np.allclose(a.value, b.value, rtol=1e-6)


@pytest.mark.parametrize("layers", [(5, 10, 2), (5, 10, 10, 2)])
def test_larger_networks_match_numpy(ti_cpu, layers):
    cfg = ns.PlannerConfig(n=24, layers=layers, horizon=80)
    r = np.random.default_rng(2)
    theta = r.normal(size=(24, cfg.n_params)) * 0.4
    z0, goal = np.array([0.0, 0.0, 0.0, 3.0]), np.array([10.0, 1.0, 0.0, 3.0])
    t = rollout_taichi(theta, z0, 0.0, goal, np.zeros((0, 4)), cfg, record=True)
    n = _numpy(theta, z0, 0.0, goal, np.zeros((0, 4)), cfg, record=True)
    assert np.array_equal(t.status, n.status)
    assert np.nanmax(np.abs(t.traj - n.traj)[:, :40]) < 1e-3


def test_start_pose_in_collision_marks_everything(cfg):
    theta = np.zeros((8, 18))
    obs = np.array([[0.5, 0.0, 0.0, 0.0]])
    t = rollout_taichi(theta, np.zeros(4), 0.0, np.array([5.0, 0, 0, 0]), obs, cfg)
    assert np.all(t.status == COLLIDED) and np.all(t.steps == 0)


@pytest.mark.parametrize("collision", ["swept", "samples"])
def test_fast_obstacles_swept_and_samples_match_numpy(cfg, collision):
    """Points crossing at 20-30 m/s (2-3 m per step, more than the chassis is wide): the swept
    check finds contacts between the samples that eq. (3) at the samples misses; the kernel and
    the twin agree in both modes."""
    c = cfg.with_(collision=collision, n=128, horizon=60)
    r = np.random.default_rng(14)
    theta = r.normal(size=(c.n, 18)) * 0.5
    m = 12  # crossing the road at 20-30 m/s (2-3 m per step; the chassis is 2 m wide)
    obs = np.column_stack([r.uniform(3, 30, m), r.uniform(-30, -5, m), np.full(m, math.pi / 2),
                           r.uniform(20, 30, m)])
    z0, goal = np.array([0.0, 0.0, 0.0, 8.0]), np.array([30.0, 0.0, 0.0, 8.0])
    t = rollout_taichi(theta, z0, 0.0, goal, obs, c)
    n = _numpy(theta, z0, 0.0, goal, obs, c, collision=collision)
    assert np.array_equal(t.status, n.status) and np.array_equal(t.steps, n.steps)
    if collision == "swept":
        d = _numpy(theta, z0, 0.0, goal, obs, c, collision="samples")
        hit_s, hit_d = n.status == COLLIDED, d.status == COLLIDED
        assert np.all(hit_s | ~hit_d | (n.value <= d.value))  # never later than at the samples
        assert (hit_s & ~hit_d).sum() > 10


def test_length_tie_ranks_equal_arrivals_by_path_length(ti_cpu):
    """reach_tie="length": the kernel's path lengths are the twin's (float32), and of the
    arrivals in the earliest bin the winner has the shortest path (index only breaks its ties)."""
    c = ns.PlannerConfig(n=512, lanes=8, horizon=60, reach_rank="binned", reach_bin=30,
                         reach_tie="length")
    r = np.random.default_rng(4)
    theta = r.normal(size=(c.n, 18)) * 0.8
    z0, goal = np.array([0.0, 0.0, 0.0, 2.0]), np.array([4.0, 0.3, 0.0, 2.0])
    t = rollout_taichi(theta, z0, 0.0, goal, np.zeros((0, 4)), c)
    n = _numpy(theta, z0, 0.0, goal, np.zeros((0, 4)), c)
    assert np.array_equal(t.status, n.status) and np.array_equal(t.steps, n.steps)
    reached = np.nonzero(t.status == REACHED)[0]
    assert len(reached) >= 5
    assert np.allclose(t.length[reached], n.length[reached], rtol=1e-5)
    assert t.best == int(t.key.min())
    win = t.best & ((1 << 24) - 1)
    first_bin = reached[t.value[reached] // 30 == (t.value[reached] // 30).min()]
    assert len(first_bin) >= 2 and win in first_bin
    assert t.length[win] == t.length[first_bin].min()
    plain = rollout_taichi(theta, z0, 0.0, goal, np.zeros((0, 4)), c.with_(reach_tie="index"))
    assert plain.best & ((1 << 24) - 1) == first_bin.min()  # index ties: the lowest index
    assert t.length[win] < t.length[first_bin.min()]  # so this case tells the two apart
