"""The target tree of a run: who follows whom, when each follower selected, and at what depth."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from ..frames.metrics import target_depths
from .marks import manoeuvres, mark_manoeuvres
from .style import follower_colors

if TYPE_CHECKING:  # annotations only: the result object is a layer above
    from ..results.result import SimulationResult

NAMED_MAX = 40
"""Up to this many followers each point is labelled with its follower number."""


def plot_target_tree(result: SimulationResult, ax: Axes | None = None) -> Figure:
    """The target tree: each follower ``i`` a point at (``t_select_i`` in s, its depth in links
    from the leader), joined to its target's point; the leader at (0, 0). Followers that never
    selected are counted in the title. The time axis ends shortly after the last selection;
    the leader's manoeuvres are marked on it."""
    if ax is None:
        fig = Figure(figsize=(7.5, 4.5), layout="constrained")
        ax = fig.add_subplot()
    fig = ax.figure
    n = result.scenario.n
    depth = target_depths(result.targets, result.t_select)
    when = np.where(np.isnan(result.t_select), np.nan, result.t_select)
    when[0] = 0.0
    placed = np.flatnonzero(depth[1:] > 0) + 1
    up = result.targets
    links = [((when[up[i]], depth[up[i]]), (when[i], depth[i])) for i in placed]
    width, alpha = (0.8, 1.0) if n <= NAMED_MAX else (0.4, 0.5)
    ax.add_collection(LineCollection(links, colors="0.55", linewidths=width, alpha=alpha, zorder=1))
    colors = np.array(follower_colors(n))
    size = 36 if n <= NAMED_MAX else 6
    ax.scatter(when[placed], depth[placed], c=colors[placed - 1], s=size, zorder=2)
    ax.scatter([0.0], [0.0], color="black", marker="D", s=50, zorder=3, label="leader")
    if n <= NAMED_MAX:
        for i in placed:
            ax.annotate(
                str(i),
                (when[i], depth[i]),
                xytext=(4, 3),
                textcoords="offset points",
                fontsize="small",
            )
    last = float(np.nanmax(when[placed])) if len(placed) else float(result.times[-1])
    end = min(float(result.times[-1]), 1.1 * last + 1.0)  # selections gather early
    ax.set_xlim(result.times[0], end)
    top = int(depth.max()) if len(placed) else 1
    ax.set_ylim(top + 0.6, -0.6)  # the leader on top, deeper followers below
    ax.set_yticks(range(top + 1))
    ax.set_ylabel("depth [links to the leader]")
    ax.set_xlabel(r"$t_\mathrm{select}$ [s]")
    ax.grid(alpha=0.3)
    mark_manoeuvres(ax, manoeuvres(result.scenario.leader, end))
    never = n - len(placed)
    title = f"Target tree: {len(placed)} of {n} followers joined, depth {top}"
    ax.set_title(title + (f" ({never} never selected a target)" if never else ""))
    ax.legend(loc="lower right", fontsize="small")
    return fig
