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
``(x, y, phi)`` and the points moving linearly (the interpolation the independent verifier uses):
the chord of each point's relative motion in the vehicle frame is clipped (Cyrus-Beck) against
the chassis half-planes inflated by the rigorous margin ``m = (dphi^2 (r_c + D) + 2 |dphi| D) / 8``
(``r_c`` the chassis radius, ``D`` the L1 norm of the relative displacement at the largest point
speed).  The sample check at ``s = 1`` is kept as it is, so the swept check only adds collisions.
Derivation of the margin: docs/collision-grid.md.

**Safety margin** (not in the paper; ``PlannerConfig.safety_margin_m``).  The planner may check
against the chassis inflated by ``m`` metres: every edge moved outward by ``m``, that is the
half-planes' offsets ``c_k + m`` (the polygon's *mitred* offset, :func:`inflate`).  A point
collides iff it is strictly inside every inflated half-plane: off an edge, iff its distance to the
chassis is ``d < m``; beyond a corner, inside the mitre, which reaches ``m / cos(alpha / 2)``
along the corner's bisector (``m sqrt 2`` for a rectangle), farther than a disk of radius ``m``.
The checked region thus holds every point within ``m`` of the chassis: a motion the planner
finds free keeps a clearance of at least ``m``.  :func:`checked_chassis` gives the half-planes
and the radius every planner check uses (the swept margin's ``r_c`` is the inflated polygon's);
at ``m = 0`` they are :func:`halfplanes` and :func:`chassis_radius`, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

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


def check_margin(name: str, margin) -> float:
    """``margin`` as a float: a finite number >= 0 (m), else a ValueError naming ``name``."""
    ok = (isinstance(margin, (int, float, np.integer, np.floating)) and not isinstance(margin, bool)
          and math.isfinite(float(margin)) and float(margin) >= 0.0)
    if not ok:
        raise ValueError(f"{name} must be a finite number >= 0 (m; 0: the paper's chassis), got "
                         f"{margin!r}")
    return float(margin)


def inflate(polygon: Sequence[Sequence[float]], margin: float) -> np.ndarray:
    """The mitred offset of a convex CCW polygon by ``margin`` (m): every edge moved outward by
    ``margin``, each vertex where its two moved edges meet (``v + margin (n_a + n_b) / (1 + n_a .
    n_b)``, ``n_a``, ``n_b`` the unit normals of its edges).  Its half-planes are
    :func:`halfplanes` with offsets ``c + margin``; ``margin = 0`` returns the vertices as given."""
    p = np.asarray(polygon, dtype=float)
    m = check_margin("margin", margin)
    hp = halfplanes(p)
    if m == 0.0:
        return p.copy()
    n = hp[:, :2]
    nb = np.roll(n, 1, axis=0)  # vertex i lies on edge i - 1 (from p[i - 1]) and edge i
    return p + m * (nb + n) / (1.0 + np.sum(nb * n, axis=1))[:, None]


def checked_chassis(polygon: Sequence[Sequence[float]], margin: float = 0.0
                    ) -> tuple[np.ndarray, float]:
    """(half-planes, radius) of the chassis inflated by ``margin`` (m): what every collision
    check of the planner uses (kernel and twin alike).  ``margin = 0``: exactly
    ``halfplanes(polygon)`` and ``chassis_radius(polygon)``, bit for bit; else the offsets grow by
    ``margin`` and the radius is the mitred polygon's (:func:`inflate`)."""
    m = check_margin("margin", margin)
    hp = halfplanes(polygon)
    if m == 0.0:
        return hp, chassis_radius(polygon)
    hp[:, 2] += m
    return hp, chassis_radius(inflate(polygon, m))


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


#: Cell size (m) of :func:`point_grid` used by the planner, the most cells a grid may have, and
#: the fewest static points worth one (fewer are all checked: a lane's box costs about as much)
GRID_CELL = 0.5
GRID_MAX_CELLS = 1 << 16
GRID_MIN = 64


@dataclass(frozen=True)
class PointGrid:
    """Obstacle points in kernel order: ``order`` lists the moving points first, then the static
    ones sorted by cell (row-major); the static points of cell ``c`` are ``cells[c] ..
    cells[c + 1] - 1`` (indices into the reordered points).  Cell ``(ix, iy)`` holds the static
    points with ``floor((x - x0) inv) = ix`` and ``floor((y - y0) inv) = iy`` (float32 values)."""

    order: np.ndarray
    cells: np.ndarray  # int32, nx * ny + 1
    x0: float
    y0: float
    inv: float
    nx: int
    ny: int
    n_moving: int


def point_grid(points: np.ndarray, cell: float | None = GRID_CELL,
               max_cells: int = GRID_MAX_CELLS, min_static: int = GRID_MIN) -> PointGrid:
    """Bucket the static points (speed 0) of ``points`` (4-D) into square cells of ``cell`` m
    (doubled until at most ``max_cells`` cells): the rollout kernel's exact prefilter.
    ``cell=None``, or fewer than ``min_static`` static points: no grid (``inv = 0``), every
    static point is checked at every step.

    Guaranteed: each lane checks only the points within its reach of its own positions (the
    moving ones through :func:`moving_grid`), each point once, and every lane's collision flag
    at every step -- hence every status, key and theta* -- is what checking every point gives,
    whatever the horizon, speeds, early-termination bound, virtual velocity constraint or speed
    bounds.  Proof and the kernel's use of the grid: docs/collision-grid.md (tested by
    ``tests/test_prefilter.py``).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 4)
    moving = np.nonzero(pts[:, 3] != 0.0)[0]
    static = np.nonzero(pts[:, 3] == 0.0)[0]
    nm = len(moving)
    if cell is not None and not (isinstance(cell, (int, float)) and math.isfinite(cell) and cell > 0):
        raise ValueError(f"point grid cell must be a positive number (m) or None, got {cell!r}")
    if len(static) < max(min_static, 1) or cell is None:
        return PointGrid(np.concatenate([moving, static]), np.array([nm, len(pts)], np.int32),
                         0.0, 0.0, 0.0, 1, 1, nm)
    xy = pts[static, :2].astype(np.float32).astype(np.float64)
    x0, y0 = np.float32(xy[:, 0].min()), np.float32(xy[:, 1].min())
    c = float(cell)
    while True:
        inv = np.float32(1.0 / c)
        ix = np.floor((xy[:, 0] - float(x0)) * float(inv)).astype(np.int64)
        iy = np.floor((xy[:, 1] - float(y0)) * float(inv)).astype(np.int64)
        nx, ny = int(ix.max()) + 1, int(iy.max()) + 1
        if nx * ny <= max_cells:
            break
        c *= 2.0
    cid = iy * nx + ix
    srt = np.argsort(cid, kind="stable")
    counts = np.bincount(cid, minlength=nx * ny)
    cells = (nm + np.concatenate([[0], np.cumsum(counts)])).astype(np.int32)
    return PointGrid(np.concatenate([moving, static[srt]]), cells, float(x0), float(y0),
                     float(inv), nx, ny, nm)


#: Windows of the moving points (:func:`moving_grid`): steps per window, cell (m), the fewest
#: moving points worth them, and the most cells (over all windows)
MOVING_WINDOW = 4
MOVING_CELL = 1.0
MOVING_MIN = 16
MOVING_MAX_CELLS = 1 << 18


@dataclass(frozen=True)
class MovingGrid:
    """The moving points by window of ``window`` steps and cell: window ``w``'s points of cell
    ``c`` are ``idx[cells[w nx ny + c] .. cells[w nx ny + c + 1] - 1]`` (indices into the points
    in kernel order), each point in the cell of its position at the window's middle; every
    position of a window's steps is within ``ext`` (L-infinity, plus one step) of it."""

    cells: np.ndarray  # int32, nwin * nx * ny + 1
    idx: np.ndarray  # int32, nwin * n_moving
    x0: float
    y0: float
    inv: float
    nx: int
    ny: int
    window: int
    ext: float


def _f32_floor(v: float) -> np.float32:
    """The largest float32 <= ``v``."""
    f = np.float32(v)
    return np.nextafter(f, np.float32(-np.inf)) if float(f) > v else f


def moving_grid(moving: np.ndarray, ts: float, horizon: int, window: int = MOVING_WINDOW,
                cell: float = MOVING_CELL, max_cells: int = MOVING_MAX_CELLS) -> MovingGrid:
    """Bucket the moving points (4-D, constant velocity) per window of steps, for the kernel's
    prefilter (:func:`point_grid` gives the proof; this is its moving part).  In window ``w``
    (steps ``h = w K .. w K + K - 1``) a point moves from ``p(h)`` to ``p(h + 1)``; its position
    at the window's middle, ``t = (w K + K / 2) T``, is within ``(K / 2 + 1) T |speed|`` of every
    point of the box of ``p(h), p(h + 1)`` (``ext`` adds 1e-4 and 2 cm for the float32 positions
    of the kernel).  A lane whose grown box meets that box therefore finds the point in the
    cells of its box grown by ``ext``; the lane checks it when the box meets its own, as for
    static points."""
    pts = np.asarray(moving, dtype=float).reshape(-1, 4)
    nm = len(pts)
    nwin = -(-int(horizon) // int(window))
    t = (np.arange(nwin) * window + window / 2.0) * ts
    vx, vy = pts[:, 3] * np.cos(pts[:, 2]), pts[:, 3] * np.sin(pts[:, 2])
    X = pts[None, :, 0] + t[:, None] * vx[None]
    Y = pts[None, :, 1] + t[:, None] * vy[None]
    x0, y0 = (_f32_floor(float(A.min())) for A in (X, Y))
    c = float(cell)
    while True:
        inv = np.float32(1.0 / c)
        ix = np.floor((X - float(x0)) * float(inv)).astype(np.int64)
        iy = np.floor((Y - float(y0)) * float(inv)).astype(np.int64)
        nx, ny = int(ix.max()) + 1, int(iy.max()) + 1
        if nwin * nx * ny <= max_cells:
            break
        c *= 2.0
    key = (np.arange(nwin)[:, None] * (nx * ny) + iy * nx + ix).ravel()
    order = np.argsort(key, kind="stable")
    counts = np.bincount(key, minlength=nwin * nx * ny)
    cells = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    ext = (window / 2.0 + 1.0) * ts * float(np.abs(pts[:, 3]).max(initial=0.0)) * (1 + 1e-4) + 0.02
    return MovingGrid(cells, (order % max(nm, 1)).astype(np.int32), float(x0), float(y0),
                      float(inv), nx, ny, int(window), ext)
