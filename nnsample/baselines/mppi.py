"""MPPI peer of the NN sampler (issue 6), on the maintained library ``pytorch-mppi`` (0.9.1).

The NN sampler draws 18 numbers per candidate (the parameters of NN-[5,2,2]); MPPI samples the
control sequence itself, 2 x H = 400 numbers per candidate.  This module puts MPPI behind the same
planning contract and closed loop as :func:`nnsample.closed_loop.simulate`:

* **plant and perception**: the closed loop applies ``a_t`` to :func:`nnsample.model.step` (float64
  forward Euler at ``T_s``), perceives ``scenario.perceive(z, t)``, switches waypoints with
  :func:`nnsample.features.reached` and stops at ``scenario.time_limit_s``; the ``.steps`` frame
  has exactly the columns and the final-row convention of the NN closed loop.
* **prediction model**: :func:`dynamics_torch` is the same bicycle in batched torch (tested equal
  to ``model.step``).  MPPI's control is ``u = [rho, a1] in [-1, 1]^2`` with ``rho`` the *steering
  rate* in units of the limit: ``a0_h = clip(a0_{h-1} + r rho_h, -1, 1)``, ``r = 0.05``, so every
  sample respects the steering-rate limit and the bounds by construction (the library clamps ``u``
  to ``[-1, 1]``).  The rollout state is ``[x, y, phi, v, a0]``.
* **obstacles**: the perceived 4-D points are extrapolated at constant velocity over the horizon
  once per control step (:func:`nnsample.collision.extrapolate`) and checked against the chassis
  half-planes at every ``h = 1 .. H`` (the strict inequality of eq. (3)) and, like the NN
  sampler's default ``collision="swept"``, between the samples too: the chord test of
  :func:`nnsample.collision.collides_swept`, here in batched torch (tested equal).
* **mission as a cost** (the NN sampler ranks lexicographically; MPPI needs a scalar):
  running cost ``w_goal d_h (1 - reached_h) + collision_penalty collided_h`` with
  ``d_h = sum_k (dev_k / D_k)^2`` the squared norm of the normalised EV-aligned deviations of the
  feature vector (:func:`nnsample.features.goal_distance`); ``reached`` is absorbing (a rollout that
  reached the active waypoint within the tolerances, collision-free, pays nothing after), and so is
  ``collided`` (every step after a collision pays the penalty, so earlier collisions cost more).
  The terminal cost is ``w_terminal d_H (1 - reached_H)``.  All of it is evaluated at once over
  the stored ``(K, H)`` rollouts (``_Model.terminal_cost``): the per-step dynamics are only the
  bicycle, which keeps the number of small torch calls per control step low.
* **what is applied**: MPPI's updated nominal ``U[0]``.  The nominal sequence is rolled out once
  more (``H`` extra rollout-steps); if it collides, the lowest-cost sampled sequence replaces it
  when that one is collision-free; when no sample is collision-free the NN loop's fallback is
  applied (hold the steering, brake to standstill) and the step is flagged, as in the NN loop.
  ``plan_status`` / ``plan_value`` / ``reached_in_prediction`` describe the applied sequence's
  rollout (reached: reach step; free: min distance over the horizon; collided: collision step).

Budgets (``budget=``): the NN sampler's nominal work per control step is
``n N_restarts H = 20480 x 15 x 200`` rollout-steps, i.e. MPPI with ``K = 307200`` samples of
``H = 200``.  On this 2-core CPU one MPPI control step costs about 40-55 ms of fixed
Python/torch overhead plus 30 microseconds per sample, 80 with 20 obstacle points
(:func:`calibrate` measures it; notebook 13 shows the table), so ``"equal-steps"`` is the largest
``K`` that the CPU could afford for the full measurement (:data:`EQUAL_STEPS_K`, stated in
``run.json``), and ``"equal-time"`` the ``K`` whose control step takes the NN sampler's measured
``tau_a`` on the same experiment on this machine (:data:`EQUAL_TIME_K`).  An ``int`` is used as
``K`` directly.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..closed_loop import SimResult, fallback_control, final_row, mission_step, step_row
from ..collision import chassis_radius, collides_swept, extrapolate, halfplanes, swept_margin
from ..features import Normalisation, Tolerances, wrap_angle
from ..mission import Scenario
from ..model import VehicleParams, rate_limit_steering, step
from ..paths import REPO
from ..validation import check_array

BUDGETS = ("equal-steps", "equal-time")
#: NN sampler's nominal rollout-steps per control step (paper: n N_restarts H).
NN_NOMINAL_K = 20480 * 15

# K for the named budgets, measured on this machine (2-core AMD EPYC, torch CPU, 1 thread, quiet;
# notebook 13 shows the calibration, data/mppi/calibration.csv):
# * equal-time, per experiment: the power of two whose MPPI control step costs nearest the NN
#   sampler's measured tau_a on the same experiment (paper hyperparameters, Taichi CPU,
#   `python -m nnsample bench closed-loop`, data/bench/closed_loop.csv);
# * equal-steps: the NN sampler's nominal n N_restarts = 307200 rollouts of H = 200 per step is
#   out of reach of this CPU (11-25 s per control step, extrapolated from the calibration's cost
#   per rollout-step at K = 8192); the largest K whose full protocol
#   (5 experiments x 10 seeds) fitted a session's CPU time.  Where it equals the equal-time K
#   (experiments 1 and 4), the two cells are one run, stored under equal-time
#   (:func:`storage_budget`).
EQUAL_TIME_K = {"exp1": 4096, "exp2-nn522": 2048, "exp4": 4096, "exp5-3wp": 2048,
                "exp5-2wp": 2048}
EQUAL_STEPS_K = 4096
QUICK_K = 256
STATUS_REACHED, STATUS_FREE, STATUS_COLLIDED = "reached", "free", "collided"


def _torch():
    try:
        import torch
    except ImportError as exc:  # pragma: no cover - optional extra
        raise ImportError("the MPPI baseline needs the 'mppi' extra: pip install "
                          "torch==2.13.0 pytorch-mppi==0.9.1") from exc
    return torch


@dataclass(frozen=True)
class MPPIConfig:
    """MPPI settings; ``lambda_`` and the noise were chosen by the sweep of notebook 13
    (experiments 1 and 5 only)."""

    K: int = 4096
    horizon: int = 200
    ts: float = 0.1
    lambda_: float = 1.0
    sigma_rate: float = 1.0  # std of rho (steering rate, units of the rate limit)
    sigma_a1: float = 0.5  # std of a[1]
    # the state cost must dominate MPPI's control-cost term lambda U' Sigma^-1 eps (order
    # lambda * 2 H per sequence); with w_goal = 1 it did not and MPPI drove off (notebook 13)
    w_goal: float = 100.0
    w_terminal: float = 1000.0
    collision_penalty: float = 1.0e5
    budget: str = "equal-time"
    threads: int = 1
    dtype: str = "float32"
    tolerances: Tolerances = field(default_factory=Tolerances)
    normalisation: Normalisation = field(default_factory=Normalisation)

    def __post_init__(self) -> None:
        for name in ("K", "horizon", "threads"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or int(v) <= 0:
                raise ValueError(f"MPPIConfig.{name} must be a positive integer, got {v!r}")
        for name in ("ts", "lambda_", "sigma_rate", "sigma_a1", "collision_penalty"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"MPPIConfig.{name} must be a positive finite number, got {v!r}")
        for name in ("w_goal", "w_terminal"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise ValueError(f"MPPIConfig.{name} must be a finite number >= 0, got {v!r}")
        if self.dtype not in ("float32", "float64"):
            raise ValueError(f"MPPIConfig.dtype must be 'float32' or 'float64', got {self.dtype!r}")

    def with_(self, **kw) -> MPPIConfig:
        return replace(self, **kw)


def resolve_budget(budget: str | int, quick: bool = False,
                   scenario: str | None = None) -> tuple[str, int]:
    """``(label, K)`` for a budget name (``"equal-time"`` is per experiment: ``scenario``) or an
    explicit positive ``K``."""
    if isinstance(budget, bool):
        raise ValueError(f"budget must be 'equal-steps', 'equal-time' or a positive int K, got "
                         f"{budget!r}")
    if isinstance(budget, int | np.integer):
        if int(budget) <= 0:
            raise ValueError(f"budget K must be a positive integer, got K={budget!r}")
        return f"K{int(budget)}", int(budget)
    if budget not in BUDGETS:
        raise ValueError(f"budget must be 'equal-steps', 'equal-time' or a positive int K, got "
                         f"{budget!r}")
    if quick:
        return budget, QUICK_K
    if budget == "equal-steps":
        return budget, EQUAL_STEPS_K
    if scenario not in EQUAL_TIME_K:
        raise ValueError(f"budget 'equal-time' is calibrated for the scenarios "
                         f"{sorted(EQUAL_TIME_K)} only, got scenario={scenario!r}; pass an int "
                         f"K as budget")
    return budget, EQUAL_TIME_K[scenario]


def storage_budget(budget: str, scenario: str, quick: bool = False) -> str:
    """The budget folder that holds the run of ``budget`` on ``scenario``: ``"equal-time"`` for
    ``"equal-steps"`` where both budgets give the same K (one run serves both cells)."""
    if not isinstance(budget, str) or budget not in BUDGETS:
        raise ValueError(f"budget must be 'equal-steps' or 'equal-time' for a stored run, got "
                         f"{budget!r}")
    if budget == "equal-steps" and scenario in EQUAL_TIME_K and \
            resolve_budget("equal-steps", quick)[1] == resolve_budget("equal-time", quick,
                                                                      scenario)[1]:
        return "equal-time"
    resolve_budget(budget, quick, scenario)  # validates
    return budget


# --------------------------------------------------------------------------- torch model
def dynamics_torch(z, a, vp: VehicleParams, ts: float):
    """Batched forward-Euler bicycle, the torch twin of :func:`nnsample.model.step`."""
    torch = _torch()
    delta = vp.delta_max * a[..., 0]
    uv = vp.uv_min + 0.5 * (a[..., 1] + 1.0) * (vp.uv_max - vp.uv_min)
    x, y, phi, v = z[..., 0], z[..., 1], z[..., 2], z[..., 3]
    td = torch.tan(delta)
    tb = (vp.lr / vp.wheelbase) * td
    c, s = torch.cos(phi), torch.sin(phi)
    tv = ts * v
    return torch.stack([x + tv * (c - tb * s), y + tv * (s + tb * c),
                        phi + tv * td / vp.wheelbase, v + ts * uv], -1)


def wrap_torch(d):
    torch = _torch()
    return d - 2.0 * math.pi * torch.ceil((d - math.pi) / (2.0 * math.pi))


class _Model:
    """Dynamics and costs for one scenario; goal and obstacle track are set per control step.

    The rollout state is ``[x, y, phi, v, a0]``.  The per-step dynamics do the bicycle and the
    steering-rate integration only; every cost term (goal distance, reach, collision) is computed
    once per control step over the whole ``(K, H)`` batch of states in :meth:`terminal_cost`,
    which ``pytorch-mppi`` calls with the stored trajectories.  The cost is the same function as
    summing the running terms step by step, without ``H`` small torch calls per term."""

    NX = 5
    #: horizon steps per chunk of the nearest-point filter, and the largest (move, point) batch
    #: of the exact test (both bound the memory)
    CHUNK = 50
    MAX_PAIRS = 1 << 22
    #: metres added to the filter's reach (float32 rounding of the distances)
    FILTER_SLACK = 0.05

    def __init__(self, cfg: MPPIConfig, vp: VehicleParams) -> None:
        torch = _torch()
        self.torch = torch
        self.cfg, self.vp = cfg, vp
        self.dt = getattr(torch, cfg.dtype)
        self.rate = vp.rate_limit(cfg.ts)
        self.hp = halfplanes(vp.chassis)
        self.radius = chassis_radius(vp.chassis)
        # axis-aligned rectangle (the paper's chassis): |lx - cx| < hx and |ly - cy| < hy
        poly = np.asarray(vp.chassis)
        lo, hi = poly.min(0), poly.max(0)
        box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        self.rect = None
        if len(poly) == 4 and all(np.min(np.abs(box - v).sum(1)) < 1e-12 for v in poly):
            self.rect = ((lo[0] + hi[0]) / 2, (hi[0] - lo[0]) / 2, (lo[1] + hi[1]) / 2,
                         (hi[1] - lo[1]) / 2)
        # the chassis inflated by m (every half-plane moved out by m) lies within
        # r_c + kappa m of the origin: its vertex i moves by m |w_i|, n_i.w_i = n_{i+1}.w_i = 1
        hpn = np.asarray(self.hp)[:, :2]
        self.kappa = 1.0  # a vertex between two parallel edges (collinear vertices) moves by m
        for i in range(len(hpn)):
            nn = np.stack([hpn[i], hpn[(i + 1) % len(hpn)]])
            if abs(np.linalg.det(nn)) > 1e-9:
                self.kappa = max(self.kappa, float(np.linalg.norm(np.linalg.solve(nn, np.ones(2)))))
        ts = cfg.ts
        self.k_uv0 = ts * (vp.uv_min + 0.5 * (vp.uv_max - vp.uv_min))
        self.k_uv1 = ts * 0.5 * (vp.uv_max - vp.uv_min)
        self.k_td = vp.lr / vp.wheelbase
        self.goal = (0.0, 0.0, 0.0, 0.0)
        self.track = None  # (H + 1, N, 2) obstacle positions, or None
        self.track_np = None
        self.s0 = None  # (NX,) rollout start, set by initial_state
        self.last_collided = None  # (K,) bool: sample collided within the horizon
        self._zero = None

    def set_step(self, goal: np.ndarray, points: np.ndarray) -> None:
        self.goal = tuple(float(g) for g in goal)
        pts = np.asarray(points, dtype=float).reshape(-1, 4)
        if len(pts) == 0:
            self.track = self.track_np = None
        else:
            h = np.arange(self.cfg.horizon + 1)
            self.track_np = extrapolate(pts, h, self.cfg.ts)
            self.track = self.torch.as_tensor(self.track_np, dtype=self.dt)
            # largest L1 displacement of a point per step (the swept margin's point part)
            self.vmax = float(np.abs(np.diff(self.track_np, axis=0)).sum(-1).max()) \
                if self.cfg.horizon > 0 else 0.0

    def goal_terms(self, x, y, phi, v):
        """For state components (any shape): whether the goal is within all four tolerances of
        the EV-aligned deviations, and their normalised squared norm ``d``."""
        torch = self.torch
        gx, gy, gphi, gv = self.goal
        tol, nm = self.cfg.tolerances, self.cfg.normalisation
        c, s = torch.cos(phi), torch.sin(phi)
        dx, dy = gx - x, gy - y
        dxi, deta = c * dx + s * dy, c * dy - s * dx
        dphi, dv = wrap_torch(gphi - phi), gv - v
        ok = (dxi.abs() <= tol.xi) & (deta.abs() <= tol.eta) & (dphi.abs() <= tol.phi) & \
            (dv.abs() <= tol.v)
        d = (dxi * (1.0 / nm.xi)).square_() + (deta * (1.0 / nm.eta)).square_() + \
            (dphi * (1.0 / nm.phi)).square_() + (dv * (1.0 / nm.v)).square_()
        return ok, d

    def collides(self, z0, z, h0: int = 0):
        """Collision of the moves ``z0 -> z`` (poses (K, T, >= 3)) that end at steps
        ``h0 + 1 .. h0 + T``: an obstacle point strictly inside the chassis at ``z`` (eq. (3)),
        or touching it on the way from ``z0``: the chord test of
        :func:`nnsample.collision.collides_swept`, batched in torch (K, T) bool; None without
        obstacle points.

        Two stages.  (1) A conservative filter per move: with ``r0`` the distance from the
        start pose's origin to the nearest point, every point of every chord in the vehicle
        frame is at least ``r0 (1 - |dphi|) - |dc| - v`` from the origin (``dc`` the pose's
        displacement, ``v`` the largest point displacement per step), while the chassis
        inflated by the margin ``m`` lies within ``r_c + kappa m`` of it; moves with a larger
        bound cannot collide and are skipped.  (2) The exact test on the moves left, over all
        points."""
        if self.track is None:
            return None
        torch = self.torch
        K, T = z.shape[0], z.shape[1]
        bound, m = self.filter_bound(z0, z, h0)
        near = bound <= self.radius + self.kappa * m + self.FILTER_SLACK
        hit = torch.zeros(K, T, dtype=torch.bool)
        ks, ts = near.nonzero(as_tuple=True)
        step = max(1, self.MAX_PAIRS // max(1, self.track.shape[1]))
        for a in range(0, len(ks), step):
            k, t = ks[a:a + step], ts[a:a + step]
            hit[k, t] = self._exact(z0[k, t], z[k, t], self.track[h0 + t], self.track[h0 + t + 1],
                                    m[k, t])
        return hit

    def filter_bound(self, z0, z, h0: int = 0):
        """For the moves ``z0 -> z`` (K, T): a lower bound on the distance from the vehicle-frame
        origin to every chord of every point (``r0 (1 - |dphi|) - |dc| - v``), and the swept
        margin ``m`` of each move (:func:`nnsample.collision.swept_margin`)."""
        torch = self.torch
        T = z.shape[1]
        dx, dy = z[..., 0] - z0[..., 0], z[..., 1] - z0[..., 1]
        dphi = z[..., 2] - z0[..., 2]
        m = swept_margin(dphi, dx.abs() + dy.abs() + self.vmax, self.radius)
        r0 = torch.cat([self._nearest(z0[:, a:a + self.CHUNK],
                                      self.track[h0 + a:h0 + min(T, a + self.CHUNK)])
                        for a in range(0, T, self.CHUNK)], 1)
        return r0 * (1.0 - dphi.abs()) - torch.sqrt(dx * dx + dy * dy) - self.vmax, m

    def _nearest(self, z, p):
        """Distance from each pose's origin (K, T) to the nearest point p (T, N, 2), through one
        batched product ``|p|^2 - 2 p.c`` (coordinates relative to the first point; the float32
        error is far below ``FILTER_SLACK`` at the scale of the scenarios)."""
        torch = self.torch
        o = p[:1, :1]
        pr = p - o  # (T, N, 2)
        c = (z[..., :2] - o).transpose(0, 1)  # (T, K, 2)
        B = torch.cat([-2.0 * pr, (pr * pr).sum(-1, keepdim=True)], -1)  # (T, N, 3)
        A = torch.cat([c, torch.ones_like(c[..., :1])], -1).transpose(1, 2)  # (T, 3, K)
        d2 = torch.bmm(B, A).amin(1) + (c * c).sum(-1)  # (T, K)
        return d2.clamp_(min=0.0).sqrt_().T

    def _exact(self, z0, z, p0, p1, m):
        """The chord test for S moves: poses (S, >= 3), points (S, N, 2), margins (S,) -> (S,)."""
        torch = self.torch

        def body(zz, pp):
            c, s = torch.cos(zz[:, 2:3]), torch.sin(zz[:, 2:3])
            ddx, ddy = pp[..., 0] - zz[:, 0:1], pp[..., 1] - zz[:, 1:2]
            return c * ddx + s * ddy, c * ddy - s * ddx

        lx, ly = body(z, p1)  # (S, N)
        lx0, ly0 = body(z0, p0)
        m = m[:, None]
        if self.rect is not None:
            cx, hx, cy, hy = self.rect
            lx, ly, lx0, ly0 = lx - cx, ly - cy, lx0 - cx, ly0 - cy
            hit = (lx.abs() < hx).logical_and_(ly.abs() < hy)
            keep = ~hit  # cheap rejection: both chord ends beyond one inflated side
            for u0, u1, w in ((lx0, lx, hx + m), (ly0, ly, hy + m)):
                keep &= (torch.minimum(u0, u1) < w) & (torch.maximum(u0, u1) > -w)
            lx, ly, lx0, ly0 = lx + cx, ly + cy, lx0 + cx, ly0 + cy
        else:
            hit = None
            keep = None
            for nx, ny, cc in self.hp:
                a0 = nx * lx0 + ny * ly0 - cc
                a1 = nx * lx + ny * ly - cc
                hit = (a1 < 0) if hit is None else hit & (a1 < 0)
                k_ = (a0 < m) | (a1 < m)
                keep = k_ if keep is None else keep & k_
            keep &= ~hit
        idx = keep.nonzero(as_tuple=True)
        if len(idx[0]):
            q0x, q0y, q1x, q1y = lx0[idx], ly0[idx], lx[idx], ly[idx]
            mk = m[idx[0], 0]
            lo = torch.zeros_like(q0x)
            hi = torch.ones_like(q0x)
            for nx, ny, cc in self.hp:
                a0 = nx * q0x + ny * q0y - cc
                a1 = nx * q1x + ny * q1y - cc
                num = mk - a0
                den = a1 - a0
                r = num / torch.where(den == 0.0, torch.ones_like(den), den)
                hi = torch.where(den > 0.0, torch.minimum(hi, r), hi)
                lo = torch.where(den < 0.0, torch.maximum(lo, r), lo)
                lo = torch.where((den == 0.0) & (num <= 0.0), torch.full_like(lo, 2.0), lo)
            hit[idx] = lo < hi
        return hit.any(-1)

    def dynamics(self, state, u, t: int = 0):
        """MPPI dynamics: u = [rho, a1] -> next rollout state [x, y, phi, v, a0]."""
        torch = self.torch
        vp, ts = self.vp, self.cfg.ts
        a0 = torch.add(state[:, 4], u[:, 0], alpha=self.rate).clamp_(-1.0, 1.0)
        phi, v = state[:, 2], state[:, 3]
        td = torch.tan(vp.delta_max * a0)
        tb = self.k_td * td
        c, s = torch.cos(phi), torch.sin(phi)
        tv = ts * v
        return torch.stack([state[:, 0] + tv * (c - tb * s), state[:, 1] + tv * (s + tb * c),
                            phi + tv * td / vp.wheelbase,
                            v + self.k_uv1 * u[:, 1] + self.k_uv0, a0], 1)

    def running_cost(self, state, u, t: int):
        """Zero: every term is computed over the horizon at once in :meth:`terminal_cost`."""
        if self._zero is None or self._zero.shape[0] != state.shape[0]:
            self._zero = self.torch.zeros(state.shape[0], dtype=self.dt)
        return self._zero

    def flags(self, states):
        """For rollouts ``states`` (K, H, NX) from ``self.s0``: goal distance ``d`` (K, H), and
        the absorbing ``reached`` and ``collided`` flags (K, H) as floats.  ``collided_h``: a
        collision at some step <= h; ``reached_h``: the waypoint reached within the tolerances
        at some step <= h with no collision up to that step."""
        torch = self.torch
        ok, d = self.goal_terms(*states.permute(2, 0, 1)[:4].contiguous())
        hit = None
        if self.track is not None:
            prev = torch.cat([self.s0.expand(states.shape[0], 1, -1), states[:, :-1]], 1)
            hit = self.collides(prev, states)
        if hit is None:
            coll = torch.zeros_like(ok)
        else:
            coll = hit.to(torch.uint8).cummax(1).values.bool()
        reach = (ok & ~coll).to(torch.uint8).cummax(1).values
        return d, reach.to(self.dt), coll.to(self.dt)

    def terminal_cost(self, states, actions):
        """The whole mission cost of each rollout: ``sum_h w_goal d_h (1 - reached_h) +
        collision_penalty collided_h``, plus ``w_terminal d_H (1 - reached_H)``."""
        st = states[0] if states.dim() == 4 else states
        d, reach, coll = self.flags(st)
        self.last_collided = coll[:, -1] > 0
        cfg = self.cfg
        cost = cfg.w_goal * (d * (1.0 - reach)).sum(1) + cfg.collision_penalty * coll.sum(1)
        return cost + cfg.w_terminal * d[:, -1] * (1.0 - reach[:, -1])

    def initial_state(self, z: np.ndarray, a0_prev: float):
        """The rollout start ``[x, y, phi, v, a0_prev]`` (also kept for the first chord)."""
        self.s0 = self.torch.tensor([*map(float, z), float(a0_prev)], dtype=self.dt)
        return self.s0

    def evaluate(self, z: np.ndarray, a0_prev: float, U) -> tuple[str, float]:
        """Roll one control sequence U (H, 2) out in float64 on the plant
        (:func:`nnsample.model.step`): (status, value) as the NN planner reports them."""
        vp, ts = self.vp, self.cfg.ts
        tol = self.cfg.tolerances
        U = np.asarray(U, dtype=float)
        a0 = float(a0_prev)
        zz = np.array(z, dtype=float)
        dmin = math.inf
        nm = self.cfg.normalisation
        gx, gy, gphi, gv = self.goal
        for t in range(U.shape[0]):
            a0 = min(max(a0 + self.rate * U[t, 0], -1.0), 1.0)
            zprev = zz
            zz = step(zz, np.array([a0, min(max(U[t, 1], -1.0), 1.0)]), vp, ts)
            x, y, phi, v = zz
            if self.track_np is not None and collides_swept(
                    zprev[:3], zz[:3], self.track_np[t], self.track_np[t + 1], self.hp,
                    self.radius).any():
                return STATUS_COLLIDED, float(t + 1)
            c, s = math.cos(phi), math.sin(phi)
            dx, dy = gx - x, gy - y
            dxi, deta = c * dx + s * dy, c * dy - s * dx
            dphi = float(wrap_angle(gphi - phi))
            dv = gv - v
            if abs(dxi) <= tol.xi and abs(deta) <= tol.eta and abs(dphi) <= tol.phi and \
                    abs(dv) <= tol.v:
                return STATUS_REACHED, float(t + 1)
            dmin = min(dmin, (dxi / nm.xi) ** 2 + (deta / nm.eta) ** 2 + (dphi / nm.phi) ** 2
                       + (dv / nm.v) ** 2)
        return STATUS_FREE, dmin


def _make_mppi(model: _Model, cfg: MPPIConfig, vp: VehicleParams):
    torch = model.torch
    from pytorch_mppi import MPPI

    sigma = torch.diag(torch.tensor([cfg.sigma_rate ** 2, cfg.sigma_a1 ** 2], dtype=model.dt))
    u_init = torch.tensor([0.0, vp.a_idle], dtype=model.dt)
    return MPPI(model.dynamics, model.running_cost, _Model.NX, sigma, num_samples=cfg.K,
                horizon=cfg.horizon, device="cpu", terminal_state_cost=model.terminal_cost,
                lambda_=cfg.lambda_, u_min=torch.tensor([-1.0, -1.0], dtype=model.dt),
                u_max=torch.tensor([1.0, 1.0], dtype=model.dt), u_init=u_init,
                U_init=u_init.repeat(cfg.horizon, 1), step_dependent_dynamics=True)


# --------------------------------------------------------------------------- closed loop
def simulate(scenario: Scenario, seed: int = 0, budget: str | int = "equal-time",
             horizon: int = 200, progress: bool = False, quick: bool = False,
             **mppi_kw: Any) -> SimResult:
    """Closed loop of Algorithm 1 with MPPI as step 5; same columns as the NN loop."""
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a Scenario, got {scenario!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if "K" in mppi_kw:  # an explicit K: the budget name is only validated
        resolve_budget(budget, quick=True)
        K = mppi_kw.pop("K")
        label = f"K{K}" if isinstance(K, int | np.integer) else str(budget)
    else:
        label, K = resolve_budget(budget, quick=quick, scenario=scenario.name)
    unknown = set(mppi_kw) - {f for f in MPPIConfig.__dataclass_fields__}
    if unknown:
        raise ValueError(f"unknown MPPI setting(s) {sorted(unknown)}")
    if scenario.tolerances is not None:  # the goal tolerances the scenario prescribes
        mppi_kw.setdefault("tolerances", scenario.tolerances)
    cfg = MPPIConfig(K=K, horizon=horizon, budget=label, **mppi_kw)
    torch = _torch()
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(int(seed))
    vp = scenario.vehicle
    ts = cfg.ts
    z = check_array("Mission.start", np.array(scenario.mission.start, dtype=float), (4,))
    model = _Model(cfg, vp)
    ctrl = _make_mppi(model, cfg, vp)
    wps = scenario.mission.waypoints
    a_prev = np.array([0.0, vp.a_idle])
    wp = 0
    rows = []
    t_max = int(math.ceil(scenario.time_limit_s / ts - 1e-9))
    success, reason = False, f"time limit {scenario.time_limit_s:g} s reached"
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=t_max, desc=f"mppi {scenario.name} seed {seed}", leave=False)
    with torch.no_grad():
        for t in range(t_max):
            check_array(f"state at t={t}", z, (4,))
            goal = wps[wp]
            pts = scenario.perceive(z, t * ts)
            t0 = time.perf_counter()
            model.set_step(goal, pts)
            s0 = model.initial_state(z, a_prev[0])
            ctrl.command(s0)
            status, value = model.evaluate(z, a_prev[0], ctrl.U)
            work = cfg.K * cfg.horizon + cfg.horizon
            if status == STATUS_COLLIDED:
                cost = torch.where(model.last_collided, torch.inf, ctrl.cost_total)
                best = int(torch.argmin(cost))
                if bool(torch.isfinite(cost[best])):
                    ctrl.U = ctrl.perturbed_action[best].clone()
                    status, value = model.evaluate(z, a_prev[0], ctrl.U)
                    work += cfg.horizon
            u = ctrl.U[0].to(torch.float64).numpy()
            tau = time.perf_counter() - t0
            fallback = status == STATUS_COLLIDED
            if fallback:
                a = fallback_control(z, a_prev, vp, ts)
            else:
                a0 = float(rate_limit_steering(a_prev[0] + model.rate * float(u[0]), a_prev[0],
                                               model.rate))
                a = np.array([a0, float(np.clip(u[1], -1.0, 1.0))])
            rows.append(step_row(t * ts, z, a, wp, tau, status == STATUS_REACHED, fallback, status,
                                 value, work))
            z = step(z, a, vp, ts)
            a_prev = a
            if bar is not None:
                bar.update(1)
            wp, done, why = mission_step(scenario, z, (t + 1) * ts, wp, cfg.tolerances)
            if done:
                success, reason = True, why
                break
    if bar is not None:
        bar.close()
    rows.append(final_row(z, wp, len(wps), len(rows) * ts))
    return SimResult(scenario, cfg, int(seed), success, reason, pd.DataFrame(rows))


# --------------------------------------------------------------------------- measurements
def calibrate(Ks=(256, 1024, 4096, 16384), scenario: str = "exp5-3wp", steps: int = 3,
              horizon: int = 200, **mppi_kw: Any) -> pd.DataFrame:
    """Wall time of one MPPI control step against K on this machine (first step discarded)."""
    from .. import scenarios

    rows = []
    for K in Ks:
        sc = scenarios.get(scenario).with_(time_limit_s=(steps + 1) * 0.1)
        r = simulate(sc, budget=int(K), horizon=horizon, **mppi_kw)
        tau = r.steps["tau_a_s"].dropna().to_numpy()[1:]
        rows.append(dict(K=int(K), tau_a_mean_s=float(tau.mean()), rollout_steps=int(K) * horizon,
                         ns_per_rollout_step=float(tau.mean() / (int(K) * horizon) * 1e9)))
    return pd.DataFrame(rows)


def _summary_row(res: SimResult) -> dict[str, Any]:
    try:
        from .. import metrics

        return metrics.summarize(res)
    except ImportError:  # pragma: no cover - metrics ships with the package now
        df = res.steps
        v = df["v"].to_numpy()
        tau = df["tau_a_s"].dropna()
        return dict(seed=res.seed, success=res.success, steps=len(df) - 1,
                    sim_time_s=float(df["t"].iloc[-1]), tau_a_mean_s=float(tau.mean()),
                    tau_a_max_s=float(tau.max()), v_min_kmh=v.min() * 3.6,
                    v_mean_kmh=v.mean() * 3.6, v_max_kmh=v.max() * 3.6,
                    path_len_m=float(np.sum(np.hypot(np.diff(df.x), np.diff(df.y)))),
                    y_abs_max_m=float(np.abs(df.y).max()), min_clearance_m=math.nan,
                    collisions=-1, fallbacks=int(df.fallback.sum()))


EXPERIMENTS = ("exp1", "exp2-nn522", "exp4", "exp5-3wp", "exp5-2wp")
TRAJ_COLUMNS = ["seed", "t", "x", "y", "phi", "v", "a0", "a1", "waypoint"]


def run_all(out_dir: str | Path | None = None, seeds: int = 10, budget: str | int = "equal-time",
            quick: bool = False, experiments=EXPERIMENTS, time_limit_s: float | None = None,
            progress: bool = False, resume: bool = False, **mppi_kw: Any) -> Path:
    """Light driver for notebook 13's quick mode (the committed results come from
    ``python -m nnsample run NAME --planner mppi --budget B``, per-seed files and resume included):
    ``out_dir/<budget>/<scenario>/{summary,trajectories}.csv``
    and ``run.json`` (rewritten after every seed).  ``resume=True`` keeps the seeds already there
    when K, the time limit and the mode match, and runs only the missing ones.  ``time_limit_s``
    caps the scenario's time limit (stated in run.json).  Returns ``out_dir/<budget>``."""
    from .. import scenarios

    torch = _torch()
    label, _ = resolve_budget(budget, quick=True)  # validates; K is per experiment below
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds <= 0:
        raise ValueError(f"seeds must be a positive integer, got {seeds!r}")
    root = Path(out_dir) if out_dir is not None else REPO / "data" / "mppi"
    base = root / label
    for name in experiments:
        sc = scenarios.get(name)
        label, K = resolve_budget(budget, quick=quick, scenario=name)
        if time_limit_s is not None:
            sc = sc.with_(time_limit_s=min(sc.time_limit_s, time_limit_s))
        # one run where the two budgets' K coincide
        d = root / (storage_budget(budget, name, quick) if isinstance(budget, str) else label) / name
        d.mkdir(parents=True, exist_ok=True)
        rows, trajs = [], []
        t_start = time.perf_counter()
        done: set[int] = set()
        if resume and (d / "run.json").exists() and (d / "summary.csv").exists():
            old = json.loads((d / "run.json").read_text())["settings"]
            if (old.get("K"), old.get("time_limit_s"), old.get("quick")) == (
                    K if "K" not in mppi_kw else mppi_kw["K"], sc.time_limit_s, quick):
                prev = pd.read_csv(d / "summary.csv")
                rows = prev.to_dict("records")
                tr = pd.read_csv(d / "trajectories.csv")
                trajs = [tr]
                done = set(int(v) for v in prev["seed"])
                t_start -= float(json.loads((d / "run.json").read_text()).get("wall_s", 0.0))
        res = None
        for k in range(seeds):
            if k in done:
                continue
            t0 = time.perf_counter()
            res = simulate(sc, seed=k, budget=budget, quick=quick, progress=progress, **mppi_kw)
            row = _summary_row(res)
            row["wall_s"] = time.perf_counter() - t0
            rows.append(row)
            tr = res.steps.copy()
            tr.insert(0, "seed", k)
            trajs.append(tr[TRAJ_COLUMNS])
            pd.DataFrame(rows).to_csv(d / "summary.csv", index=False)
            pd.concat(trajs, ignore_index=True).to_csv(d / "trajectories.csv", index=False)
        if res is None:  # every seed was there already
            continue
        cfg = asdict(res.config)
        meta = dict(settings=dict(scenario=name, planner="mppi", budget=label, K=res.config.K,
                                  seeds=len(rows), quick=quick, time_limit_s=sc.time_limit_s,
                                  config=cfg, nn_nominal_K=NN_NOMINAL_K),
                    **versions(),
                    threads=torch.get_num_threads(),
                    machine=dict(node=platform.node(), platform=platform.platform(),
                                 processor=platform.processor(), cpu_count=os.cpu_count(),
                                 python=platform.python_version()),
                    wall_s=time.perf_counter() - t_start)
        (d / "run.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
    return base


SWEEP_GRID = dict(lambda_=(1.0, 10.0), sigma_rate=(0.3, 1.0))


def sweep(out_csv: str | Path | None = None, experiments=("exp1", "exp5-3wp"), K: int = 256,
          seed: int = 0, time_limit_s: float = 15.0, grid: dict | None = None) -> pd.DataFrame:
    """The tuning sweep of notebook 13 (experiments 1 and 5 only): one row per setting and
    experiment.  :func:`pick` chooses from it."""
    from itertools import product

    from .. import scenarios

    grid = grid or SWEEP_GRID
    keys = sorted(grid)
    rows = []
    for vals in product(*(grid[k] for k in keys)):
        kw = dict(zip(keys, vals, strict=True))
        for name in experiments:
            sc = scenarios.get(name)
            sc = sc.with_(time_limit_s=min(sc.time_limit_s, time_limit_s))
            res = simulate(sc, seed=seed, budget=int(K), **kw)
            m = _summary_row(res)
            rows.append(dict(**kw, scenario=name, K=int(K), success=m["success"],
                             sim_time_s=m["sim_time_s"], path_len_m=m["path_len_m"],
                             collisions=m["collisions"], fallbacks=m["fallbacks"],
                             waypoints_reached=m.get("waypoints_reached", math.nan),
                             final_distance=final_distance(res)))
    df = pd.DataFrame(rows)
    if out_csv is not None:
        Path(out_csv).parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(out_csv, index=False)
    return df


def final_distance(res: SimResult) -> float:
    """Normalised distance (:func:`nnsample.features.goal_distance`) from the final state to the
    waypoint still active at the end (0 when the mission was completed)."""
    from ..features import deviations, goal_distance

    if res.success:
        return 0.0
    last = res.steps.iloc[-1]
    wps = res.scenario.mission.waypoints
    wp = wps[min(int(last["waypoint"]), len(wps) - 1)]
    z = last[["x", "y", "phi", "v"]].to_numpy(float)
    return float(goal_distance(deviations(z[None], np.asarray(wp, float)),
                               res.config.normalisation)[0])


def pick(df: pd.DataFrame) -> dict[str, float]:
    """Rule: most experiments solved, then fewest collisions, then most waypoints reached, then
    the smallest total time to complete, then the smallest total final distance to the active
    waypoint; remaining ties keep the grid order (first wins)."""
    keys = [k for k in SWEEP_GRID if k in df.columns]
    if "final_distance" not in df.columns:
        df = df.assign(final_distance=0.0)
    g = df.groupby(keys).agg(solved=("success", "sum"), coll=("collisions", "sum"),
                             wps=("waypoints_reached", "sum"), t=("sim_time_s", "sum"),
                             dist=("final_distance", "sum"))
    g = g.reset_index().sort_values(["solved", "coll", "wps", "t", "dist"],
                                    ascending=[False, True, False, True, True], kind="stable")
    best = g.iloc[0]
    return {k: float(best[k]) for k in keys}


def versions() -> dict[str, str]:
    """torch and pytorch-mppi versions, for run.json."""
    return dict(torch_version=_torch().__version__, pytorch_mppi_version=_mppi_version())


def _mppi_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pytorch-mppi")
    except PackageNotFoundError:  # pragma: no cover
        return "unknown"
