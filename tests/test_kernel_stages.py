"""The rollout kernel's ``@ti.func`` stages (:func:`nnsample.nn.kernels.make_stages`), each against
the NumPy twin's step of the same name (float32 tolerance; decisions compared where the twin's
own decision does not flip within a small margin of its threshold).

One small harness kernel per group of stages, compiled once per module (the stages are the very
functions the rollout kernel inlines); hypothesis draws the seeds of the random inputs.
"""

import math

import numpy as np
import pytest
import taichi as ti
from hypothesis import given, settings
from hypothesis import strategies as st

import nnsample as ns
from nnsample.nn import network
from nnsample.nn import stages as ST
from nnsample.nn.engine import kernel_params
from nnsample.nn.fastmath import sincos_fast
from nnsample.nn.rollout import (
    COLLIDED,
    FREE,
    PRUNED,
    REACHED,
    cannot_reach,
    cannot_win,
    features,
    incumbent_length,
    pack_key,
    path_length,
    speed_bounds,
    speed_sum_bound,
    update_status,
    virtual_velocity,
)
from nnsample.world.collision import checked_chassis, collides, collides_swept, swept_margin
from nnsample.world.features import deviations, goal_distance, within_tolerance
from nnsample.world.model import VehicleParams, rate_limit_steering, step

VP = VehicleParams()
N_EX = 25  # hypothesis examples per test: compile time dominates, not the examples


def nd(ndim, dtype=ti.f32):
    return ti.types.ndarray(dtype=dtype, ndim=ndim)


class Harness:
    """Harness kernels calling the stages of one variant on lanes read from arrays: row
    ``g L + l`` of every input is lane ``l`` of group ``g``."""

    def __init__(self, layers=(5, 2, 2), lanes=8, margin=0.0, swept=True):
        hp, radius = checked_chassis(VP.chassis, margin)
        S = ST.make_stages(layers, lanes, hp, swept)
        L = lanes
        self.S, self.L, self.hp, self.radius, self.layers = S, L, hp, radius, layers

        @ti.func
        def col(a: ti.template(), g, j: ti.template()):
            return ti.Vector([a[g * L + l, j] for l in ti.static(range(L))])

        @ti.func
        def vec(a: ti.template(), g):
            return ti.Vector([a[g * L + l] for l in ti.static(range(L))])

        @ti.func
        def put(a: ti.template(), g, j: ti.template(), val):
            for l in ti.static(range(L)):
                a[g * L + l, j] = val[l]

        @ti.kernel
        def forward(cand: nd(2), feat: nd(2), clipo: ti.i32, out: nd(2)):
            for g in range(feat.shape[0] // L):
                idx = ti.Vector([g * L + l for l in ti.static(range(L))])
                wts = S.load_w(cand, idx)
                o0, o1 = S.forward(cand, wts, idx, col(feat, g, 0), col(feat, g, 1), col(feat, g, 2),
                                   col(feat, g, 3), col(feat, g, 4), clipo)
                put(out, g, 0, o0)
                put(out, g, 1, o1)

        @ti.kernel
        def motion(prm: nd(1), aux: nd(1), z: nd(2), o: nd(2), ap: nd(1), out: nd(2)):
            for g in range(z.shape[0] // L):
                k = S.group(prm, aux, 0, 1, 1, ti.i64((1 << 63) - 1))
                x, y, ph, v = col(z, g, 0), col(z, g, 1), col(z, g, 2), col(z, g, 3)
                a0 = S.rate_limit_steering(col(o, g, 0), vec(ap, g), k.rate)
                s, c = sincos_fast(ph)
                x1, y1, ph1, v1, dps, dl = S.step(k, x, y, ph, v, c, s, a0, col(o, g, 1))
                for j, val in ti.static(enumerate((a0, x1, y1, ph1, v1, dps, dl))):
                    put(out, g, j, val)

        @ti.kernel
        def goal(prm: nd(1), aux: nd(1), z: nd(2), dev: nd(2), m: ti.f32, out: nd(2)):
            for g in range(z.shape[0] // L):
                k = S.group(prm, aux, 0, 1, 1, ti.i64((1 << 63) - 1))
                x, y, ph, v = col(z, g, 0), col(z, g, 1), col(z, g, 2), col(z, g, 3)
                s, c = sincos_fast(ph)
                ph0 = ti.Vector([prm[ST.P_Z0 + 2] for _ in ti.static(range(L))])
                s0, c0 = sincos_fast(ph0)
                dxg = k.xg - x
                dyg = k.yg - y
                xi, eta, dph, dv = S.deviations(k, dxg, dyg, ph, v, c, s, c0, s0)
                # the later stages on the twin's deviations (float32), each stage on its own
                d0, d1, d2, d3 = col(dev, g, 0), col(dev, g, 1), col(dev, g, 2), col(dev, g, 3)
                f0, f1, f2, f3 = S.features(k, d0, d1, d2, d3)
                reach = S.within_tolerance(k, d0, d1, d2, d3)
                dist = S.goal_distance(f0, f1, f2, f3)
                vv = S.virtual_velocity(k, dxg, dyg, d3)
                vb = S.speed_bounds(k, v)
                dead = S.cannot_reach(k, m, dxg, dyg, d2, d3, v)
                for j, val in ti.static(enumerate((xi, eta, dph, dv, f0, f1, f2, f3, dist))):
                    put(out, g, j, val)
                for j, val in ti.static(enumerate((reach, vv, vb, dead))):
                    put(out, g, 9 + j, ti.cast(val, ti.f32))

        @ti.kernel
        def points(pose0: nd(2), pose1: nd(2), pts0: nd(2), pts1: nd(2), dmv: ti.f32, rc: ti.f32,
                   out: nd(2, ti.i32)):
            for g in range(pose0.shape[0] // L):
                xp, yp, php = col(pose0, g, 0), col(pose0, g, 1), col(pose0, g, 2)
                x, y, ph = col(pose1, g, 0), col(pose1, g, 1), col(pose1, g, 2)
                sp, cp = sincos_fast(php)
                s, c = sincos_fast(ph)
                dsp = ti.abs(x - xp) + ti.abs(y - yp) + dmv
                mg = S.swept_margin(ph - php, dsp, rc)
                active = ti.Vector([1 for _ in ti.static(range(L))])
                for j in range(pts0.shape[0]):
                    inside, lx, ly = S.point_hits(c, s, x, y, pts1[j, 0], pts1[j, 1])
                    chord = S.swept_hits(cp, sp, xp, yp, pts0[j, 0], pts0[j, 1], lx, ly, mg,
                                         (1 - inside) & active)
                    for l in ti.static(range(L)):
                        out[g * L + l, j] = inside[l] + 2 * (inside[l] | chord[l])

        @ti.kernel
        def margin_k(dphi: nd(1), disp: nd(1), rc: ti.f32, out: nd(1)):
            for i in range(dphi.shape[0]):
                out[i] = S.swept_margin(dphi[i], disp[i], rc)

        @ti.kernel
        def status(h: ti.i32, ints: nd(2, ti.i32), flts: nd(2), out_i: nd(2, ti.i32), out_f: nd(1)):
            for g in range(ints.shape[0] // L):
                active, hit, vbh, reach = (col(ints, g, 0), col(ints, g, 1), col(ints, g, 2),
                                           col(ints, g, 3))
                st_, nstep = col(ints, g, 4), col(ints, g, 5)
                dist, val = col(flts, g, 0), col(flts, g, 1)
                st_, val, nstep, active = S.update_status(h, active, hit, vbh, reach, dist, st_, val,
                                                          nstep)
                put(out_i, g, 0, st_)
                put(out_i, g, 1, nstep)
                put(out_i, g, 2, active)
                for l in ti.static(range(L)):
                    out_f[g * L + l] = val[l]

        @ti.kernel
        def keys(prm: nd(1), aux: nd(1), st_: nd(1, ti.i32), val: nd(1), plen: nd(1),
                 idx: nd(1, ti.i32), out: nd(1, ti.i64)):
            for i in range(st_.shape[0]):
                k = S.group(prm, aux, 0, 1, 1, ti.i64((1 << 63) - 1))
                out[i] = S.pack_key(k, st_[i], val[i], plen[i], idx[i])

        @ti.kernel
        def incumbent(keys_: nd(1, ti.i64), lscale: ti.f32, rank: ti.f32, bounded: ti.i32,
                      out: nd(2, ti.i32)):
            for i in range(keys_.shape[0]):
                on, bq, lqinc = S.incumbent(keys_[i], lscale, rank, bounded)
                out[i, 0] = ti.cast(on, ti.i32)
                out[i, 1] = bq
                out[i, 2] = ti.cast(lqinc, ti.i32)

        @ti.kernel
        def win(prm: nd(1), aux: nd(1), z: nd(2), dev: nd(2), plen: nd(1), act: nd(1, ti.i32),
                h: ti.i32, init_key: ti.i64, out: nd(1, ti.i32), inc: nd(1)):
            for g in range(z.shape[0] // L):
                k = S.group(prm, aux, 0, 1, 2, init_key)  # bounded (bound 1 < horizon 2)
                x, y, v = col(z, g, 0), col(z, g, 1), col(z, g, 3)
                dxg = k.xg - x
                dyg = k.yg - y
                dead = S.cannot_win(k, h, vec(plen, g), x, y, dxg, dyg, col(dev, g, 2),
                                    col(dev, g, 3), v, vec(act, g))
                for l in ti.static(range(L)):
                    out[g * L + l] = dead[l]
                if g == 0:
                    inc[0] = ti.cast(k.lpr, ti.f32)
                    inc[1] = ti.cast(k.bq, ti.f32)
                    inc[2] = k.lqinc

        self.forward, self.motion, self.goal, self.points = forward, motion, goal, points
        self.margin, self.status, self.keys = margin_k, status, keys
        self.incumbent, self.win = incumbent, win


@pytest.fixture(scope="module")
def h8(ti_cpu):
    return Harness()


@pytest.fixture(scope="module")
def h_big(ti_cpu):
    return Harness(layers=(5, 10, 2), lanes=2)


@pytest.fixture(scope="module")
def h_margin(ti_cpu):
    return Harness(margin=0.3)


def _f32(a):
    return np.ascontiguousarray(np.asarray(a, dtype=np.float32))


def _prm(cfg, z0, a0, goal):
    return kernel_params(cfg, VP, np.asarray(z0, float), float(a0), np.asarray(goal, float))


def _states(r, n):
    return _f32(np.column_stack([r.uniform(-20, 20, n), r.uniform(-20, 20, n),
                                 r.uniform(-7, 7, n), r.uniform(-3, 12, n)]))


def _wrap(d):
    return d - 2 * np.pi * np.ceil((d - np.pi) / (2 * np.pi))


def _forward(h, seed, output):
    r = np.random.default_rng(seed)
    n = 8 * h.L
    P = network.n_params(h.layers)
    theta = _f32(r.normal(size=(n, P)) * r.uniform(0.05, 1.5))
    s = _f32(np.column_stack([r.uniform(-1.5, 1.5, (n, 4)), r.uniform(-1, 1, n)]))
    out = np.zeros((n, 2), np.float32)
    h.forward(_f32(theta.T), s, int(output == "clip"), out)
    ref = network.forward(s.astype(float), theta.astype(float), h.layers, output)
    assert np.allclose(out, ref, rtol=0, atol=5e-5), np.abs(out - ref).max()
    if output == "clip":
        assert np.all(np.abs(out) <= 1.0)


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["tanh", "clip"]))
def test_forward_nn522(h8, seed, output):
    _forward(h8, seed, output)


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["tanh", "clip"]))
def test_forward_larger_network(h_big, seed, output):
    _forward(h_big, seed, output)


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1))
def test_rate_limit_and_step(h8, seed):
    r = np.random.default_rng(seed)
    n = 64
    cfg = ns.PlannerConfig()
    z = _states(r, n)
    o = _f32(r.uniform(-1, 1, (n, 2)))
    ap = _f32(r.uniform(-1, 1, n))
    out = np.zeros((n, 7), np.float32)
    h8.motion(_prm(cfg, z[0], 0.0, z[1]), np.zeros(2, np.float32), z, o, ap, out)
    a0 = rate_limit_steering(o[:, 0].astype(float), ap.astype(float), VP.rate_limit(cfg.ts))
    assert np.allclose(out[:, 0], a0, rtol=0, atol=1e-7)
    a = np.column_stack([out[:, 0], o[:, 1]]).astype(float)
    z1 = step(z.astype(float), a, VP, cfg.ts)
    assert np.allclose(out[:, 1:5], z1, rtol=1e-5, atol=2e-5), np.abs(out[:, 1:5] - z1).max()
    assert np.allclose(out[:, 5], z1[:, 2] - z[:, 2], rtol=1e-5, atol=1e-6)  # the heading change
    assert np.allclose(out[:, 6], path_length(z.astype(float), z1), rtol=1e-5, atol=1e-6)


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["predicted", "start"]),
       st.sampled_from([0.0, 1.0, 2.0]))
def test_deviations_tolerance_distance_and_discards(h8, seed, frame, kappa):
    r = np.random.default_rng(seed)
    n = 64
    z0, goal = _states(r, 2)
    cfg = ns.PlannerConfig(feature_frame=frame, v_virtual=kappa, v_bounds=(-1.0, 8.0))
    prm = _prm(cfg, z0, 0.0, goal)
    goal32, z032 = prm[ST.P_GOAL:ST.P_GOAL + 4].astype(float), prm[ST.P_Z0:ST.P_Z0 + 4].astype(float)
    z = _states(r, n)
    z[: n // 2, :2] = goal32[:2] + r.uniform(-0.8, 0.8, (n // 2, 2))  # near the goal: some reach
    z[: n // 2, 2] = goal32[2] + r.uniform(-0.3, 0.3, n // 2)
    z[: n // 2, 3] = goal32[3] + r.uniform(-1.5, 1.5, n // 2)
    zd = z.astype(float)
    dev_ref = deviations(zd, goal32, None if frame == "predicted" else z032[2])
    dev = _f32(dev_ref)
    m = float(r.integers(0, 60))
    out = np.zeros((n, 13), np.float32)
    h8.goal(prm, np.zeros(2, np.float32), z, dev, m, out)
    tol, norm = cfg.tolerances, cfg.normalisation
    # deviations (the heading's modulo 2 pi)
    assert np.allclose(out[:, [0, 1, 3]], dev_ref[:, [0, 1, 3]], rtol=1e-5, atol=1e-4)
    assert np.abs(_wrap(out[:, 2] - dev_ref[:, 2])).max() < 1e-5
    # features and goal_distance, on the same deviations
    scale = np.array([1 / norm.xi, 1 / norm.eta, 1 / norm.phi, 1 / norm.v])
    f_ref = features(dev.astype(float), np.zeros(n), scale)
    assert np.allclose(out[:, 4:8], f_ref[:, :4], rtol=1e-6, atol=1e-7)
    assert np.allclose(out[:, 8], goal_distance(dev.astype(float), norm), rtol=1e-5, atol=1e-7)
    # within_tolerance, where no deviation is within 1e-5 of its tolerance
    reach = within_tolerance(dev.astype(float), tol)
    tv = np.array([tol.xi, tol.eta, tol.phi, tol.v])
    sure = np.all(np.abs(np.abs(dev.astype(float)) - tv) > 1e-5, axis=1)
    assert np.array_equal(out[sure, 9] == 1, reach[sure]) and sure.sum() > n // 2
    # the virtual velocity constraint, away from its threshold
    vv = virtual_velocity(zd, goal32, dev.astype(float), tol, kappa)
    gap = np.abs(np.abs(dev[:, 3].astype(float)) - tol.v
                 - kappa * np.hypot(goal32[0] - zd[:, 0], goal32[1] - zd[:, 1]))
    sure = gap > 1e-4
    assert np.array_equal(out[sure, 10] == 1, vv[sure])
    # the speed bounds, away from them
    vb = speed_bounds(zd[:, 3], cfg.v_bounds)
    sure = np.min(np.abs(zd[:, 3, None] - np.array(cfg.v_bounds) - [1e-3, -1e-3]), axis=1) > 1e-5
    assert np.array_equal(out[sure, 11] == 1, vb[sure]) and vb.any()
    # cannot_reach, where the twin's three tests are each clear of their thresholds
    dxy2 = (goal32[0] - zd[:, 0]) ** 2 + (goal32[1] - zd[:, 1]) ** 2
    dd = dev.astype(float)
    dead = cannot_reach(dxy2, dd, zd[:, 3], m, VP, tol, cfg.ts)
    amax = max(abs(VP.uv_min), VP.uv_max)
    s = speed_sum_bound(np.abs(zd[:, 3]), np.abs(zd[:, 3] + dd[:, 3]) + tol.v, m, cfg.ts * amax)
    grow = 1.001
    cover = cfg.ts * VP.max_sec_beta * s * grow + 1e-3 + math.hypot(tol.xi, tol.eta)
    turn = cfg.ts * math.tan(VP.delta_max) / VP.wheelbase * s * grow + 1e-3 + tol.phi
    dvmax = m * cfg.ts * amax * grow + 1e-3 + tol.v
    sure = ((np.abs(np.sqrt(dxy2) - cover) > 1e-3) & (np.abs(np.abs(dd[:, 2]) - turn) > 1e-4)
            & (np.abs(np.abs(dd[:, 3]) - dvmax) > 1e-4))
    assert np.array_equal(out[sure, 12] == 1, dead[sure]) and sure.sum() > n // 2


def _points(h, seed):
    r = np.random.default_rng(seed)
    n, m = 4 * h.L, 48
    pose1 = np.column_stack([r.uniform(-10, 10, (n, 2)), r.uniform(-4, 4, n)])
    move = np.column_stack([r.uniform(-2.5, 2.5, (n, 2)), r.uniform(-0.4, 0.4, n)])
    pose0 = _f32(pose1 - move)
    pose1 = _f32(pose1)
    c = pose1[:, :2].mean(0)
    pts1 = c + r.uniform(-8, 8, (m, 2))
    pts0 = _f32(pts1 - np.where(r.uniform(size=(m, 1)) < 0.5, 0.0, r.uniform(-3, 3, (m, 2))))
    pts1 = _f32(pts1)
    dmv = np.float32(np.abs(pts1.astype(float) - pts0).sum(1).max())
    out = np.zeros((n, m), np.int32)
    h.points(pose0, pose1, pts0, pts1, float(dmv), float(h.radius), out)
    p0, p1, q0, q1 = (a.astype(float) for a in (pose0, pose1, pts0, pts1))
    inside = np.stack([collides(p1[i], q1, h.hp) for i in range(n)])
    swept = np.stack([collides_swept(p0[i], p1[i], q0, q1, h.hp, h.radius) for i in range(n)])

    def grown(d):
        g = h.hp.copy()
        g[:, 2] += d
        return g

    lo_in = np.stack([collides(p1[i], q1, grown(-1e-3)) for i in range(n)])
    hi_in = np.stack([collides(p1[i], q1, grown(1e-3)) for i in range(n)])
    lo_sw = np.stack([collides_swept(p0[i], p1[i], q0, q1, grown(-1e-3), h.radius) for i in range(n)])
    hi_sw = np.stack([collides_swept(p0[i], p1[i], q0, q1, grown(1e-3), h.radius) for i in range(n)])
    sure_in, sure_sw = lo_in == hi_in, lo_sw == hi_sw
    assert np.array_equal((out & 1 == 1)[sure_in], inside[sure_in])
    assert np.array_equal((out & 2 == 2)[sure_sw], swept[sure_sw])
    assert sure_in.mean() > 0.95 and sure_sw.mean() > 0.95
    return inside, swept


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1))
def test_point_and_swept_collision(h8, seed):
    """point_hits against collides (eq. (3) at the sample), point_hits + swept_hits against
    collides_swept (the chord between the samples)."""
    _points(h8, seed)


@settings(max_examples=10)
@given(st.integers(0, 2**32 - 1))
def test_point_and_swept_collision_with_safety_margin(h_margin, seed):
    _points(h_margin, seed)


def test_swept_finds_contacts_between_the_samples(h8):
    inside, swept = _points(h8, 3)
    assert inside.sum() >= 5 and (swept & ~inside).sum() >= 5


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1))
def test_swept_margin(h8, seed):
    r = np.random.default_rng(seed)
    dphi = _f32(r.uniform(-0.5, 0.5, 256))
    disp = _f32(r.uniform(0, 6, 256))
    out = np.zeros(256, np.float32)
    h8.margin(dphi, disp, float(h8.radius), out)
    ref = swept_margin(dphi.astype(float), disp.astype(float), float(np.float32(h8.radius)))
    assert np.allclose(out, ref, rtol=1e-5, atol=1e-9)


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1), st.integers(0, 199))
def test_update_status(h8, seed, h):
    r = np.random.default_rng(seed)
    n = 64
    active, hit, vbh, reach = (r.uniform(size=(4, n)) < [[0.7], [0.3], [0.15], [0.3]]).astype(np.int32)
    st0 = r.choice([FREE, PRUNED], n).astype(np.int32)
    nstep = r.integers(0, h + 1, n).astype(np.int32)
    dist = _f32(r.uniform(0, 3, n))
    val = _f32(np.where(r.uniform(size=n) < 0.2, 1e30, r.uniform(0, 3, n)))
    out_i = np.zeros((n, 3), np.int32)
    out_f = np.zeros(n, np.float32)
    h8.status(h, np.ascontiguousarray(np.column_stack([active, hit, vbh, reach, st0, nstep])),
              np.ascontiguousarray(np.column_stack([dist, val])), out_i, out_f)
    status, value = st0.astype(np.int64), val.astype(float)
    act = update_status(status, value, active == 1, (hit | vbh) == 1, vbh == 1, reach == 1,
                        dist.astype(float), h)
    assert np.array_equal(out_i[:, 0], status)
    assert np.array_equal(out_f.astype(float), value)
    assert np.array_equal(out_i[:, 1], nstep + active)
    assert np.array_equal(out_i[:, 2] == 1, act)


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["earliest", "binned", "any"]),
       st.sampled_from(["index", "length"]))
def test_pack_key(h8, seed, rank, tie):
    r = np.random.default_rng(seed)
    n = 200
    cfg = ns.PlannerConfig(reach_rank=rank, reach_tie=tie, length_quantum=0.01)
    sl = r.choice([REACHED, FREE, COLLIDED, PRUNED], n).astype(np.int32)
    steps = r.integers(0, 201, n)
    val = _f32(np.where(sl == FREE, r.uniform(0, 5, n), np.where(sl == PRUNED, 0.0, steps)))
    plen = _f32(r.uniform(0, 200, n) * (r.uniform(size=n) < 0.9) + 1e5 * (r.uniform(size=n) < 0.05))
    idx = r.integers(0, 1 << 24, n).astype(np.int32)
    out = np.zeros(n, np.int64)
    h8.keys(_prm(cfg, np.zeros(4), 0.0, np.ones(4)), np.zeros(2, np.float32), sl, val, plen, idx, out)
    ref = pack_key(sl, val, idx, cfg.reach_quantum, plen if tie == "length" else None,
                   cfg.length_quantum)
    assert np.array_equal(out, ref)


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["earliest", "binned", "any"]),
       st.sampled_from(["index", "length"]), st.booleans())
def test_incumbent(h8, seed, rank, tie, bounded):
    """The incumbent's key decoded for the length bound: whether it is on, the first step of its
    bin and its length code."""
    r = np.random.default_rng(seed)
    n = 64
    cfg = ns.PlannerConfig(reach_rank=rank, reach_tie=tie)
    sl = r.choice([REACHED, FREE, COLLIDED, PRUNED], n)
    val = np.where(sl == FREE, r.uniform(0, 5, n), np.where(sl == PRUNED, 0.0, r.integers(0, 201, n)))
    keys = pack_key(sl, val, np.zeros(n, np.int64), cfg.reach_quantum,
                    r.uniform(0, 200, n) if tie == "length" else None, cfg.length_quantum)
    keys[-1] = (1 << 63) - 1  # no incumbent (KEY_MAX)
    prm = _prm(cfg, np.zeros(4), 0.0, np.ones(4))
    out = np.zeros((n, 3), np.int32)
    h8.incumbent(keys, float(prm[ST.P_LT]), float(prm[ST.P_RANK]), int(bounded), out)
    ref = np.array([incumbent_length(k, cfg.reach_quantum, tie, bounded) for k in keys], np.int64)
    assert np.array_equal(out[:, 0], ref[:, 0])
    on = ref[:, 0] == 1  # bq and lq_inc are used only when on
    assert np.array_equal(out[on], ref[on])
    assert on.any() == (bounded and tie == "length" and bool((sl[:-1] == REACHED).any()))


def _cannot_win(h, seed, rank, me):
    """The stage ``cannot_win`` and the twin's on one bounded batch against a REACHED incumbent
    whose bin starts ``me + h + 2`` steps in (``me`` the steps left to reach before it); returns
    (kernel, twin, the lanes decided clear of the thresholds, the length test, the reach test)."""
    r = np.random.default_rng(seed)
    n = 8 * h.L
    cfg = ns.PlannerConfig(reach_rank=rank)  # reach_tie="length", 1 cm
    q = cfg.reach_quantum
    z0, goal = _states(r, 2)
    prm = _prm(cfg, z0, 0.0, goal)
    goal32 = prm[ST.P_GOAL:ST.P_GOAL + 4].astype(float)
    # the incumbent reached at step s_inc (bin s_inc // q) with path length len_inc
    s_inc = int(r.integers(1, 200))
    len_inc = float(r.uniform(1, 80))
    inc_key = int(pack_key(np.array([REACHED]), np.array([float(s_inc)]), np.array([0]), q,
                           np.array([len_inc]), cfg.length_quantum)[0])
    on, bq, lq_inc = incumbent_length(inc_key, q)
    hstep = max(bq - 2 - me, 0)
    # states: half near the goal (some can still reach in the steps left), half anywhere
    z = _states(r, n)
    z[: n // 2, :2] = goal32[:2] + r.uniform(-4, 4, (n // 2, 2))
    z[: n // 2, 2] = goal32[2] + r.uniform(-0.3, 0.3, n // 2)
    z[: n // 2, 3] = goal32[3] + r.uniform(-1.0, 1.0, n // 2)
    zd = z.astype(float)
    dev = _f32(deviations(zd, goal32, None))
    dd = dev.astype(float)
    dxy2 = (goal32[0] - zd[:, 0]) ** 2 + (goal32[1] - zd[:, 1]) ** 2
    # the path so far: the lower bound on either side of the incumbent's length, for a quarter
    # of the lanes within 3 units (3 cm) of its code
    tol = cfg.tolerances
    slack = 1e-2 + 5e-5 * (np.abs(zd[:, 0]) + np.abs(zd[:, 1]) + abs(goal32[0]) + abs(goal32[1]))
    togo = np.maximum((np.sqrt(dxy2) - math.hypot(tol.xi, tol.eta)) * (1 - 1e-3) - slack, 0)
    plen = len_inc * r.uniform(0.3, 1.3, n)
    near = r.uniform(size=n) < 0.25
    plen[near] = np.maximum(lq_inc / 100.0 - togo[near] + r.uniform(-0.03, 0.03, near.sum()), 0)
    plen = _f32(plen)
    act = (r.uniform(size=n) < 0.8).astype(np.int32)
    out = np.zeros(n, np.int32)
    inc = np.zeros(3, np.float32)
    h.win(prm, np.zeros(2, np.float32), z, dev, plen, act, hstep, inc_key, out, inc)
    assert on and np.array_equal(inc, [1, bq, lq_inc])  # group's length bound constants
    ref = (act == 1) & cannot_win(dxy2, dd, zd, goal32, plen.astype(float), hstep, bq, lq_inc,
                                  VP, tol, cfg.ts, cfg.length_quantum)
    # the length test's lower bound, clear of the incumbent's code (float32: ~1e-5 m)
    lb = plen + togo
    longer = lb * 100.0 >= lq_inc
    sure = np.abs(lb * 100.0 - lq_inc) > 0.02
    # and cannot_reach in the me steps left, each of its three tests clear of its threshold
    m = bq - (hstep + 2)
    dead = np.ones(n, bool)
    if m > 0:
        dead = cannot_reach(dxy2, dd, zd[:, 3], m, VP, tol, cfg.ts)
        amax = max(abs(VP.uv_min), VP.uv_max)
        s = speed_sum_bound(np.abs(zd[:, 3]), np.abs(zd[:, 3] + dd[:, 3]) + tol.v, m,
                            cfg.ts * amax)
        cover = cfg.ts * VP.max_sec_beta * s * 1.001 + 1e-3 + math.hypot(tol.xi, tol.eta)
        turn = cfg.ts * math.tan(VP.delta_max) / VP.wheelbase * s * 1.001 + 1e-3 + tol.phi
        dvmax = m * cfg.ts * amax * 1.001 + 1e-3 + tol.v
        sure &= ((np.abs(np.sqrt(dxy2) - cover) > 1e-3) & (np.abs(np.abs(dd[:, 2]) - turn) > 1e-4)
                 & (np.abs(np.abs(dd[:, 3]) - dvmax) > 1e-4))
    assert np.array_equal(ref, (act == 1) & longer & dead)
    assert np.array_equal(out[sure] == 1, ref[sure]) and sure.sum() > n // 2
    assert not out[act == 0].any()
    return out == 1, ref, sure, longer & (act == 1), dead


@settings(max_examples=N_EX)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["earliest", "binned", "any"]),
       st.integers(-3, 40))
def test_cannot_win(h8, seed, rank, me):
    """The length bound against a reaching incumbent: the path so far and the straight line to
    the goal's tolerance against the incumbent's length code, and, with ``me`` > 0 steps left
    before the incumbent's bin, cannot_reach in them."""
    _cannot_win(h8, seed, rank, me)


def test_cannot_win_reach_decides(h8):
    """Instances where both tests decide: lanes that are long enough yet kept (they can still
    reach before the incumbent's bin) and lanes pruned by both."""
    kept = pruned = short = 0
    for seed in range(6):
        out, ref, sure, longer, dead = _cannot_win(h8, seed, "earliest", 20)
        kept += (sure & longer & ~dead).sum()
        pruned += (sure & out).sum()
        short += (sure & ~longer & dead).sum()
    assert kept >= 3 and pruned >= 3 and short >= 3


@pytest.fixture(scope="module", params=["binned", "earliest"])
def exp2_batch(request):
    """exp2-nn522's first control step: candidates around a theta that reaches (a short NumPy
    plan), their rollouts over the whole horizon, and the planner's config (arrivals in 2 s bins,
    the default, or the earliest arrival first) and twin arguments."""
    from nnsample.nn import rng
    from nnsample.nn.rollout import rollout_numpy
    from nnsample.world import scenarios

    name = "exp2-nn522"
    sc = scenarios.get(name)
    cfg = scenarios.nn_config(name, ns.PlannerConfig(n=256, reach_rank=request.param))
    z, goal = np.asarray(sc.mission.start, float), np.asarray(sc.mission.waypoints[0], float)
    pts = sc.perceive(z, 0.0)
    plan = ns.TSHC(cfg.with_(backend="numpy", n_restarts=6)).plan(z, 0.0, goal, pts,
                                                                 np.zeros(cfg.n_params), 0, 0)
    assert plan.reached
    cand = rng.candidates(rng.step_key(0, 1, 0), plan.theta, cfg.n, *cfg.sigma_bounds)
    common = dict(z0=z, a0_prev=0.0, goal=goal, obstacles=pts, vp=VP, **cfg.twin_kwargs())
    return cfg, cand, common, rollout_numpy(cand, **common)


def _incumbents(status, keys, cfg):
    """Three reaching candidates of a rollout over the whole horizon as incumbents: the best and
    the median arrival, and the shortest path of the last arrival bin (which earlier arrivals
    with longer paths beat: only the reach test keeps them): (candidate, its key at index 0, the
    batch bound)."""
    from nnsample.nn.rollout import INDEX_BITS, LEN_BITS
    from nnsample.nn.tshc import _decode

    reach = np.nonzero(status == REACHED)[0]
    assert len(reach) >= 10
    order = reach[np.argsort(keys[reach])]
    bins = keys[order] >> (INDEX_BITS + LEN_BITS)
    last = order[np.argmax(bins == bins.max())]
    assert bins.max() > bins.min()
    for j in (order[0], order[len(order) // 2], last):
        key = int(keys[j]) & ~((1 << INDEX_BITS) - 1)
        bound = cfg.batch_bound(*_decode(key)[:2])
        assert bound is not None
        yield int(j), key, bound


def _check_exact(key, full_rest, plain, pruned_st, pruned_key, pruned_steps, plain_steps):
    """The length bound only prunes candidates that could not have won and only saves steps:
    the keys of a batch against incumbent ``key`` with it (``pruned_*``) and without it
    (``plain``), and the same candidates' keys over the whole horizon (``full_rest``).  Returns
    how many it stopped."""
    from nnsample.nn.rollout import INDEX_BITS

    by = pruned_steps < plain_steps  # stopped by the length bound
    assert (pruned_steps <= plain_steps).all() and by.any()
    assert (pruned_st[by] == PRUNED).all()
    assert np.array_equal(pruned_key[~by], plain[~by])
    assert (plain[by] > key).all()  # none would have beaten the incumbent, bounded ...
    assert ((full_rest[by] >> INDEX_BITS) >= (key >> INDEX_BITS)).all()  # ... or not
    assert min(key, int(plain.min())) == min(key, int(pruned_key.min()))  # the same winner
    return int(by.sum())


def test_cannot_win_is_exact_in_the_twin(exp2_batch):
    """rollout_numpy with the incumbent's key against the same bounded batch without it."""
    from nnsample.nn.rollout import rollout_numpy

    cfg, cand, common, full = exp2_batch
    for j, key, bound in _incumbents(full.status, full.key, cfg):
        rest = cand[np.delete(np.arange(cfg.n), j)]
        plain = rollout_numpy(rest, bound=bound, first_index=1, **common)
        pr = rollout_numpy(rest, bound=bound, first_index=1, incumbent_key=key, **common)
        assert _check_exact(key, np.delete(full.key, j), plain.key, pr.status, pr.key, pr.steps,
                            plain.steps) >= 10
        # off where its conditions fail: no REACHED incumbent, an unbounded batch, index ties
        no = rollout_numpy(rest, bound=bound, first_index=1, incumbent_key=(1 << 63) - 1, **common)
        assert np.array_equal(no.key, plain.key) and np.array_equal(no.steps, plain.steps)
        unb = rollout_numpy(rest, first_index=1, incumbent_key=key, **common)
        assert np.array_equal(unb.steps, np.delete(full.steps, j))
        ix = {**common, "reach_tie": "index"}
        assert np.array_equal(rollout_numpy(rest, bound=bound, first_index=1, **ix).steps,
                              rollout_numpy(rest, bound=bound, first_index=1, incumbent_key=key,
                                            **ix).steps)


def test_cannot_win_is_exact_in_the_kernel(ti_cpu, exp2_batch):
    """The rollout kernel with the incumbent's key as ``init_key`` (as TSHC launches it under
    incumbent="compete") against the same bounded batch with KEY_MAX: the same best key, fewer
    steps."""
    from nnsample.nn.engine import RolloutEngine

    cfg, cand, common, _ = exp2_batch
    n = cfg.n
    eng = RolloutEngine(cfg, VP, n, cand_slots=n)
    prm = eng.params(common["z0"], 0.0, common["goal"])
    m = eng.upload_points(np.asarray(common["obstacles"], float).reshape(-1, 4), prm)

    def roll(order, bound, init):
        eng.cand.from_numpy(np.ascontiguousarray(cand[order].T))
        best, work = eng.roll(prm, m, 0 if bound is None else 1, n if bound is None else n - 1,
                              cfg.horizon if bound is None else bound, init)
        st_, va, ln = (a.to_numpy().copy() for a in (eng.status, eng.value, eng.length))
        keys = pack_key(st_, va, np.arange(n), cfg.reach_quantum, ln, cfg.length_quantum)
        return best, work, st_, keys, eng.steps.to_numpy().copy()

    _, _, fst, fkeys, _ = roll(np.arange(n), None, eng.key_max)  # the kernel's own arrivals
    for j, key, bound in _incumbents(fst, fkeys, cfg):
        order = np.concatenate([[j], np.delete(np.arange(n), j)])  # the incumbent at index 0
        b0, w0, _, k0, s0 = roll(order, bound, eng.key_max)
        b1, w1, st1, k1, s1 = roll(order, bound, key)
        sl = slice(1, n)  # slot 0 keeps the full run's results
        assert _check_exact(key, fkeys[order][sl], k0[sl], st1[sl], k1[sl], s1[sl], s0[sl]) >= 10
        assert b1 == min(key, b0) and w0 == s0[sl].sum() and w1 == s1[sl].sum() < w0


def test_plan_taichi_equals_numpy_against_reaching_incumbents(ti_cpu, monkeypatch):
    """TSHC on both backends where the length bound prunes (exp2-nn522: from the second batch on
    the incumbent reaches; tests/test_sampler.py's instance never has a reaching incumbent): the
    same batches' results and theta*, and the twin's plan is the one it makes without the bound,
    with less work."""
    import nnsample.nn.rollout as R
    from nnsample.world import scenarios

    name = "exp2-nn522"
    sc = scenarios.get(name)
    cfg = scenarios.nn_config(name, ns.PlannerConfig(n=256, n_restarts=5))
    z = np.asarray(sc.mission.start, float)
    args = (z, 0.0, sc.mission.waypoints[0], sc.perceive(z, 0.0), np.zeros(cfg.n_params), 1, 0)
    a = ns.TSHC(cfg).plan(*args)
    b = ns.TSHC(cfg.with_(backend="numpy")).plan(*args)
    assert a.reached and b.reached
    assert [k >> 60 for k in a.keys] == [k >> 60 for k in b.keys]
    assert [k for k in a.keys if k >> 60 == REACHED] == [k for k in b.keys if k >> 60 == REACHED]
    assert np.allclose(a.theta, b.theta, atol=1e-5)
    monkeypatch.setattr(R, "cannot_win", lambda dxy2, *_: np.zeros(len(dxy2), bool))
    c = ns.TSHC(cfg.with_(backend="numpy")).plan(*args)
    assert c.keys == b.keys and np.array_equal(c.theta, b.theta) and b.work < c.work
