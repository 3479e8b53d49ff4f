"""The rollout kernel's ``@ti.func`` stages, each beside the NumPy twin's step of the same name.

:func:`make_stages` specialises them for one network, lane count, chassis and collision check;
:func:`nnsample.nn.kernels.build`'s rollout kernel calls them, one lane vector of candidates at a
time, and ``tests/test_kernel_stages.py`` compares each with the twin (the table of stages and
twin steps is in :mod:`nnsample.nn.rollout`).  Taichi inlines them, and under IEEE float32 the
same operations in the same order give the same bits, so writing the kernel as stages changed no
result (the committed runs replay identically).  Also here: the layout of the kernels' ``prm``
array (``P_*``), which :mod:`nnsample.nn.engine` fills.
"""

import math
from dataclasses import dataclass
from typing import Any

import taichi as ti

from nnsample.nn import network
from nnsample.nn.fastmath import tan_small, tanh_fast, wrap_pi
from nnsample.nn.rollout import (
    COLLIDED,
    COLLIDED_BASE,
    FREE,
    INDEX_BITS,
    LB_ABS,
    LB_POS,
    LB_REL,
    LEN_BITS,
    LEN_MAX,
    PRUNE_MARGIN_ABS,
    PRUNE_MARGIN_REL,
    REACHED,
)

# prm layout (float32)
P_Z0, P_AP, P_GOAL, P_TS, P_L, P_KR, P_DMAX, P_RATE, P_UVMIN, P_UVMAX = 0, 4, 5, 9, 10, 11, 12, 13, 14, 15
P_TOL, P_INORM, P_SMIN, P_SMAX, P_SECB, P_TDMAX, P_RANK, P_RC, P_VV, P_FF, P_OUT = 16, 20, 24, 25, 26, 27, 28, 29, 30, 31, 32
# speed bounds (P_VBON > 0: on), the point grid (nnsample.world.collision.point_grid)
P_VLO, P_VHI, P_VBON, P_GX0, P_GY0, P_GIC, P_GNX, P_GNY, P_GNM = 33, 34, 35, 36, 37, 38, 39, 40, 41
# the moving points' windows (nnsample.world.collision.moving_grid; P_MIC = 0: none), and the offsets
# of their cells and indices in the ``cells`` array; P_LT > 0: arrivals in the same bin rank by
# path length, P_LT the units per metre (reach_tie="length", nnsample.nn.rollout.pack_key)
P_MX0, P_MY0, P_MIC, P_MNX, P_MNY, P_MWIN, P_MEXT, P_MOFF, P_IOFF, P_LT, N_PRM = (
    42, 43, 44, 45, 46, 47, 48, 49, 50, 51, 52)
FILTER_SLACK = 0.05  # m, covers float32 rounding in the group filter of the collision check
GRID_DPMAX = 0.45  # rad per step: a lane that turns more takes every point
GRID_REL = 1e-4  # relative margin of the grid query (float32 evaluation of the group filter)
GRID_ABS = 1e-3  # m, and its absolute margin, plus GRID_POS_REL times the coordinates' size
GRID_POS_REL = 1e-5


@ti.func
def body_frame(c, s, dx, dy):
    """World offset (dx, dy) in the vehicle frame of heading (cos, sin) = (c, s)."""
    return c * dx + s * dy, -s * dx + c * dy


@ti.func
def grid_cell(c, c0, inv, n):
    """The grid cell ``floor((c - c0) inv)`` of coordinate ``c``, clamped to ``0 .. n - 1``."""
    f = ti.min(ti.max(ti.floor((c - c0) * inv), 0.0), ti.cast(n - 1, ti.f32))
    return ti.cast(f, ti.i32)


#: What every lane group of a rollout launch shares (:func:`make_stages`, ``group``): the twin's
#: VehicleParams, Tolerances, Normalisation and options, from ``prm`` and ``aux``; the flags are
#: int32 (only their truth is used)
GROUP_FIELDS = (
    ("ts", ti.f32), ("wb", ti.f32), ("kr", ti.f32), ("dmax", ti.f32), ("rate", ti.f32),
    ("uvmin", ti.f32), ("uvh", ti.f32), ("xg", ti.f32), ("yg", ti.f32), ("pg", ti.f32),
    ("vg", ti.f32), ("exi", ti.f32), ("eeta", ti.f32), ("ephi", ti.f32), ("ev", ti.f32),
    ("ixi", ti.f32), ("ieta", ti.f32), ("iphi", ti.f32), ("iv", ti.f32), ("secb", ti.f32),
    ("tdmax", ti.f32), ("amax", ti.f32), ("du", ti.f32), ("vgb", ti.f32), ("grow", ti.f32),
    ("rtol", ti.f32), ("bounded", ti.i32), ("last", ti.i32), ("rc", ti.f32), ("kvv", ti.f32),
    ("ffr", ti.i32), ("clipo", ti.i32), ("lscale", ti.f32), ("rank", ti.f32), ("dmv", ti.f32),
    ("hit0", ti.i32), ("vbon", ti.i32), ("vlo", ti.f32), ("vhi", ti.f32), ("nmov", ti.i32),
    ("gx0", ti.f32), ("gy0", ti.f32), ("gic", ti.f32), ("gnx", ti.i32), ("gny", ti.i32),
    ("mx0", ti.f32), ("my0", ti.f32), ("mic", ti.f32), ("mnx", ti.i32), ("mny", ti.i32),
    ("mwin", ti.i32), ("mext", ti.f32), ("moff", ti.i32), ("ioff", ti.i32),
    ("lpr", ti.i32), ("bq", ti.i32), ("lqinc", ti.f32),
)


@dataclass(frozen=True)
class Stages:
    """The ``@ti.func`` stages of the rollout kernel for one network, lane count, chassis and
    collision check (:func:`make_stages`); each mirrors the NumPy twin's step of the same name
    (table in :mod:`nnsample.nn.rollout`).  Lane values are ``ti.Vector``s of ``lanes``; ``k`` is
    the group's constants (``group``).  The kernel calls them and so do the stage-by-stage tests
    (``tests/test_kernel_stages.py``)."""

    group: Any
    incumbent: Any
    load_w: Any
    forward: Any
    rate_limit_steering: Any
    step: Any
    deviations: Any
    features: Any
    within_tolerance: Any
    goal_distance: Any
    swept_margin: Any
    group_box: Any
    first_lane: Any
    lane_boxes: Any
    grid_cells: Any
    union_cells: Any
    point_hits: Any
    swept_hits: Any
    collides: Any
    virtual_velocity: Any
    speed_bounds: Any
    record_start: Any
    record_step: Any
    update_status: Any
    speed_sum_bound: Any
    cannot_reach: Any
    cannot_win: Any
    pack_key: Any
    lanes: int
    n_params: int


def make_stages(layers: tuple[int, ...], lanes: int, hp: tuple[tuple[float, float, float], ...],
                swept: bool = True) -> Stages:
    """The rollout kernel's stages, specialised at compile time for one network shape, lane count
    and chassis (``hp``: its half-planes, inflated by the safety margin,
    :func:`nnsample.world.collision.checked_chassis`; ``prm[P_RC]`` must be the same polygon's
    radius); ``swept`` adds the chord test between samples
    (:func:`nnsample.world.collision.collides_swept`).  Defining them compiles nothing."""
    SWEPT = bool(swept)
    # inflating the half-planes by m moves a vertex by m / cos(alpha / 2), alpha the angle between
    # the normals of its two edges (sqrt 2 for the paper's rectangle)
    INFL = max(1.0 / math.sqrt(max((1.0 + hp[k][0] * hp[k - 1][0] + hp[k][1] * hp[k - 1][1]) / 2.0,
                                   1e-12)) for k in range(len(hp)))
    P = network.n_params(layers)
    slices = network.layer_slices(layers)
    W = max(layers)
    L = int(lanes)
    HP = tuple(tuple(float(v) for v in row) for row in hp)
    NL = len(slices)
    # the weights of a lane group in locals for the small networks (NN-[5,2,2] at 8 lanes: 144
    # values), where it is faster; the large ones gain nothing and compile for minutes
    # (docs/performance.md)
    HOIST = P <= 32
    PH = P if HOIST else 1
    Group = ti.types.struct(**dict(GROUP_FIELDS))

    @ti.func
    def incumbent(init_key, lscale, rank, bounded):
        """``rollout.incumbent_length``: from the incumbent's key ``init_key``, whether the
        length bound is on (a bounded batch against a REACHED incumbent, arrivals of one bin
        ranked by path length), the first step of the incumbent's bin and its length code."""
        vcode = (init_key >> INDEX_BITS) & ((ti.i64(1) << (60 - INDEX_BITS)) - 1)
        on = ((init_key >> 60) == REACHED) & (lscale > 0.0) & bounded
        bq = ti.select(on, ti.cast(vcode >> LEN_BITS, ti.i32) * ti.cast(rank, ti.i32), 0)
        return on, bq, ti.cast(vcode & ti.i64(LEN_MAX), ti.f32)

    @ti.func
    def group(prm: ti.template(), aux: ti.template(), n_obs, bound, horizon, init_key):
        """The group's constants from ``prm`` (:func:`nnsample.nn.engine.kernel_params`) and
        ``aux`` (``setup_obstacles``): what the twin takes from ``vp``, ``tol``, ``norm`` and its
        options; ``last`` the steps to run (``bound`` < ``horizon``: bounded, the pruning on);
        from the incumbent's key ``init_key``, the length bound's (``incumbent``)."""
        uvmin = prm[P_UVMIN]
        ev = prm[P_TOL + 3]
        exi = prm[P_TOL + 0]
        eeta = prm[P_TOL + 1]
        ts = prm[P_TS]
        amax = ti.max(-uvmin, prm[P_UVMAX])
        lpr, bq, lqinc = incumbent(init_key, prm[P_LT], prm[P_RANK], bound < horizon)
        return Group(
            ts=ts, wb=prm[P_L], kr=prm[P_KR], dmax=prm[P_DMAX], rate=prm[P_RATE], uvmin=uvmin,
            uvh=0.5 * (prm[P_UVMAX] - prm[P_UVMIN]),
            xg=prm[P_GOAL + 0], yg=prm[P_GOAL + 1], pg=prm[P_GOAL + 2], vg=prm[P_GOAL + 3],
            exi=exi, eeta=eeta, ephi=prm[P_TOL + 2], ev=ev,
            ixi=prm[P_INORM + 0], ieta=prm[P_INORM + 1], iphi=prm[P_INORM + 2],
            iv=prm[P_INORM + 3], secb=prm[P_SECB], tdmax=prm[P_TDMAX], amax=amax,
            du=ts * amax, vgb=ti.abs(prm[P_GOAL + 3]) + ev, grow=1.0 + PRUNE_MARGIN_REL,
            rtol=ti.sqrt(exi * exi + eeta * eeta), bounded=bound < horizon,
            last=ti.min(bound, horizon), rc=prm[P_RC], kvv=prm[P_VV],
            ffr=prm[P_FF] > 0.5,  # deviations in the start frame (feature_frame="start")
            clipo=prm[P_OUT] > 0.5,  # output layer linear, clipped to [-1, 1] (output="clip")
            lscale=prm[P_LT],  # > 0: arrivals in the same bin rank by path length, in 1/lscale m
            rank=prm[P_RANK],
            dmv=ts * aux[0],  # aux[0]: the largest point speed (L1), for the swept margin
            hit0=(n_obs > 0) & (aux[1] > 0.0),  # the start pose collides (every candidate does)
            vbon=prm[P_VBON] > 0.0, vlo=prm[P_VLO], vhi=prm[P_VHI],
            nmov=ti.cast(prm[P_GNM], ti.i32), gx0=prm[P_GX0], gy0=prm[P_GY0], gic=prm[P_GIC],
            gnx=ti.cast(prm[P_GNX], ti.i32), gny=ti.cast(prm[P_GNY], ti.i32),
            mx0=prm[P_MX0], my0=prm[P_MY0], mic=prm[P_MIC],
            mnx=ti.cast(prm[P_MNX], ti.i32), mny=ti.cast(prm[P_MNY], ti.i32),
            mwin=ti.max(ti.cast(prm[P_MWIN], ti.i32), 1), mext=prm[P_MEXT],
            moff=ti.cast(prm[P_MOFF], ti.i32), ioff=ti.cast(prm[P_IOFF], ti.i32),
            lpr=lpr, bq=bq, lqinc=lqinc)

    @ti.func
    def load_w(cand: ti.template(), idx):
        """The lanes' weights in locals (HOIST), loaded once per group."""
        w = ti.Matrix.zero(ti.f32, PH, L)
        if ti.static(HOIST):
            for p in ti.static(range(P)):
                for l in ti.static(range(L)):
                    w[p, l] = cand[p, idx[l]]
        return w

    @ti.func
    def wt(cand: ti.template(), wts, p: ti.template(), l: ti.template(), idx):
        """Weight ``p`` of lane ``l``: from the hoisted locals, else from ``cand``."""
        r = 0.0
        if ti.static(HOIST):
            r = wts[p, l]
        else:
            r = cand[p, idx[l]]
        return r

    @ti.func
    def forward(cand: ti.template(), wts: ti.template(), idx, f0, f1, f2, f3, ap, clipo):
        """``network.forward``: the MLP of the lanes' candidates on the features (f0 .. f3, ap),
        one lane vector per unit; tanh hidden layers, the output tanh or clipped (``clipo``)."""
        act = ti.Matrix.zero(ti.f32, W, L)
        for l in ti.static(range(L)):
            act[0, l] = f0[l]
            act[1, l] = f1[l]
            act[2, l] = f2[l]
            act[3, l] = f3[l]
            act[4, l] = ap[l]
        for li in ti.static(range(NL)):
            nxt = ti.Matrix.zero(ti.f32, W, L)
            for o in ti.static(range(slices[li][3])):
                for l in ti.static(range(L)):
                    a_ = wt(cand, wts, slices[li][1] + o, l, idx)
                    for k in ti.static(range(slices[li][2])):
                        a_ += wt(cand, wts, slices[li][0] + o * slices[li][2] + k, l, idx) * act[k, l]
                    if ti.static(li == NL - 1):
                        nxt[o, l] = ti.select(clipo, ti.min(ti.max(a_, -1.0), 1.0), tanh_fast(a_))
                    else:
                        nxt[o, l] = tanh_fast(a_)
            act = nxt
        return (ti.Vector([act[0, l] for l in ti.static(range(L))]),
                ti.Vector([act[1, l] for l in ti.static(range(L))]))

    @ti.func
    def rate_limit_steering(o0, ap, rate):
        """``model.rate_limit_steering``: a[0] within ``rate`` of the last one (o0 is in [-1, 1]
        already, so the twin's clip to [-1, 1] is not repeated)."""
        return ti.min(ti.max(o0, ap - rate), ap + rate)

    @ti.func
    def step(k: ti.template(), x, y, ph, v, c, s, a0, a1):
        """``model.step``: one forward-Euler step of the bicycle from (x, y, ph, v) with heading
        (c, s) = (cos, sin) ph and controls (a0, a1).  Also returns the heading change (for the
        swept margin) and the step's path length |v| T sec(beta) (``rollout.path_length``)."""
        td = tan_small(k.dmax * a0)
        tb = k.kr * td
        uv = k.uvmin + (a1 + 1.0) * k.uvh
        tv = k.ts * v
        dps = tv * td / k.wb
        dl = ti.abs(tv) * ti.sqrt(1.0 + tb * tb)
        return x + tv * (c - tb * s), y + tv * (s + tb * c), ph + dps, v + k.ts * uv, dps, dl

    @ti.func
    def deviations(k: ti.template(), dxg, dyg, ph, v, c, s, c0, s0):
        """``features.deviations``: the goal's (xi, eta, wrapped dphi, dv) from its offset (dxg, dyg)
        = goal - position, in the predicted frame (c, s) or the start frame (c0, s0) (``k.ffr``)."""
        cfr = c
        sfr = s
        if k.ffr:
            cfr = c0
            sfr = s0
        return cfr * dxg + sfr * dyg, -sfr * dxg + cfr * dyg, wrap_pi(k.pg - ph), k.vg - v

    @ti.func
    def features(k: ti.template(), xi, eta, dph, dv):
        """``rollout.features``: the deviations normalised (eq. (2); a[0] of the last step is the
        fifth)."""
        return xi * k.ixi, eta * k.ieta, dph * k.iphi, dv * k.iv

    @ti.func
    def within_tolerance(k: ti.template(), xi, eta, dph, dv):
        """``features.within_tolerance``: 1 where every deviation is within its tolerance."""
        reach = ti.Vector([0 for _ in ti.static(range(L))])
        for l in ti.static(range(L)):
            reach[l] = ti.select(
                (ti.abs(xi[l]) <= k.exi) & (ti.abs(eta[l]) <= k.eeta)
                & (ti.abs(dph[l]) <= k.ephi) & (ti.abs(dv[l]) <= k.ev), 1, 0)
        return reach

    @ti.func
    def goal_distance(f0, f1, f2, f3):
        """``features.goal_distance``: the squared norm of the normalised deviations."""
        return f0 * f0 + f1 * f1 + f2 * f2 + f3 * f3

    @ti.func
    def swept_margin(dphi, disp, rc):
        """``collision.swept_margin``: the chord test's margin for heading change ``dphi`` and L1
        displacement ``disp`` (the lane's plus the fastest point's)."""
        return (dphi * dphi * (rc + disp) + 2.0 * ti.abs(dphi) * disp) * 0.125

    @ti.func
    def group_box(x, y, xp, yp, mg, dps, active):
        """The group filter's box of the active lanes' positions at h and h + 1, and their largest
        swept margin and heading change (exact prefilter, docs/collision-grid.md)."""
        bx0, bx1, by0, by1 = 1e30, -1e30, 1e30, -1e30
        mgmax, dpmax = 0.0, 0.0
        for l in ti.static(range(L)):
            if active[l]:
                bx0 = ti.min(bx0, ti.min(x[l], xp[l]))
                bx1 = ti.max(bx1, ti.max(x[l], xp[l]))
                by0 = ti.min(by0, ti.min(y[l], yp[l]))
                by1 = ti.max(by1, ti.max(y[l], yp[l]))
                mgmax = ti.max(mgmax, mg[l])
                dpmax = ti.max(dpmax, ti.abs(dps[l]))
        return bx0, bx1, by0, by1, mgmax, dpmax

    @ti.func
    def first_lane(active):
        """The first active lane (``L`` if none)."""
        lfirst = L
        for l in ti.static(range(L)):
            if active[l]:
                lfirst = ti.min(lfirst, l)
        return lfirst

    @ti.func
    def lane_boxes(k: ti.template(), x, y, xp, yp, dps, bx0, bx1, by0, by1, mg):
        """Each lane's box at h and h + 1 grown by its reach E (every point outside it is farther
        than the lane's chassis can reach; a lane that turns fast takes every point), and the
        slack ``slg`` of its grid query (docs/collision-grid.md)."""
        lx0 = ti.min(x, xp)
        lx1 = ti.max(x, xp)
        ly0 = ti.min(y, yp)
        ly1 = ti.max(y, yp)
        dpl = ti.abs(dps)
        # 1 / (1 - 2 d) <= these chords of the convex function on [0, 1/4], [1/4, 0.45]
        fdp = ti.select(dpl <= 0.25, 1.0 + 4.0 * dpl, 2.0 + 40.0 * (dpl - 0.25))
        bigg = (ti.abs(bx0) + ti.abs(bx1) + ti.abs(by0) + ti.abs(by1) + ti.abs(k.gx0)
                + ti.abs(k.gy0) + ti.abs(k.mx0) + ti.abs(k.my0))
        slg = GRID_ABS + 2.0 * GRID_POS_REL * bigg
        ee = ((k.rc + INFL * mg + FILTER_SLACK + dpl * ((lx1 - lx0) + (ly1 - ly0) + k.dmv))
              * fdp * (1.0 + GRID_REL) + slg)
        full = ti.Vector([0 for _ in ti.static(range(L))])
        for l in ti.static(range(L)):
            full[l] = ti.select((dpl[l] < GRID_DPMAX) & (ee[l] < 1e20), 0, 1)
        # a lane that turns fast takes every point
        fbx0 = ti.select(full == 1, -3e38, lx0 - ee)
        fbx1 = ti.select(full == 1, 3e38, lx1 + ee)
        fby0 = ti.select(full == 1, -3e38, ly0 - ee)
        fby1 = ti.select(full == 1, 3e38, ly1 + ee)
        return fbx0, fbx1, fby0, fby1, slg

    @ti.func
    def grid_cells(k: ti.template(), fbx0, fbx1, fby0, fby1, slg, cx0: ti.template(),
                   cx1: ti.template(), cy0: ti.template(), cy1: ti.template(), mcx0: ti.template(),
                   mcx1: ti.template(), mcy0: ti.template(), mcy1: ti.template()):
        """The cells of the point grid (c*: static points) and of this step's window of moving
        points (mc*) that hold each lane's box, in place (where there is a grid)."""
        if k.gic > 0.0:
            for l in ti.static(range(L)):
                cx0[l] = grid_cell(fbx0[l] - slg, k.gx0, k.gic, k.gnx)
                cx1[l] = grid_cell(fbx1[l] + slg, k.gx0, k.gic, k.gnx)
                cy0[l] = grid_cell(fby0[l] - slg, k.gy0, k.gic, k.gny)
                cy1[l] = grid_cell(fby1[l] + slg, k.gy0, k.gic, k.gny)
        if k.mic > 0.0:
            for l in ti.static(range(L)):
                mcx0[l] = grid_cell(fbx0[l] - k.mext - slg, k.mx0, k.mic, k.mnx)
                mcx1[l] = grid_cell(fbx1[l] + k.mext + slg, k.mx0, k.mic, k.mnx)
                mcy0[l] = grid_cell(fby0[l] - k.mext - slg, k.my0, k.mic, k.mny)
                mcy1[l] = grid_cell(fby1[l] + k.mext + slg, k.my0, k.mic, k.mny)

    @ti.func
    def union_cells(k: ti.template(), active, lfirst, usegrid, cx0: ti.template(),
                    cx1: ti.template(), cy0: ti.template(), cy1: ti.template(),
                    mcx0: ti.template(), mcx1: ti.template(), mcy0: ti.template(),
                    mcy1: ti.template()):
        """Where the lanes' boxes overlap (their cells' areas add up to more than the cells of the
        box around them all), the first active lane scans that box once instead, checking each
        point held by any lane's box: the same points, each once.  Returns whether it does, for
        the static (``su``) and the moving points (``mu``); the cells are changed in place."""
        ux0, ux1, uy0, uy1, sa = k.gnx, -1, k.gny, -1, 0
        mux0, mux1, muy0, muy1, ma = k.mnx, -1, k.mny, -1, 0
        for l in ti.static(range(L)):
            if active[l]:
                ux0 = ti.min(ux0, cx0[l])
                ux1 = ti.max(ux1, cx1[l])
                uy0 = ti.min(uy0, cy0[l])
                uy1 = ti.max(uy1, cy1[l])
                sa += (cx1[l] - cx0[l] + 1) * (cy1[l] - cy0[l] + 1)
                mux0 = ti.min(mux0, mcx0[l])
                mux1 = ti.max(mux1, mcx1[l])
                muy0 = ti.min(muy0, mcy0[l])
                muy1 = ti.max(muy1, mcy1[l])
                ma += (mcx1[l] - mcx0[l] + 1) * (mcy1[l] - mcy0[l] + 1)
        su = usegrid & ((ux1 - ux0 + 1) * (uy1 - uy0 + 1) <= sa)
        mu = (k.mic > 0.0) & ((mux1 - mux0 + 1) * (muy1 - muy0 + 1) <= ma)
        if su | (not usegrid):
            cx0[lfirst] = ux0
            cx1[lfirst] = ux1
            cy0[lfirst] = uy0
            cy1[lfirst] = uy1
        if mu:
            mcx0[lfirst] = mux0
            mcx1[lfirst] = mux1
            mcy0[lfirst] = muy0
            mcy1[lfirst] = muy1
        return su, mu

    @ti.func
    def point_hits(c, s, x, y, ox, oy):
        """``collision.collides``: 1 where the point (ox, oy) is strictly inside the chassis at
        the lane's pose (x, y) with heading (c, s) = (cos, sin) phi; also the point in the lanes'
        vehicle frames (lx, ly)."""
        dx = ox - x
        dy = oy - y
        lx, ly = body_frame(c, s, dx, dy)
        inside = ti.Vector([1 for _ in ti.static(range(L))])
        for k in ti.static(range(len(HP))):
            for l in ti.static(range(L)):
                inside[l] &= ti.select(HP[k][0] * lx[l] + HP[k][1] * ly[l] < HP[k][2], 1, 0)
        return inside, lx, ly

    @ti.func
    def swept_hits(cp, sp, xp, yp, oxa, oya, lx, ly, mg, open_):
        """``collision.collides_swept``'s chord test: 1 where a lane of ``open_`` (active, not yet
        hit) meets the point between the pose (and point position (oxa, oya)) at h and those at
        h + 1 (the point at (lx, ly) in the lane's frame, :func:`point_hits`), against the chassis
        inflated by the margin ``mg``: first the cheap rejection (both ends outside the same
        inflated half-plane), then the Cyrus-Beck clip."""
        dx0 = oxa - xp
        dy0 = oya - yp
        lx0, ly0 = body_frame(cp, sp, dx0, dy0)
        rej = ti.Vector([0 for _ in ti.static(range(L))])
        for k in ti.static(range(len(HP))):
            for l in ti.static(range(L)):
                e0 = HP[k][0] * lx0[l] + HP[k][1] * ly0[l] - HP[k][2]
                e1 = HP[k][0] * lx[l] + HP[k][1] * ly[l] - HP[k][2]
                rej[l] |= ti.select((e0 >= mg[l]) & (e1 >= mg[l]), 1, 0)
        need = (1 - rej) & open_
        chord = ti.Vector([0 for _ in ti.static(range(L))])
        if need.sum() > 0:
            lo = ti.Vector([0.0 for _ in ti.static(range(L))])
            hi = ti.Vector([1.0 for _ in ti.static(range(L))])
            for k in ti.static(range(len(HP))):
                for l in ti.static(range(L)):
                    e0 = HP[k][0] * lx0[l] + HP[k][1] * ly0[l] - HP[k][2]
                    e1 = HP[k][0] * lx[l] + HP[k][1] * ly[l] - HP[k][2]
                    num = mg[l] - e0
                    den = e1 - e0
                    r = num / ti.select(den == 0.0, 1.0, den)
                    hi[l] = ti.select(den > 0.0, ti.min(hi[l], r), hi[l])
                    lo[l] = ti.select(den < 0.0, ti.max(lo[l], r), lo[l])
                    lo[l] = ti.select((den == 0.0) & (num <= 0.0), 2.0, lo[l])
            for l in ti.static(range(L)):
                chord[l] = ti.select((need[l] == 1) & (lo[l] < hi[l]), 1, 0)
        return chord

    @ti.func
    def collides(k: ti.template(), obsv: ti.template(), cells: ti.template(), h, x, y, c, s,
                 xp, yp, cp, sp, dps, active):
        """``collision.collides`` (``swept``: ``collides_swept``) of the active lanes against the
        points at h + 1 (and h): 1 where a lane collides.  Only the points near a lane are
        checked, each once (the group filter and the point grid, an exact prefilter:
        docs/collision-grid.md)."""
        tt = k.ts * ti.cast(h + 1, ti.f32)
        tt0 = k.ts * ti.cast(h, ti.f32)
        dsp = ti.abs(x - xp) + ti.abs(y - yp) + k.dmv
        mg = swept_margin(dps, dsp, k.rc)
        # group filter (exact, conservative): the box of the active lanes' positions at h and
        # h + 1; a point whose path stays farther from it than the chassis radius plus the
        # (corner-inflated) margin plus the chord's rotation error |dphi| |P_1| cannot touch any
        # lane, so its per-lane checks are skipped
        bx0, bx1, by0, by1, mgmax, dpmax = group_box(x, y, xp, yp, mg, dps, active)
        reach_r = k.rc + INFL * mgmax + FILTER_SLACK
        # the point grid (nnsample.world.collision.point_grid): each active lane's box at h and
        # h + 1 grown by its reach E (fb*) and the grid cells that hold it (c*: static points,
        # mc*: this step's window of moving points); a point outside every box cannot touch an
        # active lane, one inside is checked once, by the first lane whose box holds it.  Without
        # a grid (gic = 0: few static points) the first active lane checks every static point;
        # without windows (mic = 0), every moving point
        lact = active
        lfirst = first_lane(active)
        fbx0 = ti.Vector([0.0 for _ in ti.static(range(L))])
        fbx1 = ti.Vector([0.0 for _ in ti.static(range(L))])
        fby0 = ti.Vector([0.0 for _ in ti.static(range(L))])
        fby1 = ti.Vector([0.0 for _ in ti.static(range(L))])
        cx0 = ti.Vector([0 for _ in ti.static(range(L))])
        cx1 = ti.Vector([k.gnx - 1 for _ in ti.static(range(L))])
        cy0 = ti.Vector([0 for _ in ti.static(range(L))])
        cy1 = ti.Vector([k.gny - 1 for _ in ti.static(range(L))])
        mcx0 = ti.Vector([0 for _ in ti.static(range(L))])
        mcx1 = ti.Vector([0 for _ in ti.static(range(L))])
        mcy0 = ti.Vector([0 for _ in ti.static(range(L))])
        mcy1 = ti.Vector([0 for _ in ti.static(range(L))])
        if (k.gic > 0.0) | (k.mic > 0.0):  # the lanes' boxes
            fbx0, fbx1, fby0, fby1, slg = lane_boxes(k, x, y, xp, yp, dps, bx0, bx1, by0, by1, mg)
            grid_cells(k, fbx0, fbx1, fby0, fby1, slg, cx0, cx1, cy0, cy1, mcx0, mcx1, mcy0, mcy1)
        usegrid = k.gic > 0.0
        su, mu = union_cells(k, active, lfirst, usegrid, cx0, cx1, cy0, cy1, mcx0, mcx1, mcy0,
                             mcy1)
        nmov = k.nmov
        mic = k.mic
        mnx = k.mnx
        wcell = k.moff + (h // k.mwin) * mnx * k.mny  # this step's window of moving points
        hit = ti.Vector([0 for _ in ti.static(range(L))])
        for lq in range(L):
            # the rows of moving points (their window's cells; without windows, all of them for
            # the first active lane), then the rows of static points (without a grid, all of them
            # for the first active lane)
            isfirst = lq == lfirst
            nrm = ti.select(mic > 0.0, ti.select(mu & (not isfirst), 0, mcy1[lq] - mcy0[lq] + 1),
                            ti.select(isfirst, 1, 0))
            nrs = ti.select((usegrid & (not su)) | isfirst, cy1[lq] - cy0[lq] + 1, 0)
            for rr in range(ti.select(lact[lq] == 1, nrm + nrs, 0)):
                jlo = 0
                jhi = nmov
                viaidx = 0
                if rr < nrm:
                    if mic > 0.0:
                        rowc = wcell + (mcy0[lq] + rr) * mnx
                        jlo = cells[rowc + mcx0[lq]]
                        jhi = cells[rowc + mcx1[lq] + 1]
                        viaidx = 1
                else:
                    rowc = (cy0[lq] + rr - nrm) * k.gnx
                    jlo = cells[rowc + cx0[lq]]
                    jhi = cells[rowc + cx1[lq] + 1]
                for jj in range(jlo, jhi):
                    j = jj
                    if viaidx:
                        j = cells[k.ioff + jj]
                    ox = obsv[j, 0] + tt * obsv[j, 2]
                    oy = obsv[j, 1] + tt * obsv[j, 3]
                    oxa = obsv[j, 0] + tt0 * obsv[j, 2]
                    oya = obsv[j, 1] + tt0 * obsv[j, 3]
                    # a static point's position, a moving point's box of its two positions
                    px0 = ti.min(ox, oxa)
                    px1 = ti.max(ox, oxa)
                    py0 = ti.min(oy, oya)
                    py1 = ti.max(oy, oya)
                    unio = ti.select(j >= nmov, su, mu)
                    if ((j >= nmov) & usegrid) | ((j < nmov) & (mic > 0.0)):
                        # held by this lane's box and no earlier lane's (by any lane's box when
                        # scanning the box around them all)
                        own = 0
                        dup = 0
                        for l2 in ti.static(range(L)):
                            c2 = ti.select((lact[l2] == 1) & (px1 >= fbx0[l2]) & (px0 <= fbx1[l2])
                                           & (py1 >= fby0[l2]) & (py0 <= fby1[l2]), 1, 0)
                            own |= ti.select(unio | (l2 == lq), c2, 0)
                            dup |= ti.select((not unio) & (l2 < lq), c2, 0)
                        if (own == 0) | (dup == 1):
                            continue
                    dinf = ti.max(ti.max(bx0 - ti.max(ox, oxa), ti.min(ox, oxa) - bx1),
                                  ti.max(by0 - ti.max(oy, oya), ti.min(oy, oya) - by1))
                    dfar = ti.max(ti.abs(ox - bx0), ti.abs(ox - bx1)) + ti.max(ti.abs(oy - by0),
                                                                             ti.abs(oy - by1))
                    if dinf > reach_r + dpmax * dfar:
                        continue
                    inside, lx, ly = point_hits(c, s, x, y, ox, oy)
                    hit |= inside
                    if ti.static(SWEPT):
                        # the chord from the pose (and point) at h to those at h + 1, against the
                        # chassis inflated by mg
                        hit |= swept_hits(cp, sp, xp, yp, oxa, oya, lx, ly, mg, (1 - hit) & active)
        return hit

    @ti.func
    def virtual_velocity(k: ti.template(), dxg, dyg, dv):
        """``rollout.virtual_velocity``: 1 where |v_goal - v| > eps_v + kappa d (d the planar
        distance to the goal), discarded like a collision."""
        out = ti.Vector([0 for _ in ti.static(range(L))])
        for l in ti.static(range(L)):
            dgl = ti.sqrt(dxg[l] * dxg[l] + dyg[l] * dyg[l])
            out[l] = ti.select(ti.abs(dv[l]) > k.ev + k.kvv * dgl, 1, 0)
        return out

    @ti.func
    def speed_bounds(k: ti.template(), v):
        """``rollout.speed_bounds``: 1 where the speed is outside the bounds (when they are on),
        discarded at the last step within them."""
        vbh = ti.Vector([0 for _ in ti.static(range(L))])
        if k.vbon:
            for l in ti.static(range(L)):
                vbh[l] = ti.select((v[l] < k.vlo) | (v[l] > k.vhi), 1, 0)
        return vbh

    @ti.func
    def record_start(traj: ti.template(), idx, valid, x, y, ph, v):
        """(``record``) the start state of the valid lanes."""
        for l in ti.static(range(L)):
            if valid[l]:
                traj[idx[l], 0, 0] = x[l]
                traj[idx[l], 0, 1] = y[l]
                traj[idx[l], 0, 2] = ph[l]
                traj[idx[l], 0, 3] = v[l]

    @ti.func
    def record_step(traj: ti.template(), ctrl: ti.template(), idx, active, h, x, y, ph, v, a0, a1):
        """(``record``) the state after step h and its controls, of the active lanes."""
        for l in ti.static(range(L)):
            if active[l]:
                traj[idx[l], h + 1, 0] = x[l]
                traj[idx[l], h + 1, 1] = y[l]
                traj[idx[l], h + 1, 2] = ph[l]
                traj[idx[l], h + 1, 3] = v[l]
                ctrl[idx[l], h, 0] = a0[l]
                ctrl[idx[l], h, 1] = a1[l]

    @ti.func
    def update_status(h, active, hit, vbh, reach, dist, st, val, nstep):
        """``rollout.update_status`` after step h: an active lane that collided (or left the
        speed bounds, ``vbh``: at step h) stops COLLIDED, one that reached stops REACHED, the
        others keep their least distance; returns (status, value, steps, active)."""
        for l in ti.static(range(L)):
            act_l = active[l]
            nstep[l] += act_l
            out_l = hit[l] | vbh[l]
            new_hit = act_l & out_l
            new_reach = act_l & (1 - out_l) & reach[l]
            cont = act_l & (1 - out_l) & (1 - reach[l])
            st[l] = ti.select(new_hit == 1, COLLIDED, ti.select(new_reach == 1, REACHED, st[l]))
            val[l] = ti.select(new_hit | new_reach == 1, ti.cast(h + 1 - vbh[l], ti.f32),
                               ti.select(cont == 1, ti.min(val[l], dist[l]), val[l]))
            active[l] = cont
        return st, val, nstep, active

    @ti.func
    def speed_sum_bound(va, vgb, m, du):
        """``rollout.speed_sum_bound``: the sum of the speed tent over the ``m`` steps left."""
        kk = ti.min(ti.max(ti.ceil((vgb - va + du * m) / (2.0 * du)), 0.0), m)
        rr = m - kk
        return kk * va + du * kk * (kk - 1.0) * 0.5 + rr * vgb + du * rr * (rr + 1.0) * 0.5

    @ti.func
    def cannot_reach(k: ti.template(), m, dxg, dyg, dph, dv, v):
        """``rollout.cannot_reach``: 1 where the goal cannot be reached in the ``m`` steps left
        (the exact pruning bound: position, heading and speed out of reach)."""
        sv = speed_sum_bound(ti.abs(v), k.vgb, m, k.du)
        cover = k.ts * k.secb * sv * k.grow + PRUNE_MARGIN_ABS + k.rtol
        turn = k.ts * k.tdmax / k.wb * sv * k.grow + PRUNE_MARGIN_ABS + k.ephi
        dvmax = m * k.ts * k.amax * k.grow + PRUNE_MARGIN_ABS + k.ev
        dead = ti.Vector([0 for _ in ti.static(range(L))])
        for l in ti.static(range(L)):
            dead[l] = ti.select((dxg[l] * dxg[l] + dyg[l] * dyg[l] > cover[l] * cover[l])
                                | (ti.abs(dph[l]) > turn[l]) | (ti.abs(dv[l]) > dvmax), 1, 0)
        return dead

    @ti.func
    def cannot_win(k: ti.template(), h, plen, x, y, dxg, dyg, dph, dv, v, active):
        """``rollout.cannot_win``: 1 where an active lane after step h can no longer beat the
        incumbent (``k.lpr``): its path length, with the straight line to the goal's tolerance
        still to go, already rounds to the incumbent's length code or more, and it cannot reach
        before the incumbent's bin (``cannot_reach`` in the steps left before ``k.bq``)."""
        slack = LB_ABS + LB_POS * (ti.abs(x) + ti.abs(y) + ti.abs(k.xg) + ti.abs(k.yg))
        dgl = ti.sqrt(dxg * dxg + dyg * dyg)
        lb = plen + ti.max((dgl - k.rtol) * (1.0 - LB_REL) - slack, 0.0)
        longer = ti.Vector([0 for _ in ti.static(range(L))])
        for l in ti.static(range(L)):
            longer[l] = ti.select((active[l] == 1) & (lb[l] * k.lscale >= k.lqinc), 1, 0)
        # the steps left to reach before the incumbent's bin; the tent is evaluated for every lane,
        # without branches: nested lane-sum branches here cost 5 s of compile (15.7 against 10 s)
        me = k.bq - (h + 2)
        dead = cannot_reach(k, ti.cast(ti.max(me, 0), ti.f32), dxg, dyg, dph, dv, v)
        return longer & ti.select(me > 0, dead, 1)

    @ti.func
    def pack_key(k: ti.template(), sl, vl, pl, i):
        """``rollout.pack_key`` of one candidate: status ``sl``, value ``vl``, path length ``pl``,
        index ``i``."""
        vcode = ti.i64(0)
        if sl == REACHED:
            vcode = ti.cast(vl, ti.i64) // ti.cast(k.rank, ti.i64)
            if k.lscale > 0.0:
                lq = ti.min(ti.cast(pl * k.lscale, ti.i64), ti.i64(LEN_MAX))
                vcode = (vcode << LEN_BITS) | lq
        elif sl == FREE:
            vcode = ti.cast(ti.bit_cast(vl, ti.i32), ti.i64)
        elif sl == COLLIDED:
            vcode = ti.i64(COLLIDED_BASE) - ti.cast(vl, ti.i64)
        return (ti.cast(sl, ti.i64) << 60) | (vcode << INDEX_BITS) | ti.cast(i, ti.i64)

    return Stages(group, incumbent, load_w, forward, rate_limit_steering, step, deviations,
                  features, within_tolerance, goal_distance, swept_margin, group_box, first_lane, lane_boxes,
                  grid_cells, union_cells, point_hits, swept_hits, collides, virtual_velocity,
                  speed_bounds, record_start, record_step, update_status, speed_sum_bound,
                  cannot_reach, cannot_win, pack_key, L, P)
