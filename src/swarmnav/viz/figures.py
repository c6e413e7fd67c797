"""The figures of the paper's Fig. 5, drawn from a run's result
(:class:`~swarmnav.results.result.SimulationResult`).

Every function draws on ``ax`` (a new figure when None) and returns the matplotlib
:class:`~matplotlib.figure.Figure`. Only the object-oriented API is used, and figures are
built as plain :class:`~matplotlib.figure.Figure` objects, so no GUI backend is needed and
nothing is kept in pyplot's global state.

Symbols: follower ``i`` is agent ``i`` (the leader is agent 0), ``r_i`` the distance (m) to its
target, ``rho_i`` its ``sensing_radius`` (m), ``u_i`` its velocity (m/s), ``A_i`` its
``max_accel`` (m/s^2), ``U_leader`` the leader speed bound (m/s, eq. 2) and ``theta_i`` the
angle (rad in the result, degrees on the plot) from the world "up" ``e_z`` to the direction of
the target. Every follower keeps one colour across all figures.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..util.atomic import atomic_path
from .marks import BAND_ABOVE, envelope, manoeuvres, mark_manoeuvres
from .obstacle_figure import plot_obstacles
from .style import LEGEND_MAX, drawn_followers, follower_colors
from .tree_figure import plot_target_tree

if TYPE_CHECKING:  # annotations only: the result object is a layer above
    from ..results.result import SimulationResult

FORMATS = ("png", "svg", "pdf")
_FIGSIZE = (7.5, 4.0)


def _axes(ax: Axes | None, projection: str | None = None) -> tuple[Figure, Axes]:
    """``ax`` and its figure, or a new constrained-layout figure with one axes."""
    if ax is None:
        fig = Figure(figsize=_FIGSIZE if projection is None else (7.5, 6.0), layout="constrained")
        ax = fig.add_subplot(projection=projection)
    return ax.figure, ax


def _key(fig: Figure, ax: Axes, n: int) -> None:
    """A legend outside the axes for ``n <= 10`` followers, else a colour bar 'follower'
    (no colour bar on indicator figures drawn as a summary band)."""
    if n <= LEGEND_MAX or (n > BAND_ABOVE and ax.name != "3d"):
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", frameon=False)
        return
    mappable = ScalarMappable(Normalize(1, n), colormaps["viridis"])
    shrink = 0.7 if ax.name == "3d" else 1.0
    ticks = MaxNLocator(integer=True)
    fig.colorbar(mappable, ax=ax, label="follower", pad=0.02, shrink=shrink, ticks=ticks)
    pairs = zip(*ax.get_legend_handles_labels(), strict=True)
    others = [(h, lab) for h, lab in pairs if not lab.startswith("follower")]
    if others:  # leader, start, bound: too few to need the outside position
        ax.legend(*zip(*others, strict=True), loc="upper right", fontsize="small")


def _follower_lines(
    result: SimulationResult, values: np.ndarray, ax: Axes, **style: object
) -> None:
    """Plot ``values[:, i]`` against time for every follower ``i``, labelled ``follower i``
    (or, above :data:`~swarmnav.viz.marks.BAND_ABOVE` followers, an envelope over followers
    with the worst one named), with the leader's manoeuvres marked."""
    if result.scenario.n > BAND_ABOVE:
        envelope(result.times, values[:, 1:], ax, **style)
    else:
        for i, color in enumerate(follower_colors(result.scenario.n), start=1):
            ax.plot(result.times, values[:, i], color=color, lw=1.0, label=f"follower {i}", **style)
    _time_axis(result, ax)


def _time_axis(result: SimulationResult, ax: Axes, labels: bool = True) -> None:
    """Label ``ax``'s time axis (s), fit it to the run and mark the leader's manoeuvres."""
    ax.set_xlabel("t [s]")
    ax.set_xlim(result.times[0], result.times[-1])
    ax.grid(alpha=0.3)
    mark_manoeuvres(ax, manoeuvres(result.scenario.leader, result.times[-1]), labels)


def _ratio_plot(
    result: SimulationResult,
    values: np.ndarray,
    ylabel: str,
    title: str,
    ax: Axes | None,
    fit: bool = False,
    before_key: Callable[[Axes], None] | None = None,
    maxima: tuple[np.ndarray, np.ndarray] | None = None,
    **style: object,
) -> Figure:
    """A dimensionless indicator per follower against time, with its bound 1 dashed.

    With ``fit`` the y-axis is fitted to the data when its peak is under half the bound, and
    the bound, then above the axis, is named at the top with the peak's share of it.
    ``before_key`` draws more on the axes before the legend is made. ``maxima`` (per agent,
    shape (n+1,) each: the actual and the commanded maximum over the run) are marked at the
    right edge (:func:`_maxima_marks`).
    """
    fig, ax = _axes(ax)
    _follower_lines(result, values, ax, **style)
    ax.axhline(1.0, color="black", ls="--", lw=1.0, label="bound 1")
    shown = [values[:, 1:]] + ([] if maxima is None else [m[1:] for m in maxima])
    finite = np.concatenate([v[np.isfinite(v)].ravel() for v in shown])
    peak = float(finite.max()) if finite.size else 0.0
    top = max(1.0, peak)
    if fit and 0.0 < peak < 0.5:
        _bound_above(ax, peak)
        ax.set_ylim(-0.02 * peak, 1.25 * peak)  # room for the note above the peak
    else:
        ax.set_ylim(-0.02 * top, 1.08 * top)  # a follower at rest (ratio 0) stays visible
    if maxima is not None:
        _maxima_marks(result, ax, *maxima)
    if before_key is not None:
        before_key(ax)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    _key(fig, ax, result.scenario.n)
    return fig


def _command_maxima(
    actual: np.ndarray, command: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(actual, command)`` maxima per agent when they differ (imperfect robots), else None:
    an ideal robot's velocity is its command, and its figures stay the paper's."""
    if command is None or np.array_equal(actual, command, equal_nan=True):
        return None
    return actual, command


def _maxima_marks(
    result: SimulationResult, ax: Axes, actual: np.ndarray, command: np.ndarray
) -> None:
    """Each follower's maximum over the run at the right edge of ``ax``: of its actual
    velocity (a ring) and of its command (a cross), in its colour; above
    :data:`~swarmnav.viz.marks.BAND_ABOVE` followers the largest of each, in black."""
    n = result.scenario.n
    actual, command = actual[1:], command[1:]
    colors = follower_colors(n)
    if n > BAND_ABOVE:
        actual, command = np.nanmax(actual, keepdims=True), np.nanmax(command, keepdims=True)
        colors = ["k"]
    end = np.full(len(actual), result.times[-1])
    where = {"s": 40, "clip_on": False, "zorder": 5}
    ax.scatter(end, actual, marker="o", facecolors="none", edgecolors=colors, **where)
    ax.scatter(end, command, marker="x", c=colors, **where)
    ax.scatter([], [], marker="o", facecolors="none", edgecolors="gray", label="max, actual")
    ax.scatter([], [], marker="x", c="gray", label="max, commanded")


def _bound_above(ax: Axes, peak: float) -> None:
    """A note at the top of ``ax``: the bound 1 is above the fitted axis."""
    ax.annotate(
        f"bound 1 is above the axis: the peak {peak:.3g} is {100 * peak:.0f} % of it",
        (0.5, 1.0),
        xycoords="axes fraction",
        xytext=(0, -3),
        textcoords="offset points",
        ha="center",
        va="top",
        fontsize="small",
        bbox={"boxstyle": "round", "fc": "white", "ec": "0.6", "alpha": 0.9},
    )


def plot_trajectories(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """Fig. 5(a): 3D trajectories (m) of every agent.

    The leader is a thick black line, followers use their colours; every start point is a
    dot and every end point a square. The leader's path carries a tick (a small black dot,
    labelled with its time) at each manoeuvre. Above
    :data:`~swarmnav.viz.style.LINES_MAX` followers only an evenly spread subset is drawn as
    lines. ``ax``, when given, must be a 3D axes. The three axes have equal scales (a metre is
    as long on each).
    """
    fig, ax = _axes(ax, projection="3d")
    p = result.positions
    colors = follower_colors(result.scenario.n)
    for i in drawn_followers(result.scenario.n):
        ax.plot(*p[:, i].T, color=colors[i - 1], lw=1.0, label=f"follower {i}")
    ax.plot(*p[:, 0].T, color="black", lw=2.5, label="leader")
    ax.scatter(
        *p[0, 1:].T, c=colors, s=18 if result.scenario.n <= BAND_ABOVE else 4, depthshade=False
    )
    ax.scatter(*p[0, 0], color="black", s=30, depthshade=False)
    ax.scatter([], [], [], facecolor="none", edgecolor="gray", label="start")
    _ends_and_ticks(result, ax, colors)
    _equal_scales(ax, p.reshape(-1, 3))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("Trajectories")
    _key(fig, ax, result.scenario.n)
    return fig


def _ends_and_ticks(result: SimulationResult, ax: Axes, colors: np.ndarray) -> None:
    """End squares of the followers drawn as lines and of the leader, and the leader's position
    at each manoeuvre, labelled."""
    p = result.positions
    drawn = drawn_followers(result.scenario.n)
    ends = np.array(colors)[drawn - 1]
    size = 22 if result.scenario.n <= BAND_ABOVE else 8
    ax.scatter(*p[-1, drawn].T, c=ends, s=size, marker="s", depthshade=False)
    ax.scatter(*p[-1, 0], color="black", s=40, marker="s", depthshade=False)
    ax.scatter([], [], [], marker="s", color="gray", label="end")
    times = [t for t, _ in manoeuvres(result.scenario.leader, result.times[-1])]
    if not times:
        return
    frames = np.clip(np.searchsorted(result.times, times), 0, len(result.times) - 1)
    ax.scatter(*p[frames, 0].T, color="black", s=12, depthshade=False)
    for frame in frames:
        ax.text(*p[frame, 0], f" {result.times[frame]:g} s", fontsize="x-small", color="0.2")


def _equal_scales(ax: Axes, points: np.ndarray) -> None:
    """Limits around ``points`` (m) with a box aspect proportional to the data extents, so a
    metre is as long on every axis (a flat extent is kept at 5 % of the largest)."""
    finite = points[np.all(np.isfinite(points), axis=1)]
    lo, hi = finite.min(axis=0), finite.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    span = np.maximum(span, 0.05 * span.max())
    mid = (lo + hi) / 2
    half = 0.52 * span
    ax.set_xlim(mid[0] - half[0], mid[0] + half[0])
    ax.set_ylim(mid[1] - half[1], mid[1] + half[1])
    ax.set_zlim(mid[2] - half[2], mid[2] + half[2])
    ax.set_box_aspect(tuple(span), zoom=0.9)


def plot_distance_ratio(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """Fig. 5(b): distance indicator ``r_i / rho_i`` (dimensionless) against time (s).

    ``r_i`` (m) is the distance to the target, ``rho_i`` the ``sensing_radius`` (m); a line
    starts when its follower selects a target. Both sides of the guarantee are drawn:
    staying under the dashed bound 1 means the target is always sensed, staying over the
    dotted lower bound ``rho'''_i / rho_i`` (one per follower in its colour; above
    :data:`~swarmnav.viz.marks.BAND_ABOVE` followers the grey band of their range) means it
    never comes closer than ``rho'''_i``.
    """
    return _ratio_plot(
        result,
        result.distance_ratio,
        r"$r_i/\rho_i$  (dimensionless)",
        r"Distance indicator $r_i/\rho_i$, between $\rho'''_i/\rho_i$ and 1",
        ax,
        before_key=lambda axes: _lower_bounds(result, axes),
    )


def _lower_bounds(result: SimulationResult, ax: Axes) -> None:
    """The distance guarantee's lower side, ``rho'''_i / rho_i`` (dimensionless)."""
    lows = np.array([f.min_radius / f.sensing_radius for f in result.scenario.followers])
    if result.scenario.n > BAND_ABOVE:
        label = rf"range of $\rho'''_i/\rho_i$ ({lows.min():.2g}-{lows.max():.2g})"
        ax.axhspan(lows.min(), lows.max(), color="0.5", alpha=0.2, lw=0, label=label)
        return
    colors = follower_colors(result.scenario.n)
    for i, (low, color) in enumerate(zip(lows, colors, strict=True)):
        label = r"lower bounds $\rho'''_i/\rho_i$" if i == 0 else None
        ax.axhline(low, color=color, ls=":", lw=1.2, label=label)


def plot_speed_ratio(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """Fig. 5(c): speed indicator ``|u_i| / U_leader`` (dimensionless) against time (s).

    ``|u_i|`` (m/s) is the follower's speed, ``U_leader`` (m/s) the leader speed bound
    ``result.scenario.leader_speed_bound``; the dashed bound is 1.
    """
    return _ratio_plot(
        result,
        result.speed_ratio,
        r"$|u_i|/U_\mathrm{leader}$  (dimensionless)",
        rf"Speed indicator ($U_\mathrm{{leader}}$ = {result.scenario.leader_speed_bound:.4g} m/s)",
        ax,
        maxima=_command_maxima(result.max_speed_ratio, result.max_command_speed_ratio),
    )


def plot_accel_ratio(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """Fig. 5(d): acceleration indicator ``|du_i/dt| / A_i`` (dimensionless) against time (s).

    Draws ``result.accel_peak_ratio``: at each frame the largest ratio over every step since the
    previous frame (``|du_i/dt|`` in m/s^2, ``A_i`` the ``max_accel`` in m/s^2), as steps over
    that interval, so a peak between frames still shows. The dashed bound is 1.
    """
    return _ratio_plot(
        result,
        result.accel_peak_ratio,
        r"$|\dot{u}_i|/A_i$  (dimensionless, peak per frame)",
        r"Acceleration indicator $|\dot{u}_i|/A_i$",
        ax,
        fit=True,
        maxima=_command_maxima(result.max_accel_ratio, result.max_command_accel_ratio),
        drawstyle="steps-pre",
    )


def plot_theta(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """Fig. 5(e): ``theta_i`` in degrees (0..180) against time (s).

    ``theta_i`` is the angle from the world "up" ``e_z`` to the direction of the target
    (0: target straight above, 180: straight below); undefined (no line) before selection.
    """
    fig, ax = _axes(ax)
    _follower_lines(result, np.degrees(result.theta), ax)
    ax.set_ylim(0.0, 180.0)
    ax.set_yticks(np.arange(0.0, 181.0, 30.0))
    ax.set_ylabel(r"$\theta_i$ [deg]")
    ax.set_title(r"Angle $\theta_i$ from $e_z$ to the target")
    _key(fig, ax, result.scenario.n)
    return fig


def plot_swarm_metrics(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """Swarm metrics against time (s): four stacked panels sharing the time axis.

    Algebraic connectivity ``lambda_2`` of the mutual sensing graph (dimensionless; 0 when
    disconnected), the number of its connected components, the depth of the target tree
    (links) and the smallest distance between any two agents (m; the smallest ``min_radius``
    ``rho'''`` of the followers is dashed for scale). Frames where the mutual sensing graph is
    split are shaded red. See :mod:`swarmnav.frames.metrics`. ``ax``, when given, is replaced by the
    four panels in its place in the figure.
    """
    from ..frames.metrics import METRIC_LABELS, METRIC_NAMES, result_metrics

    if ax is None:
        fig = Figure(figsize=(7.5, 7.5), layout="constrained")
        grid = fig.add_gridspec(len(METRIC_NAMES), 1)
    else:
        fig, grid = ax.figure, ax.get_subplotspec().subgridspec(len(METRIC_NAMES), 1)
        ax.remove()
    values = result_metrics(result)
    evaluated = np.isfinite(values["components"])  # large swarms: every few frames only
    times = np.asarray(result.times)[evaluated]
    values = {name: v[evaluated] for name, v in values.items()}
    split = values["components"] > 1
    marks = manoeuvres(result.scenario.leader, result.times[-1])
    panels = []
    for row, name in enumerate(METRIC_NAMES):
        panel = fig.add_subplot(grid[row], sharex=panels[0] if panels else None)
        panels.append(panel)
        panel.plot(times, values[name], color="tab:blue", lw=1.2, drawstyle="steps-post")
        title, label = METRIC_LABELS[name]
        panel.set_title(title, fontsize="small", loc="left")
        panel.set_ylabel(label)
        panel.grid(alpha=0.3)
        if split.any():
            _shade(panel, times, split)
        if name in ("components", "tree_depth"):
            panel.yaxis.set_major_locator(MaxNLocator(integer=True))
        panel.set_ylim(bottom=0.0, top=max(1.0, 1.1 * float(np.nanmax(values[name]))))
        panel.tick_params(labelbottom=row == len(METRIC_NAMES) - 1)
        mark_manoeuvres(panel, marks, labels=row == 0)
    smallest = min(f.min_radius for f in result.scenario.followers)
    panels[-1].axhline(
        smallest,
        color="black",
        ls="--",
        lw=1.0,
        label=rf"smallest $\rho'''$ = {smallest:.3g} m: it bounds a follower and its target,"
        "\nnot any two agents (the method does not keep others apart)",
    )
    panels[-1].legend(loc="upper right", fontsize="small")
    panels[-1].set_xlabel("t [s]")
    panels[0].set_xlim(result.times[0], result.times[-1])
    fig.suptitle("Swarm metrics")
    return fig


def plot_min_pair_distance(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """The smallest distance (m) between any two agents, leader included, at each frame where
    it was evaluated, against time (s), with the avoidance distance ``D`` of the scenario's
    ``[avoidance]`` dashed (no two agents closer than it). See
    :mod:`swarmnav.frames.metrics` for the metric and :data:`AVOIDANCE_FIGURES`."""
    return plot_min_pair_distances({"least pair distance": result}, ax)


def plot_min_pair_distances(
    results: Mapping[str, SimulationResult], ax: Axes | None = None
) -> Figure:
    """:func:`plot_min_pair_distance` of several runs on one axes, each labelled by its key
    (runs of one leader path, such as a scenario with and without ``[avoidance]``: the
    manoeuvres marked are those of the first; each drawn thinner over the one before, so
    where two agree both show), and each run's ``D`` dashed."""
    from ..frames.metrics import result_metrics

    fig, ax = _axes(ax)
    tops = [0.0]
    for k, (label, result) in enumerate(results.items()):
        gaps = result_metrics(result)["min_pair_distance"]
        evaluated = np.isfinite(gaps)
        times = np.asarray(result.times)[evaluated]
        width = 1.2 + 1.2 * (len(results) - 1 - k)  # over the one before, thinner
        ax.plot(times, gaps[evaluated], color=f"C{k}", lw=width, label=label)
        tops += list(gaps[evaluated])
    distances = {r.scenario.avoidance.distance for r in results.values() if r.scenario.avoidance}
    for distance in sorted(distances):
        label = f"D = {distance:.3g} m"
        ax.axhline(distance, color="black", ls="--", lw=1.0, label=label)
    top = max([*distances, *tops])
    ax.set_ylim(bottom=0.0, top=1.1 * top if top > 0.0 else 1.0)
    ax.set_ylabel("distance [m]")
    ax.set_title("Least distance between two agents", fontsize="medium")
    _time_axis(next(iter(results.values())), ax)
    ax.legend(loc="best", fontsize="small")
    return fig


def _shade(ax: Axes, times: np.ndarray, where: np.ndarray) -> None:
    """Shade the frames where ``where`` holds (each until the next frame) in light red."""
    ax.fill_between(
        times,
        0,
        1,
        where=where,
        step="post",
        color="tab:red",
        alpha=0.15,
        lw=0,
        transform=ax.get_xaxis_transform(),
        label="sensing graph split",
    )


PlotFunction = Callable[["SimulationResult", "Axes | None"], "Figure"]

FIGURES: dict[str, PlotFunction] = {
    "trajectories": plot_trajectories,
    "distance_ratio": plot_distance_ratio,
    "speed_ratio": plot_speed_ratio,
    "accel_ratio": plot_accel_ratio,
    "theta": plot_theta,
    "swarm_metrics": plot_swarm_metrics,
    "target_tree": plot_target_tree,
}
"""Figure name -> plotting function: the paper's Fig. 5(a) to 5(e), then the swarm metrics and
the target tree."""

FILE_STEMS = {
    "trajectories": "fig5a_trajectories",
    "distance_ratio": "fig5b_distance_ratio",
    "speed_ratio": "fig5c_speed_ratio",
    "accel_ratio": "fig5d_accel_ratio",
    "theta": "fig5e_theta",
    "swarm_metrics": "fig6_swarm_metrics",
    "target_tree": "fig7_target_tree",
}
"""Figure name -> file name without extension."""
AVOIDANCE_FIGURES: dict[str, PlotFunction] = {"min_pair_distance": plot_min_pair_distance}
"""The figures of a scenario with ``[avoidance]`` only, after :data:`FIGURES`."""
FILE_STEMS["min_pair_distance"] = "fig8_min_pair_distance"
OBSTACLE_FIGURES: dict[str, PlotFunction] = {"obstacles": plot_obstacles}
"""The figures of a scenario with ``[[obstacles]]`` only, after :data:`AVOIDANCE_FIGURES`."""
FILE_STEMS["obstacles"] = "fig9_obstacles"


def figures_of(result: SimulationResult) -> dict[str, PlotFunction]:
    """The figures of ``result``: :data:`FIGURES`, :data:`AVOIDANCE_FIGURES` when its
    scenario has ``[avoidance]``, and :data:`OBSTACLE_FIGURES` when it has ``[[obstacles]]``."""
    spec = result.scenario.avoidance
    if spec is None:
        return FIGURES
    return {**FIGURES, **AVOIDANCE_FIGURES, **(OBSTACLE_FIGURES if spec.obstacles else {})}


def plot_all(result: SimulationResult) -> dict[str, Figure]:
    """Every figure of :func:`figures_of`, by name (what ``SimulationResult.plot()`` returns)."""
    return {name: plot(result, None) for name, plot in figures_of(result).items()}


def write_figures(
    result: SimulationResult, out_dir: str | os.PathLike[str], fmt: str = "png", dpi: int = 150
) -> list[Path]:
    """Write every figure of :func:`figures_of` into ``out_dir`` as ``<stem>.<fmt>``
    (:data:`FILE_STEMS`: ``fig5a_trajectories`` ... ``fig7_target_tree``, with
    ``[avoidance]`` ``fig8_min_pair_distance`` and with ``[[obstacles]]`` ``fig9_obstacles``).

    ``fmt`` is ``png``, ``svg`` or ``pdf``; ``dpi`` applies to raster output. ``out_dir`` is
    created if missing. Each file is written under a temporary name in ``out_dir`` and then
    renamed over the final one, so no half-written figure ever exists. Returns the paths in
    :func:`figures_of` order.
    """
    if fmt not in FORMATS:
        raise ValueError(f"fmt must be one of {', '.join(FORMATS)}, not {fmt!r}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, plot in figures_of(result).items():
        path = out / f"{FILE_STEMS[name]}.{fmt}"
        fig = plot(result, None)
        try:
            _save_atomically(fig, path, fmt, dpi)
        finally:
            fig.clear()
        paths.append(path)
    return paths


def _save_atomically(fig: Figure, path: Path, fmt: str, dpi: int) -> None:
    """Save ``fig`` under a temporary name beside ``path``, then rename it onto ``path``."""
    with atomic_path(path) as temporary:
        fig.savefig(temporary, format=fmt, dpi=dpi)
