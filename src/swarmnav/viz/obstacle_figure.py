"""A run through ``[[obstacles]]``: the trajectories seen from above (x, y) and from the side
(x, z), with every obstacle's outline and the outline ``avoidance.distance`` D beyond it.

Every obstacle is convex, so its outline in a view is the convex hull of the projection of
points on it (:func:`obstacle_points`); the outline D beyond it is that of the projection
widened by a disc of radius D (the projection of the obstacle widened by a ball). A
half-space ``plane`` covers the whole view unless its normal lies in the view's plane; there
it is the part of the view on its solid side, else it is named in the title only.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon
from scipy.spatial import ConvexHull

from ..method.avoidance import Obstacle
from .style import drawn_followers, follower_colors

if TYPE_CHECKING:  # annotations only: the result object is a layer above
    from ..results.result import SimulationResult

VIEWS = {"from above": (0, 1), "from the side": (0, 2)}
"""Each panel's name and the coordinates it shows (x, y and x, z)."""
OUTLINE_POINTS = 96
"""Points on each circle sampled of a sphere or a cylinder, and on the disc of radius D."""
_SOLID = {"facecolor": "0.55", "edgecolor": "0.25", "alpha": 0.55, "zorder": 1}
_MARGIN = {"facecolor": "none", "edgecolor": "0.35", "linestyle": "--", "lw": 0.8, "zorder": 1}
_PAD = 0.05  # of the larger extent, around what is drawn
_LABEL_GAP = 0.03


def plot_obstacles(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """Every agent's trajectory (m) and the obstacles, from above and from the side (one
    panel each; the view from above alone on ``ax`` when it is given). The leader is a thick
    black line and followers keep their colours (:func:`~.style.drawn_followers` of them);
    their start points are dots, their end points squares. Obstacles are grey and numbered as in the
    report, each with a dashed outline D beyond it."""
    if ax is None:
        fig = Figure(figsize=(8.5, 9.0), layout="constrained")
        panels = fig.subplots(2, 1)
    else:
        fig, panels = ax.figure, [ax]
    spec = result.scenario.avoidance
    obstacles = spec.obstacles if spec is not None else ()
    distance = spec.distance if spec is not None else 0.0
    for panel, (name, axes) in zip(panels, VIEWS.items(), strict=False):
        hidden = _draw_view(result, panel, axes, obstacles, distance)
        panel.set_title(name, fontsize="medium")
        if hidden:
            note = f"plane {', '.join(map(str, hidden))}: spans this whole view, not drawn"
            panel.text(0.01, 0.01, note, transform=panel.transAxes, fontsize="x-small")
    panels[0].legend(loc="best", fontsize="small")
    fig.suptitle(f"Trajectories and obstacles (dashed: D = {distance:g} m beyond each)")
    return fig


def _draw_view(
    result: SimulationResult,
    ax: Axes,
    axes: tuple[int, int],
    obstacles: tuple[Obstacle, ...],
    distance: float,
) -> list[int]:
    """One panel; returns the numbers of the planes that span it (not drawn)."""
    p = np.asarray(result.positions)[:, :, axes]
    colors = follower_colors(result.scenario.n)
    for i in drawn_followers(result.scenario.n):
        ax.plot(*p[:, i].T, color=colors[i - 1], lw=0.9, zorder=2)
    ax.plot(*p[:, 0].T, color="black", lw=2.2, label="leader", zorder=3)
    ax.scatter(*p[0, 1:].T, c=colors, s=10, zorder=4, label="start")
    ax.scatter(*p[-1, 1:].T, c=colors, s=12, marker="s", zorder=4, label="end")
    shapes, labels = [], {}
    for number, obstacle in enumerate(obstacles, start=1):
        if obstacle.shape != "plane":
            outline = obstacle_points(obstacle)[:, axes]
            shapes.append(outline)
            labels[number] = _outline(ax, outline, distance)
    box = _limits(ax, np.concatenate([p.reshape(-1, 2), *shapes]))
    hidden = []
    for number, obstacle in enumerate(obstacles, start=1):
        if obstacle.shape == "plane":
            centre = _half_plane(ax, obstacle, axes, box)
            if centre is None:
                hidden.append(number)
            else:
                labels[number] = centre
    _number(ax, labels, float(np.ptp(box, axis=0).max()))
    ax.set_xlabel("xyz"[axes[0]] + " [m]")
    ax.set_ylabel("xyz"[axes[1]] + " [m]")
    ax.set_aspect("equal")
    return hidden


def obstacle_points(obstacle: Obstacle) -> np.ndarray:
    """Points (m, shape (m, 3)) whose convex hull, projected on any coordinate plane, is
    the projection of the obstacle (all but a ``plane``): a box's corners; a sphere's three
    great circles in the coordinate planes (its outline in each); a cylinder's two end
    circles."""
    v = obstacle.values
    if obstacle.shape == "box":
        corners = np.array(np.meshgrid(*zip(v["min"], v["max"], strict=True))).reshape(3, -1)
        return corners.T.astype(float)
    angles = np.linspace(0.0, 2.0 * np.pi, OUTLINE_POINTS, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    if obstacle.shape == "sphere":
        eye = np.eye(3)
        circles = [ring @ eye[[a, b]] for a, b in ((0, 1), (0, 2), (1, 2))]
        return np.asarray(v["center"]) + v["radius"] * np.concatenate(circles)
    axis = np.asarray(v["axis"], dtype=float)
    axis /= np.linalg.norm(axis)
    across = np.linalg.svd(axis[None])[2][1:]  # two unit vectors across the axis
    circle = np.asarray(v["base"]) + v["radius"] * (ring @ across)
    return np.concatenate([circle, circle + v["height"] * axis])


def _outline(ax: Axes, points: np.ndarray, distance: float) -> np.ndarray:
    """The obstacle's projected hull, filled, and the hull D beyond, dashed; returns the
    hull's centre."""
    hull = points[ConvexHull(points).vertices]
    ax.add_patch(Polygon(hull, closed=True, **_SOLID))
    if distance > 0.0:
        angles = np.linspace(0.0, 2.0 * np.pi, OUTLINE_POINTS, endpoint=False)
        disc = distance * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        wide = (hull[:, None, :] + disc[None]).reshape(-1, 2)
        ax.add_patch(Polygon(wide[ConvexHull(wide).vertices], closed=True, **_MARGIN))
    return hull.mean(axis=0)


def _number(ax: Axes, labels: dict[int, np.ndarray], span: float) -> None:
    """Each obstacle's number at its centre, but where an earlier number is closer than
    :data:`_LABEL_GAP` of the view's ``span`` (m): obstacles in line in this view."""
    placed: list[np.ndarray] = []
    for number, centre in labels.items():
        near = [np.linalg.norm(centre - other) < _LABEL_GAP * span for other in placed]
        if np.isfinite(centre).all() and not any(near):
            ax.text(*centre, str(number), ha="center", va="center", fontsize="small", zorder=5)
            placed.append(centre)


def _limits(ax: Axes, points: np.ndarray) -> np.ndarray:
    """Limits around ``points`` (2-D), padded; returns the box's corners, counter-clockwise."""
    finite = points[np.all(np.isfinite(points), axis=1)]
    lo, hi = finite.min(axis=0), finite.max(axis=0)
    pad = _PAD * max(float((hi - lo).max()), 1.0)
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


def _half_plane(
    ax: Axes, obstacle: Obstacle, axes: tuple[int, int], box: np.ndarray
) -> np.ndarray | None:
    """The solid side of a plane within the view's ``box``, filled; returns its centre (NaN
    when it lies wholly beyond the view), or None when its normal leaves the view's plane
    (the half-space then spans the whole view)."""
    normal = np.asarray(obstacle.values["normal"], dtype=float)
    normal /= np.linalg.norm(normal)
    dropped = 3 - sum(axes)
    if abs(normal[dropped]) > 1e-9:
        return None
    inside = _clip(box, normal[list(axes)], np.asarray(obstacle.values["point"])[list(axes)])
    if len(inside) < 3:  # wholly beyond the view
        return np.full(2, np.nan)
    ax.add_patch(Polygon(inside, closed=True, **_SOLID))
    return inside.mean(axis=0)


def _clip(polygon: np.ndarray, normal: np.ndarray, point: np.ndarray) -> np.ndarray:
    """The part of a convex ``polygon`` (2-D, in order) where ``normal . (q - point) <= 0``
    (one step of Sutherland-Hodgman)."""
    side = (polygon - point) @ normal
    kept: list[np.ndarray] = []
    for k in range(len(polygon)):
        after = (k + 1) % len(polygon)
        if side[k] <= 0.0:
            kept.append(polygon[k])
        if (side[k] <= 0.0) != (side[after] <= 0.0):  # the edge crosses the line
            share = side[k] / (side[k] - side[after])
            kept.append(polygon[k] + share * (polygon[after] - polygon[k]))
    return np.array(kept).reshape(-1, 2)
