"""Polytope collision checks of eq. (3): ``A(phi) (p_j - [x, y]) < b(phi)``.

A convex chassis polygon given in the vehicle frame (counter-clockwise vertices) is written as
half-planes ``n_k . q < c_k`` on vehicle-frame points ``q``.  With the rotation ``R(phi)``,
``q = R(phi)^T (p - [x, y])``, so ``A(phi) = N R(phi)^T`` and ``b(phi) = c`` (the offsets do not
depend on the heading).  A point collides when it is strictly inside every half-plane; a point on
the boundary does not.

Obstacle points are 4-D ``(x, y, heading, speed)`` and move at constant velocity over the horizon:
``p_j(t + h) = p_j(t) + h T_s speed_j [cos heading_j, sin heading_j]`` (the paper's (ii)-(iv):
extrapolated once per control step from ``m_t`` alone, never refreshed inside the horizon).

**Swept check** (not in the paper; :func:`collides_swept`).  Eq. (3) is evaluated at the samples
``h T_s`` only, so a point that closes on the chassis faster than the chassis is wide can pass
through it between two samples (the oncoming car of experiment 3 closes at 1.9 m per step).  The
swept check also covers the motion between the samples, with the poses interpolated linearly in
``(x, y, phi)`` and the points moving linearly (the interpolation the independent verifier uses).
In the vehicle frame a point then moves on ``q(s) = R(-s dphi) (Q_0 + s dQ)``, ``s in [0, 1]``,
which differs from the chord ``q(0) -> q(1)`` by at most ``M / 8`` with
``M = dphi^2 max_s |Q_0 + s dQ| + 2 |dphi| |dQ|`` (the bound on ``|q''|``).  A point touches
the chassis only at an ``s*`` with ``|q(s*)| <= r_c`` (the chassis radius), and then
``|Q_0 + s dQ| <= r_c + |dQ|`` for every ``s``; with ``D >= |dQ|`` (the L1 norm of the relative
displacement, with the largest point speed taken for every point) the margin

    m = (dphi^2 (r_c + D) + 2 |dphi| D) / 8

is a rigorous bound.  The chord is clipped against the chassis half-planes inflated by ``m``
(Cyrus-Beck); the sample check at ``s = 1`` is kept as it is, so the swept check only adds
collisions.  Per step the margin is millimetres when driving straight and a few centimetres in
tight turns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def halfplanes(polygon: Sequence[Sequence[float]]) -> np.ndarray:
    """Rows ``(n_x, n_y, c)`` with ``inside <=> n . q < c`` for all rows; polygon CCW, convex."""
    p = np.asarray(polygon, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise ValueError(f"chassis polygon must have at least 3 (x, y) vertices, got {p.shape}")
    rows = []
    k = len(p)
    for i in range(k):
        a, b = p[i], p[(i + 1) % k]
        e = b - a
        length = math.hypot(e[0], e[1])
        if length == 0.0:
            raise ValueError(f"chassis polygon has a repeated vertex {tuple(a)}")
        n = np.array([e[1], -e[0]]) / length  # outward normal of a CCW polygon
        rows.append((n[0], n[1], float(n @ a)))
    hp = np.array(rows)
    # convex and CCW <=> every vertex lies inside or on every half-plane
    slack = p @ hp[:, :2].T - hp[:, 2]
    if np.any(slack > 1e-9):
        raise ValueError(
            "chassis polygon must be convex with counter-clockwise vertices, got "
            f"{[tuple(v) for v in p]}"
        )
    if not np.all(np.isfinite(hp)):
        raise ValueError(f"chassis polygon is degenerate: {[tuple(v) for v in p]}")
    return hp


def A_b(phi: float, hp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``A(phi)`` (K x 2) and ``b(phi)`` (K) of eq. (3)."""
    c, s = math.cos(phi), math.sin(phi)
    rt = np.array([[c, s], [-s, c]])  # R(phi)^T
    return hp[:, :2] @ rt, hp[:, 2].copy()


def extrapolate(points: np.ndarray, h: np.ndarray | int, ts: float) -> np.ndarray:
    """Positions of 4-D obstacle points after ``h`` steps: array ``[..., N, 2]`` (h broadcast)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 4)
    h = np.asarray(h, dtype=float)[..., None]
    vx = pts[:, 3] * np.cos(pts[:, 2])
    vy = pts[:, 3] * np.sin(pts[:, 2])
    return np.stack([pts[:, 0] + h * ts * vx, pts[:, 1] + h * ts * vy], -1)


def collides(pose: np.ndarray, points_xy: np.ndarray, hp: np.ndarray) -> np.ndarray:
    """Per point: is it strictly inside the chassis at ``pose = [x, y, phi]``? (``[..., N]``)

    ``pose`` may carry leading dimensions; ``points_xy[..., N, 2]`` broadcasts against them.
    """
    pose = np.asarray(pose)
    x, y, phi = pose[..., 0, None], pose[..., 1, None], pose[..., 2, None]
    c, s = np.cos(phi), np.sin(phi)
    dx, dy = points_xy[..., 0] - x, points_xy[..., 1] - y
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    inside = np.ones(np.broadcast(lx, ly).shape, dtype=bool)
    for nx, ny, cc in hp:
        inside &= nx * lx + ny * ly < cc
    return inside


def swept_margin(dphi: np.ndarray, disp_l1: np.ndarray, radius: float) -> np.ndarray:
    """Margin ``(dphi^2 (r_c + D) + 2 |dphi| D) / 8`` of the chord test (module docstring).
    Arrays of any library with ``abs`` (NumPy, torch) keep their type; the rest become float64."""
    if not hasattr(dphi, "abs") and not isinstance(dphi, np.ndarray):
        dphi = np.asarray(dphi, dtype=float)
    return (dphi * dphi * (radius + disp_l1) + 2.0 * abs(dphi) * disp_l1) / 8.0


def chassis_radius(polygon: Sequence[Sequence[float]]) -> float:
    """Largest distance of a chassis vertex from the reference point (the CoG)."""
    p = np.asarray(polygon, dtype=float)
    return float(np.max(np.hypot(p[:, 0], p[:, 1])))


def collides_swept(pose0: np.ndarray, pose1: np.ndarray, pts0: np.ndarray, pts1: np.ndarray,
                   hp: np.ndarray, radius: float) -> np.ndarray:
    """Per point: does it touch the chassis between ``pose0`` (points at ``pts0``) and
    ``pose1`` (points at ``pts1``), or lie strictly inside it at ``pose1``?  (``[..., N]``)

    The chord test of the module docstring; ``radius`` is :func:`chassis_radius`.  The margin is
    one per pose pair: ``D = |dx| + |dy| + max_j (|dpx_j| + |dpy_j|)``.
    """
    pose0, pose1 = np.asarray(pose0, dtype=float), np.asarray(pose1, dtype=float)
    pts0, pts1 = np.asarray(pts0, dtype=float), np.asarray(pts1, dtype=float)

    def body(pose, pts):
        x, y, phi = pose[..., 0, None], pose[..., 1, None], pose[..., 2, None]
        c, s = np.cos(phi), np.sin(phi)
        dx, dy = pts[..., 0] - x, pts[..., 1] - y
        return c * dx + s * dy, -s * dx + c * dy

    lx0, ly0 = body(pose0, pts0)
    lx1, ly1 = body(pose1, pts1)
    move = np.abs(pose1[..., 0] - pose0[..., 0]) + np.abs(pose1[..., 1] - pose0[..., 1])
    dpts = np.abs(pts1 - pts0).sum(-1)
    vmax = dpts.max(-1) if dpts.shape[-1] else np.zeros(dpts.shape[:-1])
    m = swept_margin(pose1[..., 2] - pose0[..., 2], move + vmax, radius)[..., None]
    lo = np.zeros(np.broadcast(lx0, lx1).shape)
    hi = np.ones_like(lo)
    for nx, ny, cc in hp:
        a0 = nx * lx0 + ny * ly0 - cc
        a1 = nx * lx1 + ny * ly1 - cc
        num = m - a0  # s * den < num  <=>  inside the inflated half-plane at s
        den = a1 - a0
        r = num / np.where(den == 0.0, 1.0, den)
        hi = np.where(den > 0.0, np.minimum(hi, r), hi)
        lo = np.where(den < 0.0, np.maximum(lo, r), lo)
        lo = np.where((den == 0.0) & (num <= 0.0), 2.0, lo)
    return (lo < hi) | collides(pose1, pts1, hp)


def clearance(pose: np.ndarray, points_xy: np.ndarray, polygon: Sequence[Sequence[float]]) -> float:
    """Smallest distance from the chassis polygon at ``pose`` to any point (0 inside); inf if none."""
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return math.inf
    poly = np.asarray(polygon, dtype=float)
    q = np.asarray(
        [
            [
                math.cos(pose[2]) * (p[0] - pose[0]) + math.sin(pose[2]) * (p[1] - pose[1]),
                -math.sin(pose[2]) * (p[0] - pose[0]) + math.cos(pose[2]) * (p[1] - pose[1]),
            ]
            for p in pts
        ]
    )
    hp = halfplanes(poly)
    inside = np.all(q @ hp[:, :2].T < hp[:, 2], axis=1)
    best = math.inf
    k = len(poly)
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        e = b - a
        t = np.clip(((q - a) @ e) / (e @ e), 0.0, 1.0)
        d = np.hypot(*(q - (a + t[:, None] * e)).T)
        best = min(best, float(np.min(np.where(inside, 0.0, d))))
    return best
