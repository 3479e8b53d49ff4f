"""Polytope collision checks of eq. (3): ``A(phi) (p_j - [x, y]) < b(phi)``.

A convex chassis polygon given in the vehicle frame (counter-clockwise vertices) is written as
half-planes ``n_k . q < c_k`` on vehicle-frame points ``q``.  With the rotation ``R(phi)``,
``q = R(phi)^T (p - [x, y])``, so ``A(phi) = N R(phi)^T`` and ``b(phi) = c`` (the offsets do not
depend on the heading).  A point collides when it is strictly inside every half-plane; a point on
the boundary does not.

Obstacle points are 4-D ``(x, y, heading, speed)`` and move at constant velocity over the horizon:
``p_j(t + h) = p_j(t) + h T_s speed_j [cos heading_j, sin heading_j]`` (the paper's (ii)-(iv):
extrapolated once per control step from ``m_t`` alone, never refreshed inside the horizon).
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
