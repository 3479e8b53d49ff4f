"""How a CommonRoad goal region becomes the planner's waypoint, tolerances and stop rule.

CommonRoad's goal is a *region* (a position set, orientation, velocity and time intervals);
success is ``GoalRegion.is_reached`` (:class:`nnsample.world.commonroad.CommonRoadWorld`).  The
planner tracks one waypoint ``[x, y, phi, v]`` with tolerances (the paper's 1 m, 0.25 m, 10 deg,
5 km/h by default).  The mapping makes that waypoint reachable whenever the region is, and
inside it: a state the planner counts as at the waypoint passes ``is_reached``'s position test.

===================  =====================================================================
goal part            waypoint / tolerance / rule
===================  =====================================================================
position (a shape,   on the reference path (``commonroad-route-planner``'s shortest route
shape group or       from the start; where it finds none, the lanes followed from the start,
lanelet)             :func:`follow_lanes`, and the notes say so): of the points along it,
                     every ``PATH_STEP_M``, from the start's projection on, those where the
                     *box set* fits in one member of the goal shape shrunk by
                     ``GOAL_INSET_M`` (1 cm) are admissible; the waypoint is the admissible
                     point nearest to where the start would be at its initial speed when the
                     goal's time interval opens (so the near edge of a region ahead, and not
                     behind the car in a region it starts in).  The box set is every
                     position the planner's test accepts: the ``xi x eta`` box around the
                     waypoint at any heading within ``phi +- phi_tol`` (its convex hull).
                     Where the full box fits nowhere, ``xi`` and ``eta`` shrink together
                     (the largest fit along the path); where the path misses the region,
                     the shape's centre, the box shrunk as needed (notes).
orientation          the interval's middle, tolerance its half-width (the whole interval);
                     none: the path's heading at the waypoint (the lane's direction, or
                     the direction from the start, at the centre fallback), the paper's 10 deg
velocity             the interval's middle, tolerance its half-width; none: the start's
                     speed, the paper's 5 km/h
velocity [lo, 0]     standstill (``lo <= 0``): waypoint speed 0 with the paper's 5 km/h (a
                     slow approach), and ``Scenario.standstill``: the closed loop brakes to
                     ``v = 0`` once the state where braking ends is inside the position and
                     orientation set (:mod:`nnsample.experiments.closed_loop`)
no position          the lanes followed from the start at its initial speed to the middle
                     of the time interval (:func:`follow_lanes`)
time interval        the run's time limit is its end; the window counts in ``is_reached``
===================  =====================================================================

A zero-width orientation interval, or a zero-width velocity interval other than ``[0, 0]``,
is refused (no state of the plant hits an exact value), as is a position with no interior.
"""

from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from nnsample.world.features import Tolerances, wrap_angle

GOAL_INSET_M = 0.01  # the box set keeps this far inside the goal shape (rounding, boundary)
PATH_STEP_M = 0.05  # candidate waypoints along the reference path, this far apart
HULL_STEP_RAD = math.radians(2.0)  # headings sampled for the box set's hull


@dataclass(frozen=True)
class GoalMapping:
    """The planner's view of a CommonRoad goal (module docstring): the waypoint
    ``[x, y, phi, v]``, its tolerances, whether the mission ends at a standstill, and notes
    on what stood in for a missing part of the goal."""

    waypoint: np.ndarray
    tolerances: Tolerances
    standstill: bool
    notes: tuple[str, ...]


# ----------------------------------------------------------------------------- geometry
def shapely_of(shape: Any) -> Any:
    """A commonroad-io shape as a shapely geometry.  Circles are buffered here: commonroad-io
    2024.3's ``Circle.shapely_object`` has half the radius (its ``contains_point`` and the
    drivability checker use the full one)."""
    from commonroad.geometry.shape import Circle, ShapeGroup
    from shapely.geometry import Point
    from shapely.ops import unary_union

    if isinstance(shape, ShapeGroup):
        return unary_union([shapely_of(s) for s in shape.shapes])
    if isinstance(shape, Circle):
        return Point(float(shape.center[0]), float(shape.center[1])).buffer(float(shape.radius),
                                                                           quad_segs=64)
    return shape.shapely_object


def members_of(shape: Any) -> list[Any]:
    """The shapely geometries of a goal position's members (a shape group's shapes; else the
    shape): ``is_reached`` accepts a point in any one of them."""
    from commonroad.geometry.shape import ShapeGroup

    if isinstance(shape, ShapeGroup):
        return [g for s in shape.shapes for g in members_of(s)]
    return [shapely_of(shape)]


def _centre_of(shape: Any) -> tuple[np.ndarray, Any]:
    """The goal shape's centre (centroid, or the pole of inaccessibility where the centroid lies
    outside) and its shapely geometry."""
    from shapely.geometry import MultiPolygon, Point
    from shapely.ops import polylabel

    geom = shapely_of(shape)
    c = geom.centroid
    if not geom.contains(Point(c.x, c.y)):
        poly = max(geom.geoms, key=lambda g: g.area) if isinstance(geom, MultiPolygon) else geom
        c = polylabel(poly, tolerance=0.01)
    return np.array([c.x, c.y]), geom


def box_set(xi: float, eta: float, phi_tol: float) -> np.ndarray:
    """The convex hull (counter-clockwise vertices, ``(M, 2)``, in the waypoint's frame) of every
    position the planner's tolerance test accepts: the ``2 xi x 2 eta`` box around the waypoint
    in the frame of any heading within ``phi_tol`` of the waypoint's.  The box's corners are
    sampled every ``HULL_STEP_RAD`` at ``1 / cos(step / 2)`` times their radius, so that the
    arcs they sweep between samples lie inside too."""
    from shapely.geometry import MultiPoint

    span = min(float(phi_tol), math.pi)
    m = max(2, math.ceil(2.0 * span / HULL_STEP_RAD)) + 1
    angles = np.linspace(-span, span, m)
    grow = 1.0 / math.cos(0.5 * (angles[1] - angles[0])) if span > 0 else 1.0
    corners = grow * np.array([[xi, eta], [-xi, eta], [-xi, -eta], [xi, -eta]])
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    pts = np.concatenate([np.stack([c * x - s * y, s * x + c * y], -1)
                          for x, y in corners], axis=0).reshape(-1, 2)
    hull = MultiPoint([tuple(p) for p in pts]).convex_hull
    return np.asarray(hull.exterior.coords)[:-1]


def _placed(local: np.ndarray, xy: np.ndarray, heading: np.ndarray, scale: np.ndarray) -> Any:
    """Shapely polygons: ``local`` scaled by ``scale`` and placed at each ``xy`` and heading."""
    import shapely

    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    lx, ly = scale[:, None] * local[None, :, 0], scale[:, None] * local[None, :, 1]
    ring = np.stack([xy[:, None, 0] + c * lx - s * ly, xy[:, None, 1] + s * lx + c * ly], -1)
    return shapely.polygons(np.concatenate([ring, ring[:, :1]], axis=1))


def _fits(members: list[Any], polys: Any) -> np.ndarray:
    import shapely

    out = np.zeros(len(polys), dtype=bool)
    for g in members:
        out |= shapely.contains(g, polys)
    return out


# ----------------------------------------------------------------------------- paths
def _polyline_at(line: np.ndarray, s: float) -> tuple[np.ndarray, float]:
    """Point and direction at arc length ``s`` along ``line`` (straight on past its end)."""
    seg = np.diff(line, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    keep = lens > 0
    seg, lens, starts = seg[keep], lens[keep], line[:-1][keep]
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    i = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lens) - 1))
    u = seg[i] / lens[i]
    return starts[i] + u * (s - cum[i]), math.atan2(u[1], u[0])


def _dist_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    e = b - a
    den = float(e @ e)
    f = 0.0 if den == 0.0 else min(max(float((p - a) @ e) / den, 0.0), 1.0)
    q = a + f * e
    return math.hypot(p[0] - q[0], p[1] - q[1])


def lane_direction(network: Any, p: np.ndarray, heading: float) -> tuple[Any, float, int] | None:
    """(lanelet, centre-line direction at ``p``, segment index) of the lanelet holding ``p``
    whose direction there is closest to ``heading``; None where no lanelet holds ``p``."""
    ids = network.find_lanelet_by_position([np.asarray(p, float)])[0]
    best = None
    for i in ids:
        lan = network.find_lanelet_by_id(i)
        c = lan.center_vertices
        seg = np.diff(c, axis=0)
        d = np.array([_dist_to_segment(p, c[k], c[k + 1]) for k in range(len(seg))])
        k = int(np.argmin(d))
        h = math.atan2(seg[k, 1], seg[k, 0])
        dev = abs(float(wrap_angle(h - heading)))
        if best is None or dev < best[0]:
            best = (dev, lan, h, k)
    return None if best is None else best[1:]


def lane_path(network: Any, p0: np.ndarray, heading: float, distance: float) -> np.ndarray:
    """The polyline from ``p0`` along the lanelet centre lines ahead (the lanelet best aligned
    with ``heading``, then the straightest successor at each end) for at least ``distance``
    (or to the last lanelet's end); straight on at ``heading`` where no lanelet holds ``p0``."""
    p0 = np.asarray(p0, float)
    found = lane_direction(network, p0, heading)
    if found is None:
        u = np.array([math.cos(heading), math.sin(heading)])
        return np.array([p0, p0 + max(distance, 1.0) * u])
    lan, _h, k = found
    c = lan.center_vertices
    a, b = c[k], c[k + 1]
    e = b - a
    f = min(max(float((p0 - a) @ e) / float(e @ e), 0.0), 1.0)
    line = [a + f * e, *c[k + 1:]]
    length = sum(math.hypot(*(q - p)) for p, q in zip(line[:-1], line[1:], strict=True))
    seen = {lan.lanelet_id}
    while length < distance and lan.successor:
        end = math.atan2(*(c[-1] - c[-2])[::-1])
        nexts = [network.find_lanelet_by_id(s) for s in lan.successor if s not in seen]
        if not nexts:
            break
        lan = min(nexts, key=lambda n: abs(float(wrap_angle(
            math.atan2(*(n.center_vertices[-1] - n.center_vertices[-2])[::-1]) - end))))
        seen.add(lan.lanelet_id)
        c = lan.center_vertices
        line += list(c[1:])
        length += float(np.sum(np.hypot(*np.diff(c, axis=0).T)))
    return np.array(line)


def follow_lanes(network: Any, p0: np.ndarray, heading: float, distance: float
                 ) -> tuple[np.ndarray, float]:
    """The point (and direction) ``distance`` metres from ``p0`` along :func:`lane_path`
    (straight on past its end)."""
    return _polyline_at(lane_path(network, p0, heading, distance), distance)


def route_path(cr_scenario: Any, problem: Any) -> np.ndarray:
    """``commonroad-route-planner``'s reference path (``(K, 2)``) for the planning problem: the
    shortest route, with the fewest lane changes, from the start's lanelet to the goal's (its
    survival route where the goal lies on no lanelet).  Raises where it finds none."""
    try:
        from commonroad_route_planner.reference_path_planner import ReferencePathPlanner
        from commonroad_route_planner.route_planner import RoutePlanner
    except ImportError:
        raise RuntimeError("CommonRoad goal positions need commonroad-route-planner: "
                           "pip install -e '.[commonroad]'") from None
    net = cr_scenario.lanelet_network
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        routes = RoutePlanner(net, problem, logging_level=logging.CRITICAL).plan_routes()
        ref = ReferencePathPlanner(net, problem, routes, logging_level=logging.CRITICAL
                                   ).plan_shortest_reference_path(retrieve_shortest=True,
                                                                  consider_least_lance_changes=True)
    path = np.asarray(ref.reference_path, float).reshape(-1, 2)
    if len(path) < 2:
        raise ValueError("the reference path has fewer than 2 points")
    return path


def _along(path: np.ndarray, p0: np.ndarray, heading: float, step: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points, headings and arc lengths (from the start's projection) every ``step`` along
    ``path`` from where ``p0`` projects onto it (on a segment heading within 90 deg of
    ``heading``, the nearest such; the nearest of all where none does)."""
    seg = np.diff(path, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    keep = lens > 0
    a, seg, lens = path[:-1][keep], seg[keep], lens[keep]
    f = np.clip(np.einsum("ij,ij->i", p0 - a, seg) / lens ** 2, 0.0, 1.0)
    d = np.hypot(*(a + f[:, None] * seg - p0).T)
    ahead = np.cos(np.arctan2(seg[:, 1], seg[:, 0]) - heading) > 0.0
    i = int(np.argmin(np.where(ahead, d, np.inf))) if ahead.any() else int(np.argmin(d))
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    s0 = cum[i] + f[i] * lens[i]
    s = np.arange(s0, cum[-1] + 1e-9, step)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lens) - 1)
    u = seg[k] / lens[k][:, None]
    xy = a[k] + u * (s - cum[k])[:, None]
    return xy, np.arctan2(u[:, 1], u[:, 0]), s - s0


# ----------------------------------------------------------------------------- intervals
def _interval_mid(iv: Any) -> tuple[float, float]:
    return 0.5 * (float(iv.start) + float(iv.end)), 0.5 * (float(iv.end) - float(iv.start))


def _angle_mid(iv: Any) -> tuple[float, float]:
    width = (float(iv.end) - float(iv.start)) % (2.0 * math.pi)
    if width == 0.0 and float(iv.end) != float(iv.start):
        width = 2.0 * math.pi
    return float(wrap_angle(float(iv.start) + 0.5 * width)), 0.5 * width


# ----------------------------------------------------------------------------- the mapping
def goal_mapping(world: Any, start: np.ndarray, defaults: Tolerances = Tolerances()
                 ) -> GoalMapping:
    """The planner's waypoint, tolerances and stop rule for the first goal state of
    ``world.problem`` (a :class:`~nnsample.world.commonroad.CommonRoadWorld`; module
    docstring), from ``start`` ``[x, y, phi, v]``."""
    goal = world.problem.goal.state_list[0]
    where = f"{world.path}: <planningProblem id=\"{world.problem.planning_problem_id}\"> <goalState>"
    notes: list[str] = []
    net = world.cr.lanelet_network
    tr = goal.time_step
    t_lo = max((float(tr.start) - world.t0_step) * world.dt, 0.0)
    t_mid = (0.5 * (float(tr.start) + float(tr.end)) - world.t0_step) * world.dt
    # orientation and velocity first: the box set depends on the heading tolerance
    phi = None
    if getattr(goal, "orientation", None) is not None:
        phi, phi_tol = _angle_mid(goal.orientation)
        if phi_tol <= 0.0:
            raise ValueError(f"{where} <orientation>: the interval [{goal.orientation.start:g}, "
                             f"{goal.orientation.end:g}] has zero width; no state hits it")
    else:
        phi_tol = defaults.phi
    standstill = False
    if getattr(goal, "velocity", None) is not None:
        lo, hi = float(goal.velocity.start), float(goal.velocity.end)
        if hi == 0.0 and lo <= 0.0:
            standstill, v, v_tol = True, 0.0, defaults.v
            notes.append(f"goal velocity [{lo:g}, 0]: a standstill (approach at 0 +- "
                         f"{defaults.v:.3g} m/s, then brake to v = 0 inside the region)")
        else:
            v, v_tol = _interval_mid(goal.velocity)
            if v_tol <= 0.0:
                raise ValueError(f"{where} <velocity>: the interval [{lo:g}, {hi:g}] has zero "
                                 "width; no state hits it (only [0, 0], a standstill, is allowed)")
    else:
        v, v_tol = float(start[3]), defaults.v
        notes.append("no goal velocity: the initial speed")
    xi, eta = defaults.xi, defaults.eta
    if getattr(goal, "position", None) is not None:
        xy, heading, f, more = _place(world, goal.position, start, phi, phi_tol, xi, eta, t_lo,
                                      where)
        notes += more
        xi, eta = xi * f, eta * f
    else:
        xy, heading = follow_lanes(net, start[:2], float(start[2]), float(start[3]) * max(t_mid, 0.0))
        notes.append(f"no goal position: the lanes followed at the initial speed for {t_mid:g} s")
    if phi is None:
        phi = heading
        notes.append("no goal orientation: the direction of the path at the waypoint")
    wp = np.array([xy[0], xy[1], phi, v])
    return GoalMapping(wp, Tolerances(xi=xi, eta=eta, phi=phi_tol, v=v_tol), standstill,
                       tuple(notes))


def _place(world: Any, position: Any, start: np.ndarray, phi: float | None, phi_tol: float,
           xi: float, eta: float, t_lo: float, where: str
           ) -> tuple[np.ndarray, float, float, list[str]]:
    """(waypoint position, heading there, scale of xi and eta, notes) for a goal position."""
    import shapely

    notes: list[str] = []
    members = [g.buffer(-GOAL_INSET_M) for g in members_of(position)]
    members = [g for g in members if not g.is_empty]
    try:
        path = route_path(world.cr, world.problem)
    except Exception as exc:  # no start lanelet, no route, no reference path
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        far = max(math.hypot(x - start[0], y - start[1]) for x, y in np.asarray(
            shapely_of(position).envelope.exterior.coords))
        path = lane_path(world.cr.lanelet_network, start[:2], float(start[2]), far + 50.0)
        notes.append(f"no route (commonroad-route-planner: {reason}): the lanes followed from "
                     "the start")
    pts, heads, s = _along(path, np.asarray(start[:2], float), float(start[2]), PATH_STEP_M)
    inside = np.zeros(len(pts), dtype=bool)
    for g in members:
        inside |= shapely.contains_xy(g, pts[:, 0], pts[:, 1])
    idx = np.flatnonzero(inside)
    # where the start is when the time interval opens (at its initial speed)
    best = _best(members, pts[idx], heads[idx], s[idx], phi, phi_tol, xi, eta,
                 float(start[3]) * t_lo)
    if best is not None:
        k, f = best
        if f < 1.0:
            notes.append(f"the tolerance box fits nowhere in the goal region along the path: xi "
                         f"and eta scaled by {f:.3g}")
        return pts[idx[k]], float(heads[idx[k]]), f, notes
    # the path misses the region: its centre
    c = _centre_of(position)[0]
    lane = lane_direction(world.cr.lanelet_network, c, float(start[2]))
    heading = lane[1] if lane is not None else math.atan2(c[1] - start[1], c[0] - start[0])
    best = _best(members, c[None], np.array([heading]), np.zeros(1), phi, phi_tol, xi, eta, 0.0)
    if best is None:
        raise ValueError(f"{where} <position>: the goal position has no interior around its "
                         f"centre {c.tolist()} (narrower than {2 * GOAL_INSET_M:g} m there)")
    notes.append("the reference path does not pass through the goal region: its centre"
                 + ("" if best[1] == 1.0 else f", xi and eta scaled by {best[1]:.3g}"))
    return c, heading, best[1], notes


def _best(members: list[Any], pts: np.ndarray, heads: np.ndarray, s: np.ndarray,
          phi: float | None, phi_tol: float, xi: float, eta: float, target: float
          ) -> tuple[int, float] | None:
    """(index, scale of xi and eta) of the candidate waypoint where the box set fits in a
    member, nearest to arc length ``target``: of those where the full box fits, else of those
    where the largest (bisected) box fits; None where none fits at any scale."""
    if not len(pts):
        return None
    local = box_set(xi, eta, phi_tol)
    hd = heads if phi is None else np.full(len(pts), phi)
    scale = np.ones(len(pts))
    ok = _fits(members, _placed(local, pts, hd, scale))
    if not ok.any():  # the largest box that fits somewhere: bisection on the scale
        lo, hi = np.zeros(len(pts)), np.ones(len(pts))
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            fit = _fits(members, _placed(local, pts, hd, mid))
            lo, hi = np.where(fit, mid, lo), np.where(fit, hi, mid)
        scale = lo
        if scale.max() <= 0.0:
            return None
        ok = scale >= 0.999 * scale.max()
    cand = np.flatnonzero(ok)
    k = int(cand[int(np.argmin(np.abs(s[cand] - target)))])
    return k, float(scale[k])
