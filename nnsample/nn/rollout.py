"""NumPy twin of the rollout kernel: the readable specification of one TSHC batch.

For every candidate theta, starting from the measured state ``z_t`` and the last applied steering
``a_{t-1}[0]``, simulate ``h = 0 .. H-1``::

    s_h      = features(z_h, goal, a_{h-1}[0])             eq. (2)
    o        = X(s_h, theta)                               tanh MLP
    a_h[0]   = clip(o[0], a_{h-1}[0] - r, a_{h-1}[0] + r)   steering-rate limit, r = 0.05
    a_h[1]   = o[1]
    z_{h+1}  = f(z_h, a_h)                                 forward Euler
    check z_{h+1}: collision with the points extrapolated to h+1  -> stop, COLLIDED at h+1
                   (collision="swept", the default: also between z_h and z_{h+1},
                   :func:`nnsample.world.collision.collides_swept`; "samples": eq. (3) at h+1 only)
                   (safety_margin_m > 0: against the chassis inflated by it)
                   (v_virtual > 0: the virtual velocity constraint, as a collision)
                   (v_bounds: speed outside them -> COLLIDED at h, see below)
                   goal within all four tolerances               -> stop, REACHED at h+1
                   keep min_h sum_k (dev_k / D_k)^2              (the distance of FREE rollouts)

The start pose (h = 0) is checked for collision too: if it collides, every candidate does.

The rollout kernel (:func:`nnsample.nn.kernels.build`) runs the same loop, one lane vector of
candidates at a time, as ``@ti.func`` stages named after this twin's steps
(:func:`nnsample.nn.kernels.make_stages`; compared stage by stage in
``tests/test_kernel_stages.py``)::

    kernel stage          twin step
    group                 vp, tol, norm and the options (kernel_params' prm)
    deviations            nnsample.world.features.deviations
    features              features
    forward               nnsample.nn.network.forward
    rate_limit_steering   nnsample.world.model.rate_limit_steering
    step                  nnsample.world.model.step, and path_length
    within_tolerance      nnsample.world.features.within_tolerance
    goal_distance         nnsample.world.features.goal_distance
    collides              nnsample.world.collision.collides / collides_swept, of which
      swept_margin          nnsample.world.collision.swept_margin
      point_hits            nnsample.world.collision.collides (one point, every lane)
      swept_hits            nnsample.world.collision.collides_swept's chord test
      group_box, first_lane, lane_boxes, grid_cells, union_cells
                            (none: the exact prefilter, docs/collision-grid.md)
    virtual_velocity      virtual_velocity
    speed_bounds          speed_bounds
    record_start/_step    record=True: traj, ctrl
    update_status         update_status
    cannot_reach          cannot_reach (with speed_sum_bound)
    incumbent             incumbent_length (group: the length bound's constants)
    cannot_win            cannot_win (incumbent_key; with cannot_reach)
    pack_key              pack_key

Ranking (lexicographic, the paper's sparse-reward principle): REACHED < FREE < COLLIDED; among
REACHED the earlier step wins, among FREE the smaller distance, among COLLIDED the later
collision; ties go to the lower candidate index (the incumbent is index 0).  The key packs this
into one int64 so that ``argmin`` (or an atomic min on the device) selects the winner exactly:
``status << 60 | value << 24 | index``.

The rank among REACHED candidates is ``reach step // reach_quantum`` (:func:`pack_key`): the
earliest arrival (1), every arrival alike (``reach_rank="any"``), or arrivals in bins of steps
(``"binned"``); the study of notebook 18 measures them.  Within a rank, ``reach_tie="length"``
ranks arrivals by their path length in units of ``length_quantum`` (m): of the candidates that
arrive equally early, the one with the shortest path, paths within one unit alike (then the
index); ``"index"`` leaves the tie to the index.

The deviations (features and the tolerance check) are taken in the predicted vehicle's frame at
each step (``feature_frame="predicted"``, the default) or in the vehicle's frame at the start of
the rollout, fixed over the horizon (``"start"``); the paper's "EV-aligned coordinate system"
allows both readings.

The virtual velocity constraint (``v_virtual = kappa > 0``, off by default) discards a
candidate, like a collision at that step, once ``|v_goal - v| > eps_v + kappa d`` with ``d`` its
planar distance to the goal: near the setpoint the speed must approach the goal speed.

Speed bounds (``v_bounds = (v_lo, v_hi)``, off by default) discard a candidate once its speed
``v_{h+1}`` leaves ``[v_lo + VB_MARGIN, v_hi - VB_MARGIN]``; it ranks as COLLIDED at step
``h``, its last step within the bounds, so the fallback's latest-colliding candidate never has a
first control that leaves them (when every candidate leaves them at once, the plan's collision
step is 0 and the closed loop holds the steering and brakes).  ``VB_MARGIN`` (1 mm/s) keeps the
float64 plant, which applies a control the float32 rollout planned, within the bounds too.

Exact early termination (``bound``): when the incumbent reached at step k*, no candidate can beat
it unless it reaches at a step < k*, so candidates run at most ``bound = k* - 1`` steps and stop
as PRUNED (ranked last) as soon as they can no longer reach the goal in the steps left: the
position, speed and heading that can still be covered are bounded conservatively from the
speeds reachable from now and back from the goal speed (see :func:`cannot_reach`).  PRUNED
candidates lose to the incumbent by construction, so the winner is the same as without early
termination.  Under ``reach_tie="length"`` the bound is the end of the incumbent's bin; given the
incumbent's key (``incumbent_key``: REACHED, at a lower index) a candidate is also pruned once
its path so far plus the straight line to the goal's tolerance already rounds to the incumbent's
length code or more and it cannot reach in an earlier bin (:func:`cannot_win`): at best it ties
the incumbent, and ties go to the lower index.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nnsample.nn import network
from nnsample.world.collision import (
    checked_chassis,
    collides,
    collides_swept,
    extrapolate,
)
from nnsample.world.features import (
    Normalisation,
    Tolerances,
    deviations,
    goal_distance,
    within_tolerance,
)
from nnsample.world.model import VehicleParams, rate_limit_steering, step

REACHED, FREE, COLLIDED, PRUNED = 0, 1, 2, 3
STATUS_NAMES = {REACHED: "reached", FREE: "free", COLLIDED: "collided", PRUNED: "pruned"}
INDEX_BITS = 24
COLLIDED_BASE = 1 << 20
PRUNE_MARGIN_REL = 1e-3
PRUNE_MARGIN_ABS = 1e-3
COLLISION_CHECKS = ("swept", "samples")
FEATURE_FRAMES = ("predicted", "start")
ANY_QUANTUM = 1 << 20  # a reach-step quantum beyond any horizon: every arrival ties
VB_MARGIN = 1e-3  # m/s: the speed bounds are checked this much inside (module docstring)
REACH_TIES = ("index", "length")
LEN_BITS = 20  # reach_tie="length": the path length's bits below the arrival rank in the key
LEN_MAX = (1 << LEN_BITS) - 1  # path lengths of more units tie
# cannot_win's slack (rollout.cannot_win): relative, absolute (m) and per metre of coordinates
LB_REL, LB_ABS, LB_POS = 1e-3, 1e-2, 5e-5


def pack_key(status: np.ndarray, value: np.ndarray, index: np.ndarray,
             reach_quantum: int = 1, length: np.ndarray | None = None,
             length_quantum: float = 0.01) -> np.ndarray:
    """int64 ranking key: smaller is better; exact lexicographic order with index tie-break
    (kernel stage ``pack_key``, one candidate at a time).

    REACHED candidates rank by ``reach step // reach_quantum``: 1 is the earliest arrival,
    :data:`ANY_QUANTUM` makes every REACHED candidate tie (the sparse reading: reaching is all
    that counts, so the lowest index wins), and ``q`` in between ranks arrivals in bins of ``q``
    steps.  ``length`` (``reach_tie="length"``): the path lengths, which rank arrivals of equal
    rank (the key's :data:`LEN_BITS` bits below the rank, in units of ``length_quantum`` m)."""
    status = np.asarray(status, dtype=np.int64)
    value = np.asarray(value)
    vcode = np.zeros(np.broadcast(status, value).shape, dtype=np.int64)
    steps = np.asarray(np.rint(value), dtype=np.int64) if value.dtype.kind == "f" else value
    fbits = np.asarray(value, dtype=np.float32).view(np.int32).astype(np.int64)
    rank = steps // int(reach_quantum)
    if length is not None:
        length = np.asarray(length)  # float32 lengths are scaled in float32, as on the device
        scale = np.float32(1.0 / length_quantum) if length.dtype == np.float32 else 1.0 / length_quantum
        lq = np.minimum(np.floor(length * scale), LEN_MAX)
        rank = (rank << LEN_BITS) | lq.astype(np.int64)
    vcode = np.where(status == REACHED, rank, vcode)
    vcode = np.where(status == FREE, fbits, vcode)
    vcode = np.where(status == COLLIDED, COLLIDED_BASE - steps, vcode)
    return (status << 60) | (vcode << INDEX_BITS) | np.asarray(index, dtype=np.int64)


def cannot_reach(
    dxy2: np.ndarray, dev: np.ndarray, v: np.ndarray, m: np.ndarray, vp: VehicleParams,
    tol: Tolerances, ts: float,
) -> np.ndarray:
    """Conservative test: the goal cannot be reached within ``m`` more steps (kernel stage
    ``cannot_reach``).

    Over ``m`` steps the speed changes by at most ``m T u_max`` (``u_max = max|u_v|``), the CoG
    moves at most ``T sec(beta_max) S`` and the heading turns at most ``T tan(delta_max) / L S``,
    where ``S`` bounds the sum of the speeds ``|v_k|`` used by the steps before the reach
    (:func:`speed_sum_bound`).  Margins (relative 1e-3, absolute 1e-3) cover float32 rounding, so
    the test never prunes a candidate that would have reached.
    """
    amax = max(abs(vp.uv_min), vp.uv_max)
    s = speed_sum_bound(np.abs(v), np.abs(v + dev[..., 3]) + tol.v, m, ts * amax)
    grow = 1.0 + PRUNE_MARGIN_REL
    r_tol = np.hypot(tol.xi, tol.eta)
    cover = ts * vp.max_sec_beta * s * grow + PRUNE_MARGIN_ABS + r_tol
    turn = ts * np.tan(vp.delta_max) / vp.wheelbase * s * grow + PRUNE_MARGIN_ABS + tol.phi
    dvmax = m * ts * amax * grow + PRUNE_MARGIN_ABS + tol.v
    return (dxy2 > cover * cover) | (np.abs(dev[..., 2]) > turn) | (np.abs(dev[..., 3]) > dvmax)


def incumbent_length(key: int, reach_quantum: int, reach_tie: str = "length",
                     bounded: bool = True) -> tuple[bool, int, int]:
    """From the incumbent's key (:func:`pack_key`), what :func:`cannot_win` needs (kernel stage
    ``incumbent``, called by ``group``): whether the length bound is on (a ``bounded`` batch,
    arrivals of one bin ranked by path length, and the incumbent REACHED), the first step ``bq``
    of the incumbent's bin and its length code ``lq_inc``."""
    key = int(key)
    vcode = (key >> INDEX_BITS) & ((1 << (60 - INDEX_BITS)) - 1)
    on = bool(bounded) and reach_tie == "length" and (key >> 60) == REACHED
    return on, int(vcode >> LEN_BITS) * int(reach_quantum), int(vcode & LEN_MAX)


def cannot_win(
    dxy2: np.ndarray, dev: np.ndarray, z: np.ndarray, goal: np.ndarray, length: np.ndarray,
    h: int, bq: int, lq_inc: int, vp: VehicleParams, tol: Tolerances, ts: float,
    length_quantum: float,
) -> np.ndarray:
    """Exact test after step ``h``: the candidate (state ``z``, squared planar distance to the
    goal ``dxy2``, path length so far ``length``) can no longer beat a REACHED incumbent whose
    bin starts at step ``bq`` and whose length code is ``lq_inc`` (:func:`incumbent_length`;
    kernel stage ``cannot_win``).

    To reach, it must still come within ``r_tol = hypot(tol.xi, tol.eta)`` of the goal, so its
    final path length is at least ``lb = length + max((d - r_tol) (1 - LB_REL) - slack, 0)``,
    ``d`` the planar distance (the slack ``LB_ABS + LB_POS (|x| + |y| + |x_g| + |y_g|)`` covers
    the kernel's float32 positions and lengths).  Once ``lb`` rounds to ``lq_inc`` or more,
    reaching in the incumbent's bin at best ties it (and the incumbent's lower index wins), so it
    can win only by reaching before step ``bq``, within ``me = bq - (h + 2)`` more steps: ruled
    out when ``me <= 0`` or :func:`cannot_reach` in ``me`` steps."""
    z = np.asarray(z, dtype=float)
    r_tol = np.hypot(tol.xi, tol.eta)
    slack = LB_ABS + LB_POS * (np.abs(z[:, 0]) + np.abs(z[:, 1]) + abs(goal[0]) + abs(goal[1]))
    lb = length + np.maximum((np.sqrt(dxy2) - r_tol) * (1.0 - LB_REL) - slack, 0.0)
    longer = lb * (1.0 / length_quantum) >= lq_inc
    me = int(bq) - (int(h) + 2)  # the steps left to reach before the incumbent's bin
    if me <= 0:
        return longer
    return longer & cannot_reach(dxy2, dev, z[:, 3], me, vp, tol, ts)


def speed_sum_bound(a: np.ndarray, b: np.ndarray | float, m: int, du: float) -> np.ndarray:
    """Upper bound of ``sum_{k=0}^{m-1} |v_k|`` for a rollout that reaches the goal within ``m``
    more steps, with ``a = |v_0|`` now, ``b = |v_goal| + tol_v`` and ``du = T u_max`` (kernel
    stage ``speed_sum_bound``).

    The speed grows by at most ``du`` per step from now (``|v_k| <= a + k du``) and, since at the
    reach step ``j <= m`` the speed is within ``b`` of zero, ``|v_k| <= b + (j - k) du <= b +
    (m - k) du`` before it: each term is at most the *tent* ``min(a + k du, b + (m - k) du)``.
    The sum of the tent is the first ``K`` terms of the rising sequence plus the last ``m - K`` of
    the falling one, ``K`` the step where they cross; any ``K`` in ``[0, m]`` gives an upper
    bound (each term is one of the two), so float rounding of ``K`` cannot make it unsafe.  With
    ``K = m`` it is the plain ``m a + du m (m - 1) / 2``.
    """
    a = np.asarray(a, dtype=float)
    k = np.clip(np.ceil((b - a + du * m) / (2.0 * du)), 0.0, m)
    r = m - k
    return k * a + du * k * (k - 1.0) / 2.0 + r * b + du * r * (r + 1.0) / 2.0


def features(dev: np.ndarray, ap: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Eq. (2): the deviations normalised, and the last steering a[0] (kernel stage
    ``features``; :func:`nnsample.world.features.feature_vector` for one state)."""
    return np.concatenate([dev * scale, ap[:, None]], axis=1)


def path_length(z0: np.ndarray, z1: np.ndarray) -> np.ndarray:
    """The planar distance of each step from ``z0`` to ``z1`` (the kernel's ``step`` returns it
    as ``|v| T sec(beta)``, the same length)."""
    return np.hypot(z1[:, 0] - z0[:, 0], z1[:, 1] - z0[:, 1])


def virtual_velocity(z: np.ndarray, goal: np.ndarray, dev: np.ndarray, tol: Tolerances,
                     kappa: float) -> np.ndarray:
    """The virtual velocity constraint (kernel stage ``virtual_velocity``): True where
    ``|v_goal - v| > eps_v + kappa d``, ``d`` the planar distance to the goal."""
    dgoal = np.hypot(goal[0] - z[:, 0], goal[1] - z[:, 1])
    return np.abs(dev[:, 3]) > tol.v + kappa * dgoal


def speed_bounds(v: np.ndarray, v_bounds: tuple[float, float]) -> np.ndarray:
    """True where the speed leaves ``v_bounds`` (checked :data:`VB_MARGIN` inside; kernel stage
    ``speed_bounds``, whose bounds ``kernel_params`` moves inside by the same margin)."""
    return (v < v_bounds[0] + VB_MARGIN) | (v > v_bounds[1] - VB_MARGIN)


def update_status(status: np.ndarray, value: np.ndarray, active: np.ndarray, hit: np.ndarray,
                  out: np.ndarray, reach: np.ndarray, d: np.ndarray, h: int) -> np.ndarray:
    """After step ``h`` (kernel stage ``update_status``): an active candidate that collided
    (``hit``, which includes leaving the speed bounds, ``out``: ranked at step ``h``) stops
    COLLIDED, one that reached stops REACHED, the others keep their least distance ``d``.
    ``status`` and ``value`` change in place; returns the candidates still active."""
    new_hit = active & hit
    status[new_hit] = COLLIDED
    value[new_hit] = h + 1 - out[new_hit]
    new_reach = active & ~hit & reach
    status[new_reach] = REACHED
    value[new_reach] = h + 1
    cont = active & ~hit & ~reach
    value[cont] = np.minimum(value[cont], d[cont])
    return cont


@dataclass
class RolloutResult:
    status: np.ndarray  # (n,) int
    value: np.ndarray  # (n,) step (REACHED/COLLIDED) or min distance (FREE)
    steps: np.ndarray  # (n,) steps simulated
    key: np.ndarray  # (n,) int64 ranking keys
    traj: np.ndarray | None = None  # (n, H+1, 4) states; NaN after the rollout stopped
    ctrl: np.ndarray | None = None  # (n, H, 2) controls; NaN after the rollout stopped
    length: np.ndarray | None = None  # (n,) path length over the steps simulated


def rollout_numpy(
    theta: np.ndarray,
    z0: np.ndarray,
    a0_prev: float,
    goal: np.ndarray,
    obstacles: np.ndarray,
    layers: tuple[int, ...],
    horizon: int,
    vp: VehicleParams,
    ts: float,
    tol: Tolerances,
    norm: Normalisation,
    bound: int | None = None,
    first_index: int = 0,
    record: bool = False,
    reach_quantum: int = 1,
    collision: str = "swept",
    v_virtual: float = 0.0,
    feature_frame: str = "predicted",
    output: str = "tanh",
    v_bounds: tuple[float, float] | None = None,
    reach_tie: str = "index",
    length_quantum: float = 0.01,
    margin: float = 0.0,
    incumbent_key: int | None = None,
) -> RolloutResult:
    """Roll out every row of ``theta`` (n x |theta|); see the module docstring.  ``margin``
    (m): every collision check uses the chassis inflated by it
    (:func:`nnsample.world.collision.checked_chassis`, ``PlannerConfig.safety_margin_m``).
    ``incumbent_key``: the key of an incumbent at an index below ``first_index`` (the kernel's
    ``init_key`` under ``incumbent="compete"``); in a bounded batch with ``reach_tie="length"``
    and a REACHED incumbent, candidates that can no longer beat it are pruned too
    (:func:`cannot_win`)."""
    if collision not in COLLISION_CHECKS:
        raise ValueError(f"collision must be one of {COLLISION_CHECKS}, got {collision!r}")
    if feature_frame not in FEATURE_FRAMES:
        raise ValueError(f"feature_frame must be one of {FEATURE_FRAMES}, got {feature_frame!r}")
    if reach_tie not in REACH_TIES:
        raise ValueError(f"reach_tie must be one of {REACH_TIES}, got {reach_tie!r}")
    hp, radius = checked_chassis(vp.chassis, margin)
    theta = np.asarray(theta, dtype=np.float64)
    n = theta.shape[0]
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 4)
    rate = vp.rate_limit(ts)
    goal = np.asarray(goal, dtype=float)
    z = np.tile(np.asarray(z0, dtype=float), (n, 1))
    ap = np.full(n, float(a0_prev))
    status = np.full(n, FREE if bound is None else PRUNED)
    value = np.full(n, np.inf)
    steps = np.zeros(n, dtype=np.int64)
    length = np.zeros(n)
    active = np.ones(n, dtype=bool)
    last = horizon if bound is None else min(bound, horizon)
    lpr, bq, lq_inc = False, 0, 0  # the length bound against a reaching incumbent (cannot_win)
    if incumbent_key is not None:
        lpr, bq, lq_inc = incumbent_length(incumbent_key, reach_quantum, reach_tie,
                                           bound is not None)
    traj = ctrl = None
    if record:
        traj = np.full((n, horizon + 1, 4), np.nan)
        ctrl = np.full((n, horizon, 2), np.nan)
        traj[:, 0] = z
    if len(obstacles):
        hit0 = collides(z[0], extrapolate(obstacles, 0, ts), hp).any()
        if hit0:
            status[:] = COLLIDED
            value[:] = 0
            active[:] = False
    frame = None if feature_frame == "predicted" else float(np.asarray(z0, dtype=float)[2])
    dev = deviations(z, goal, frame)
    scale = np.array([1 / norm.xi, 1 / norm.eta, 1 / norm.phi, 1 / norm.v])
    for h in range(last):
        if not active.any():
            break
        s = features(dev, ap, scale)
        o = network.forward(s, theta, layers, output)
        a0 = rate_limit_steering(o[:, 0], ap, rate)
        a = np.stack([a0, o[:, 1]], 1)
        znew = step(z, a, vp, ts)
        zprev = z.copy()
        idx = np.nonzero(active)[0]
        z[idx] = znew[idx]
        ap[idx] = a0[idx]
        steps[idx] += 1
        length[idx] += path_length(zprev[idx], znew[idx])
        if record:
            traj[idx, h + 1] = z[idx]
            ctrl[idx, h] = a[idx]
        dev = deviations(z, goal, frame)
        if len(obstacles):
            pts = extrapolate(obstacles, h + 1, ts)
            if collision == "swept":
                pts0 = extrapolate(obstacles, h, ts)
                hit = collides_swept(zprev, z, pts0[None], pts[None], hp, radius).any(axis=1)
            else:
                hit = collides(z, pts[None], hp).any(axis=1)
        else:
            hit = np.zeros(n, dtype=bool)
        if v_virtual > 0.0:  # the virtual velocity constraint: discarded like a collision
            hit = hit | virtual_velocity(z, goal, dev, tol, v_virtual)
        out = np.zeros(n, dtype=bool)
        if v_bounds is not None:  # the speed bounds: discarded at the last step within them
            out = speed_bounds(z[:, 3], v_bounds)
            hit = hit | out
        reach = within_tolerance(dev, tol)
        d = goal_distance(dev, norm)
        active = update_status(status, value, active, hit, out, reach, d, h)
        if bound is not None:
            m = last - (h + 1)
            dxy2 = (goal[0] - z[:, 0]) ** 2 + (goal[1] - z[:, 1]) ** 2
            dead = active & cannot_reach(dxy2, dev, z[:, 3], m, vp, tol, ts)
            if lpr:  # the exact length bound against a reaching incumbent
                dead |= active & cannot_win(dxy2, dev, z, goal, length, h, bq, lq_inc, vp, tol,
                                            ts, length_quantum)
            status[dead] = PRUNED
            active &= ~dead
    if bound is not None:
        status[active] = PRUNED
    value = np.where(status == PRUNED, 0.0, value)
    keys = pack_key(status, value, first_index + np.arange(n), reach_quantum,
                    length if reach_tie == "length" else None, length_quantum)
    return RolloutResult(status, value, steps, keys, traj, ctrl, length)
