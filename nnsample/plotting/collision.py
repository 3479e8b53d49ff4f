"""The collision checks pictured (notebook 03): eq. (3)'s half-planes of the chassis with the
points inside and outside (:func:`halfplane_panel`), and what the swept check between two samples
covers (:func:`swept_panel`).  (Notebook 01 draws the paper's controls with
:func:`nnsample.plotting.experiments.controls_panel`; notebook 02 draws no figure.)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Polygon

from nnsample.world.collision import halfplanes
from nnsample.world.mission import Scenario
from nnsample.world.model import chassis_world


def halfplane_panel(ax: Axes, pose: Sequence[float], points_xy: np.ndarray, inside: np.ndarray,
                    scenario: Scenario, title: str = "") -> Axes:
    """Eq. (3) pictured: the chassis at ``pose`` with its half-planes' edges extended, points
    inside (collisions, red) and outside (grey); axes in metres."""
    poly = chassis_world(np.asarray(pose, float), scenario.vehicle)
    k = len(poly)
    for i in range(k):  # each edge, extended: the boundary line of one half-plane
        a, b = poly[i], poly[(i + 1) % k]
        e = (b - a) / np.linalg.norm(b - a)
        ax.plot(*np.array([a - 3 * e, b + 3 * e]).T, color="0.75", lw=0.7, ls="--")
    ax.add_patch(Polygon(poly, closed=True, fc="tab:blue", alpha=0.2, ec="tab:blue", lw=1.5))
    pts = np.asarray(points_xy)
    ins = np.asarray(inside, bool)
    ax.plot(pts[~ins, 0], pts[~ins, 1], ".", color="0.55", ms=2, label="outside")
    ax.plot(pts[ins, 0], pts[ins, 1], ".", color="red", ms=3, label="inside: collision")
    ax.plot(pose[0], pose[1], "k+", ms=8, label="CoG [x, y]")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(title or f"{len(halfplanes(scenario.vehicle.chassis))} half-planes A(φ), b(φ)",
                 fontsize=9)
    return ax


def swept_panel(ax: Axes, pose0: Sequence[float], pose1: Sequence[float], p0: np.ndarray,
                p1: np.ndarray, scenario: Scenario, n_between: int = 6) -> Axes:
    """Two consecutive samples of the chassis (at h in blue, at h + 1 in green; the poses in
    between dotted grey) and a moving point's path: what eq. (3) at the samples sees, and what
    the swept check covers.  Axes in metres."""
    pose0, pose1 = np.asarray(pose0, float), np.asarray(pose1, float)
    for i, f in enumerate(np.linspace(0.0, 1.0, n_between + 2)[1:-1]):
        ax.add_patch(Polygon(chassis_world((1 - f) * pose0 + f * pose1, scenario.vehicle),
                             closed=True, fc="none", ec="0.5", lw=0.5, ls=":",
                             label="poses in between" if i == 0 else None))
    for pose, lab, c in ((pose0, "chassis at h", "tab:blue"),
                         (pose1, "chassis at h + 1", "tab:green")):
        ax.add_patch(Polygon(chassis_world(pose, scenario.vehicle), closed=True, fc=c,
                             alpha=0.25, ec=c, lw=1.5, label=lab))
    p0, p1 = np.asarray(p0, float).reshape(-1, 2), np.asarray(p1, float).reshape(-1, 2)
    for a, b in zip(p0, p1, strict=True):
        ax.annotate("", xy=b, xytext=a, arrowprops=dict(arrowstyle="->", color="red", lw=1.2))
    ax.plot(p0[:, 0], p0[:, 1], "o", color="red", ms=4, label="point at h")
    ax.plot(p1[:, 0], p1[:, 1], "s", color="red", ms=4, label="point at h + 1")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3)
    ax.set_title("between two samples: outside at both, through the chassis in between",
                 fontsize=9)
    return ax
