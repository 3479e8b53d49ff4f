"""Taichi kernels: candidate generation, the lane-batched rollout and the commit of the winner.

One kernel source for the CPU and CUDA backends.  The outermost loop runs over *groups* of
``lanes`` candidates (Taichi parallelises only that loop); inside a group the per-candidate state
is a ``ti.Vector`` of lanes, so every operation is written once and unrolled per lane with no
calls (see :mod:`nnsample.nn.fastmath`), ``sin/cos(phi)`` is computed once per step and shared by the
model, the features and the collision check, and nothing is written to global memory inside the
time loop (except in the ``record`` variant that the tests use to compare whole trajectories).

The rollout kernel's time loop reads like its NumPy twin's (:func:`nnsample.nn.rollout.
rollout_numpy`): it is made of ``@ti.func`` stages named after the twin's steps
(:mod:`nnsample.nn.stages`: ``forward``, ``rate_limit_steering``, ``step``, ``deviations``,
``features``, ``within_tolerance``, ``goal_distance``, ``collides``, ``virtual_velocity``, ``speed_bounds``,
``update_status``, ``cannot_reach``, ``cannot_win``, ``pack_key``; the table in
:mod:`nnsample.nn.rollout`), which
``tests/test_kernel_stages.py`` compares with the twin one by one.  Taichi inlines them, and under
IEEE float32 the same operations in the same order give the same bits, so the split changed no
result (the committed runs replay identically).

Layouts: candidates ``cand[p, i]`` (parameter-major, so the lanes of a group are contiguous),
obstacles ``obsv[j] = (x, y, vx, vy)`` computed on the device from ``(x, y, heading, speed)``,
the moving points first, then the static ones by the cells of a uniform grid
(:func:`nnsample.world.collision.point_grid`; the moving points by windows of steps,
:func:`nnsample.world.collision.moving_grid`, in the same ``cells`` array): per step each lane visits
only the cells near its own positions and a point is checked once, by the first lane near it --
an exact prefilter (proof: docs/collision-grid.md).  The number of points is not a compile-time
constant: it is the runtime length of ``obsv`` (the planner grows it as needed, no cap); the grid
has at most ``collision.GRID_MAX_CELLS`` cells (coarser cells for larger scenes).  Speed bounds
(``P_VBON``) discard a candidate like the virtual velocity constraint, at its last step within
them (:mod:`nnsample.nn.rollout`).
The winner is found with an atomic min over packed int64 keys (:func:`nnsample.nn.rollout.pack_key`),
which is exact and independent of scheduling; each lane group reduces its own lanes first, so
that the threads contend for the accumulators once per group, not once per candidate.

A group stops as soon as all its lanes are done (goal, collision, bound or prune); finished lanes
are not refilled, which was slower (docs/performance.md).  Candidates are drawn on the device
from the counter-based RNG by ``generate``, which first commits the previous batch's winner into
the incumbent.
"""


import math
from dataclasses import dataclass
from typing import Any

import taichi as ti

from nnsample.nn.fastmath import exp_lanes, log_fast, log_lanes, sincos_fast, sincos_pi_lanes
from nnsample.nn.rng import C1, C2, C3, C4, C5, sigma_word
from nnsample.nn.rollout import COLLIDED, FREE, PRUNED
from nnsample.nn.stages import P_AP, P_SMAX, P_SMIN, P_Z0, Stages, body_frame, make_stages


@ti.func
def _rotl(x, r: ti.template()):
    return (x << ti.u32(r)) | (x >> ti.u32(32 - r))


@ti.func
def _mix(h, k):
    k = k * ti.u32(C1)
    k = _rotl(k, 15)
    k = k * ti.u32(C2)
    h = h ^ k
    h = _rotl(h, 13)
    return h * ti.u32(5) + ti.u32(C3)


@ti.func
def _fmix(h):
    h = h ^ (h >> ti.u32(16))
    h = h * ti.u32(C4)
    h = h ^ (h >> ti.u32(13))
    h = h * ti.u32(C5)
    h = h ^ (h >> ti.u32(16))
    return h


@ti.func
def _unit(h):
    """The uniform in (0, 1] of the finished hash ``h`` (its top 24 bits)."""
    return ti.cast((h >> ti.u32(8)) + ti.u32(1), ti.f32) * (2.0**-24)


@ti.func
def _uniform_h(hc, word):
    """The uniform of ``word`` of the candidate whose partial hash is ``hc = mix(key, i)``."""
    return _unit(_fmix(_mix(hc, ti.cast(word, ti.u32))))


@ti.func
def _seed(cand: ti.template(), v):
    """A vectoriser seed (:data:`nnsample.nn.fastmath.SEED_EVERY`) for a lane vector of u32: an
    and-reduction of its lanes, guarding a store that is harmless where ``gen_group`` runs
    (column 0 of ``cand``, the incumbent's, is written afterwards)."""
    b = ti.u32(0xFFFFFFFF)
    for l in ti.static(range(v.n)):
        b &= v[l]
    if b == ti.u32(0xFFFFFFFF):
        cand[0, 0] = 0.0


@ti.func
def _seedf(cand: ti.template(), v):
    """:func:`_seed` of a lane vector of float32, by its bits."""
    _seed(cand, ti.Vector([ti.bit_cast(v[l], ti.u32) for l in ti.static(range(v.n))]))


def build(layers: tuple[int, ...], lanes: int, hp: tuple[tuple[float, float, float], ...],
          record: bool = False, swept: bool = True, gen_lanes: int | None = None) -> "Kernels":
    """Compile-time specialised kernels for one network shape, lane count and chassis (``hp``:
    its half-planes, inflated by the safety margin, :func:`nnsample.world.collision.checked_chassis`;
    ``prm[P_RC]`` must be the same polygon's radius); ``swept`` adds the chord test between
    samples (:func:`nnsample.world.collision.collides_swept`).  The rollout kernel's time loop is
    made of the stages of :func:`make_stages`."""
    S = make_stages(layers, lanes, hp, swept)
    P = S.n_params
    KEY_MAX = (1 << 63) - 1
    L = S.lanes
    HP = tuple(tuple(float(v) for v in row) for row in hp)

    @ti.kernel
    def setup_obstacles(obs: ti.types.ndarray(dtype=ti.f32, ndim=2),
                        obsv: ti.types.ndarray(dtype=ti.f32, ndim=2), m: ti.i32,
                        prm: ti.types.ndarray(dtype=ti.f32, ndim=1),
                        aux: ti.types.ndarray(dtype=ti.f32, ndim=1)):
        """The points' velocities, then what is common to every candidate of the plan from
        ``prm``'s start pose: the largest point speed (L1, for the swept margin) in ``aux[0]``
        and the collision of the start pose in ``aux[1]`` (order-independent: a max and an or)."""
        for j in range(m):
            obsv[j, 0] = obs[j, 0]
            obsv[j, 1] = obs[j, 1]
            sj, cj = sincos_fast(obs[j, 2])
            obsv[j, 2] = obs[j, 3] * cj
            obsv[j, 3] = obs[j, 3] * sj
        for _ in range(1):  # one task; its inner loop runs serially
            s0, c0 = sincos_fast(prm[P_Z0 + 2])
            vob1 = 0.0
            hit0 = 0
            for j in range(m):
                vob1 = ti.max(vob1, ti.abs(obsv[j, 2]) + ti.abs(obsv[j, 3]))
                lx, ly = body_frame(c0, s0, obsv[j, 0] - prm[P_Z0 + 0], obsv[j, 1] - prm[P_Z0 + 1])
                inside = 1
                for k in ti.static(range(len(HP))):
                    inside &= ti.select(HP[k][0] * lx + HP[k][1] * ly < HP[k][2], 1, 0)
                hit0 |= inside
            aux[0] = vob1
            aux[1] = ti.cast(hit0, ti.f32)

    NPAIR = (P + 1) // 2
    SIGW = sigma_word(P)

    # candidates per thread in generate: 8, for every network (the 8 chains run as one AVX vector,
    # see gen_group; faster than lane by lane or one candidate at a time: docs/performance.md)
    GL = int(gen_lanes) if gen_lanes is not None else 8

    @ti.func
    def gen_group(cand: ti.template(), theta_inc: ti.template(), prm: ti.template(), key, g):
        """Draw the GL candidates of group ``g``.  ``cand`` has at least GL * ceil(n / GL)
        columns (padding_for), so the stores need no condition; column 0 (the incumbent) is
        overwritten afterwards.

        Vectorisation: LLVM's SLP vectoriser starts from stores to consecutive addresses or from
        reductions, and follows operands at most 12 operations deep.  The stores into ``cand``
        do not qualify (every ndarray store reloads the array's base pointer, which the store may
        alias), and one seed at the draws left most of the hash, logarithm and sin/cos chains
        lane by lane (the draws took 1.4-2.4x their time now: docs/performance.md).  So every stage's
        lane vector is a seed (``_seed``, and inside the polynomials, ``fastmath.SEED_EVERY``):
        the same operations on every lane, vectorised whole."""
        lo = log_fast(prm[P_SMIN])
        hi = log_fast(prm[P_SMAX])
        base = g * GL
        hc = ti.Vector([ti.u32(0) for _ in ti.static(range(GL))])
        us = ti.Vector([0.0 for _ in ti.static(range(GL))])
        for l in ti.static(range(GL)):
            hc[l] = _mix(key, ti.cast(base + l, ti.u32))
        _seed(cand, hc)
        for l in ti.static(range(GL)):
            us[l] = _uniform_h(hc[l], SIGW)
        _seedf(cand, us)
        sig = exp_lanes(lo + us * (hi - lo), _seedf, cand)
        _seedf(cand, sig)
        for q in range(NPAIR):
            t0 = theta_inc[2 * q]
            t1 = theta_inc[ti.min(2 * q + 1, P - 1)]
            # the Box-Muller pair of every lane, stage by stage, each stage's lane vector a seed
            h1 = ti.Vector([ti.u32(0) for _ in ti.static(range(GL))])
            h2 = ti.Vector([ti.u32(0) for _ in ti.static(range(GL))])
            for l in ti.static(range(GL)):
                h1[l] = _mix(hc[l], ti.cast(2 * q, ti.u32))
                h2[l] = _mix(hc[l], ti.cast(2 * q + 1, ti.u32))
            _seed(cand, h1)
            _seed(cand, h2)
            u1 = ti.Vector([0.0 for _ in ti.static(range(GL))])
            u2 = ti.Vector([0.0 for _ in ti.static(range(GL))])
            for l in ti.static(range(GL)):
                u1[l] = _unit(_fmix(h1[l]))
                u2[l] = _unit(_fmix(h2[l]))
            _seedf(cand, u1)
            _seedf(cand, u2)
            lg = log_lanes(u1, _seedf, cand)
            _seedf(cand, lg)
            r = ti.sqrt(-2.0 * lg)
            s, c = sincos_pi_lanes(2.0 * math.pi * u2 - math.pi, _seedf, cand)
            _seedf(cand, s)
            _seedf(cand, c)
            e0 = t0 + sig * (r * c)
            e1 = t1 + sig * (r * s)
            _seedf(cand, e0)
            _seedf(cand, e1)
            for l in ti.static(range(GL)):
                cand[2 * q, base + l] = e0[l]
                if ti.static(P % 2 == 0):
                    cand[2 * q + 1, base + l] = e1[l]
                elif 2 * q + 1 < P:
                    cand[2 * q + 1, base + l] = e1[l]

    @ti.kernel
    def generate(cand: ti.types.ndarray(dtype=ti.f32, ndim=2),
                 theta_inc: ti.types.ndarray(dtype=ti.f32, ndim=1),
                 prm: ti.types.ndarray(dtype=ti.f32, ndim=1), key: ti.u32, n: ti.i32,
                 commit_idx: ti.i32):
        # first commit the previous batch's winner (an earlier task of this launch)
        if commit_idx >= 0:
            for p in range(P):
                theta_inc[p] = cand[p, commit_idx]
        for g in range((n + GL - 1) // GL):
            gen_group(cand, theta_inc, prm, key, g)
        for p in range(P):
            cand[p, 0] = theta_inc[p]

    @ti.kernel
    def commit(cand: ti.types.ndarray(dtype=ti.f32, ndim=2),
               theta_inc: ti.types.ndarray(dtype=ti.f32, ndim=1), idx: ti.i32):
        for p in range(P):
            theta_inc[p] = cand[p, idx]


    @ti.kernel
    def rollout(cand: ti.types.ndarray(dtype=ti.f32, ndim=2),
                theta_inc: ti.types.ndarray(dtype=ti.f32, ndim=1),
                prm: ti.types.ndarray(dtype=ti.f32, ndim=1),
                obsv: ti.types.ndarray(dtype=ti.f32, ndim=2), n_obs: ti.i32,
                cells: ti.types.ndarray(dtype=ti.i32, ndim=1),
                aux: ti.types.ndarray(dtype=ti.f32, ndim=1), first: ti.i32, count: ti.i32, horizon: ti.i32, bound: ti.i32,
                status: ti.types.ndarray(dtype=ti.i32, ndim=1),
                value: ti.types.ndarray(dtype=ti.f32, ndim=1),
                steps: ti.types.ndarray(dtype=ti.i32, ndim=1),
                plength: ti.types.ndarray(dtype=ti.f32, ndim=1),
                acc: ti.types.ndarray(dtype=ti.i64, ndim=1), reset: ti.i32, init_key: ti.i64,
                gen_n: ti.i32, gen_key: ti.u32, commit_idx: ti.i32,
                traj: ti.types.ndarray(dtype=ti.f32, ndim=3),
                ctrl: ti.types.ndarray(dtype=ti.f32, ndim=3)):
        """Roll out candidates ``first .. first + count - 1``.  With ``gen_n > 0`` it first does
        what ``generate`` does (commit ``commit_idx``, draw ``gen_n`` candidates with ``gen_key``), so
        that one launch serves a whole batch; ``reset`` starts the accumulators from
        ``init_key`` (the incumbent's known key, or KEY_MAX).

        Obstacle points: ``obsv`` holds the moving points first (``prm[P_GNM]`` of them), then
        the static ones sorted by the cell of the grid ``cells`` (:func:`nnsample.world.collision.
        point_grid`); ``aux`` holds the largest point speed and the start pose's collision
        (``setup_obstacles``).  The time loop is the twin's (:func:`nnsample.nn.rollout.
        rollout_numpy`), stage by stage (:func:`make_stages`)."""
        if gen_n > 0 and commit_idx >= 0:
            for p in range(P):
                theta_inc[p] = cand[p, commit_idx]
        for g in range((gen_n + GL - 1) // GL):
            gen_group(cand, theta_inc, prm, gen_key, g)
        for p in range(ti.select(gen_n > 0, P, 0)):
            cand[p, 0] = theta_inc[p]
        if reset:
            acc[0] = init_key
            acc[1] = ti.i64(0)
        n_groups = (count + L - 1) // L
        for g in range(n_groups):
            k = S.group(prm, aux, n_obs, bound, horizon, init_key)
            base = first + g * L
            end = first + count
            idx = ti.Vector([ti.min(base + l, end - 1) for l in ti.static(range(L))])
            valid = ti.Vector([ti.select(base + l < end, 1, 0) for l in ti.static(range(L))])
            x = ti.Vector([prm[P_Z0 + 0] for _ in ti.static(range(L))])
            y = ti.Vector([prm[P_Z0 + 1] for _ in ti.static(range(L))])
            ph = ti.Vector([prm[P_Z0 + 2] for _ in ti.static(range(L))])
            v = ti.Vector([prm[P_Z0 + 3] for _ in ti.static(range(L))])
            ap = ti.Vector([prm[P_AP] for _ in ti.static(range(L))])
            st = ti.Vector([ti.select(k.bounded, PRUNED, FREE) for _ in ti.static(range(L))])
            val = ti.Vector([1e30 for _ in ti.static(range(L))])
            nstep = ti.Vector([0 for _ in ti.static(range(L))])
            plen = ti.Vector([0.0 for _ in ti.static(range(L))])
            active = valid
            if k.hit0:
                st = ti.Vector([COLLIDED for _ in ti.static(range(L))])
                val = ti.Vector([0.0 for _ in ti.static(range(L))])
                active = ti.Vector([0 for _ in ti.static(range(L))])
            # the lanes' weights, loaded once (registers or stack) when they fit: the loads inside
            # the time loop cannot be hoisted by the compiler (the loop may run zero times)
            wts = S.load_w(cand, idx)
            s, c = sincos_fast(ph)  # sin/cos of the heading: once per step, for every stage
            c0v = c
            s0v = s
            dxg = k.xg - x
            dyg = k.yg - y
            xi, eta, dph, dv = S.deviations(k, dxg, dyg, ph, v, c, s, c0v, s0v)
            f0, f1, f2, f3 = S.features(k, xi, eta, dph, dv)
            if ti.static(record):
                S.record_start(traj, idx, valid, x, y, ph, v)
            for h in range(k.last):
                if active.sum() == 0:
                    break
                o0, a1 = S.forward(cand, wts, idx, f0, f1, f2, f3, ap, k.clipo)
                a0 = S.rate_limit_steering(o0, ap, k.rate)
                xp = x
                yp = y
                cp = c
                sp = s
                x, y, ph, v, dps, dl = S.step(k, x, y, ph, v, c, s, a0, a1)
                plen += ti.select(active == 1, dl, 0.0)  # the path length (rollout.path_length)
                ap = a0
                s, c = sincos_fast(ph)
                dxg = k.xg - x
                dyg = k.yg - y
                xi, eta, dph, dv = S.deviations(k, dxg, dyg, ph, v, c, s, c0v, s0v)
                f0, f1, f2, f3 = S.features(k, xi, eta, dph, dv)
                hit = ti.Vector([0 for _ in ti.static(range(L))])
                if n_obs > 0:  # (the margin and the filter cost steps without obstacles)
                    hit = S.collides(k, obsv, cells, h, x, y, c, s, xp, yp, cp, sp, dps, active)
                if k.kvv > 0.0:  # the virtual velocity constraint, as a collision
                    hit |= S.virtual_velocity(k, dxg, dyg, dv)
                vbh = S.speed_bounds(k, v)  # discarded at the last step within them
                reach = S.within_tolerance(k, xi, eta, dph, dv)
                dist = S.goal_distance(f0, f1, f2, f3)
                if ti.static(record):
                    S.record_step(traj, ctrl, idx, active, h, x, y, ph, v, a0, a1)
                st, val, nstep, active = S.update_status(h, active, hit, vbh, reach, dist, st, val,
                                                         nstep)
                if k.bounded:  # the exact pruning bound
                    m = ti.cast(k.last - (h + 1), ti.f32)
                    dead = S.cannot_reach(k, m, dxg, dyg, dph, dv, v)
                    if k.lpr:  # the exact length bound against a reaching incumbent
                        dead |= S.cannot_win(k, h, plen, x, y, dxg, dyg, dph, dv, v, active)
                    active &= ti.select(dead == 1, 0, 1)
            # the group's best key and rollout-steps, then one atomic each (not one per lane:
            # the lanes of every thread contend for the same accumulators)
            gkey = ti.i64(KEY_MAX)
            gsteps = ti.i64(0)
            for l in ti.static(range(L)):
                if valid[l]:
                    i = idx[l]
                    sl = st[l]
                    vl = ti.select(sl == PRUNED, 0.0, val[l])
                    status[i] = sl
                    value[i] = vl
                    steps[i] = nstep[l]
                    plength[i] = plen[l]
                    gkey = ti.min(gkey, S.pack_key(k, sl, vl, plen[l], i))
                    gsteps += ti.cast(nstep[l], ti.i64)
            ti.atomic_min(acc[0], gkey)
            ti.atomic_add(acc[1], gsteps)

    return Kernels(setup_obstacles, generate, commit, rollout, P, GL, KEY_MAX, S)


@dataclass(frozen=True)
class Kernels:
    """What :func:`build` compiles for one network, lane count, chassis and variant, and the
    sizes the launches need."""

    setup_obstacles: Any
    generate: Any
    commit: Any
    rollout: Any
    n_params: int
    gen_lanes: int
    key_max: int
    stages: Stages


def padding_for(n: int, gen_lanes: int) -> int:
    """Columns of the candidate array for ``n`` candidates: ``generate`` writes whole groups."""
    return -(-int(n) // int(gen_lanes)) * int(gen_lanes)
