"""Small multiples: one small panel per follower for an indicator, the followers nearest to the
bound first, as the alternative to the envelope of large swarms."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from ..util.atomic import atomic_path
from .marks import manoeuvres, mark_manoeuvres
from .style import follower_colors

if TYPE_CHECKING:  # annotations only: the result object is a layer above
    from ..results.result import SimulationResult

INDICATORS = {
    "distance_ratio": r"$r_i/\rho_i$",
    "speed_ratio": r"$|u_i|/U_\mathrm{leader}$",
    "accel_ratio": r"$|\dot{u}_i|/A_i$",
}
"""Indicator name -> its label (all dimensionless, bound 1)."""


def indicator_values(result: SimulationResult, indicator: str) -> np.ndarray:
    """The indicator's values (dimensionless, (F, n+1)): ``r/rho``, ``|u|/U_leader`` or the peak
    ``|du/dt|/A`` per frame."""
    if indicator not in INDICATORS:
        raise ValueError(f"indicator must be one of {', '.join(INDICATORS)}, not {indicator!r}")
    if indicator == "accel_ratio":
        return result.accel_peak_ratio
    return getattr(result, indicator)


def worst_followers(values: np.ndarray, count: int) -> np.ndarray:
    """Numbers of the ``count`` followers whose peak of ``values`` ((F, n+1)) is largest, the
    largest first (followers that never have a value last, by number)."""
    peaks = np.where(np.isfinite(values[:, 1:]), values[:, 1:], -np.inf).max(axis=0)
    order = np.argsort(-peaks, kind="stable")
    return order[:count] + 1


def plot_small_multiples(
    result: SimulationResult, indicator: str = "distance_ratio", count: int = 16
) -> Figure:
    """One panel per follower (the ``count`` with the largest peak, largest first) of
    ``indicator`` against time (s), sharing both axes, each with the bound 1 dashed, for the
    distance also the follower's lower bound ``rho'''_i / rho_i`` dotted, and the leader's
    manoeuvres."""
    values = indicator_values(result, indicator)
    chosen = worst_followers(values, count)
    columns = math.ceil(math.sqrt(len(chosen)))
    rows = math.ceil(len(chosen) / columns)
    fig = Figure(figsize=(2.2 * columns + 0.6, 1.6 * rows + 0.8), layout="constrained")
    axes = fig.subplots(rows, columns, sharex=True, sharey=True, squeeze=False).ravel()
    colors = follower_colors(result.scenario.n)
    marks = manoeuvres(result.scenario.leader, result.times[-1])
    for ax, i in zip(axes, chosen, strict=False):
        ax.plot(result.times, values[:, i], color=colors[i - 1], lw=1.0)
        ax.axhline(1.0, color="black", ls="--", lw=0.8)
        if indicator == "distance_ratio":
            f = result.scenario.followers[i - 1]
            ax.axhline(f.min_radius / f.sensing_radius, color="black", ls=":", lw=0.8)
        peak = np.nanmax(values[:, i]) if np.isfinite(values[:, i]).any() else float("nan")
        ax.set_title(f"follower {i} (peak {peak:.3g})", fontsize="small")
        ax.grid(alpha=0.3)
        mark_manoeuvres(ax, marks, labels=False)
    for ax in axes[len(chosen) :]:
        ax.set_visible(False)
    axes[0].set_xlim(result.times[0], result.times[-1])
    top = max(1.0, float(np.nanmax(values[:, chosen]))) if np.isfinite(values).any() else 1.0
    axes[0].set_ylim(-0.02 * top, 1.08 * top)
    fig.supxlabel("t [s]")
    fig.supylabel(INDICATORS[indicator] + "  (dimensionless)")
    fig.suptitle(f"{INDICATORS[indicator]}: the {len(chosen)} followers nearest the bound 1")
    return fig


def write_small_multiples(
    result: SimulationResult,
    out_dir: str | os.PathLike[str],
    fmt: str = "png",
    dpi: int = 150,
    count: int = 16,
) -> list[Path]:
    """Write :func:`plot_small_multiples` of each indicator into ``out_dir`` as
    ``multiples_<indicator>.<fmt>`` (each under a temporary name, then renamed)."""
    paths = []
    for indicator in INDICATORS:
        path = Path(out_dir) / f"multiples_{indicator}.{fmt}"
        fig = plot_small_multiples(result, indicator, count)
        try:
            with atomic_path(path) as temporary:
                fig.savefig(temporary, format=fmt, dpi=dpi)
        finally:
            fig.clear()
        paths.append(path)
    return paths
