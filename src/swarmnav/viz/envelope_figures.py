"""The figures of an operating envelope, drawn from its ``envelope.json`` data.

:func:`plot_axes`: per axis, the share of runs that held at each value with its 95 % interval,
and the safe edge. :func:`plot_grid`: the held share over sensing noise x leader speed factor,
with the curve where Theorem 1's margin is :data:`MARGIN_SIGMAS` noise standard deviations.
:func:`plot_separation`: along the avoidance distance D, the least distances between agents
and to obstacles against D, and each guarantee's largest ratio against its bound.
Figures are plain :class:`~matplotlib.figure.Figure` objects (no GUI backend, no pyplot state).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import NullLocator

MARGIN_SIGMAS = 3.0
"""The margin curve of :func:`plot_grid` is where Theorem 1's margin equals this many noise
standard deviations (per component, m)."""
_LOG_SPAN = 10.0  # positive values spanning this ratio or more are drawn on a log scale
_HELD_CMAP = "RdYlGn"


def axis_scale(values: Sequence[float]) -> tuple[str, dict[str, Any]]:
    """How to draw ``values`` along an axis: ``("log", {})`` when they are all positive and
    span a factor of 10 or more, ``("symlog", {"linthresh": smallest positive})`` when 0 is
    among them and the positive ones span that much, else ``("linear", {})``."""
    positive = [v for v in values if v > 0]
    wide = len(positive) > 1 and max(positive) / min(positive) >= _LOG_SPAN
    if wide and len(positive) == len(values):
        return "log", {}
    if wide and min(values) == 0.0:
        return "symlog", {"linthresh": min(positive), "linscale": 0.5}
    return "linear", {}


def _set_scale(ax: Axes, which: str, values: Sequence[float]) -> None:
    """The axis's scale from :func:`axis_scale`, ticks at ``values`` alone, and limits half a
    step beyond the first and last."""
    name, options = axis_scale(values)
    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)(name, **options)
    ticks = np.asarray(values, dtype=float)
    (ax.set_xticks if which == "x" else ax.set_yticks)(ticks, [f"{v:g}" for v in ticks])
    axis.set_minor_locator(NullLocator())
    edges = _edges(ticks, ax, which)
    (ax.set_xlim if which == "x" else ax.set_ylim)(edges[0], edges[-1])


def plot_axes(envelope: dict[str, Any]) -> Figure:
    """One panel per axis of ``envelope``: held share against the value, the 95 % interval
    as error bars, and the safe edge as a dotted line."""
    axes_data = envelope["axes"]
    count = max(len(axes_data), 1)
    columns = min(3, count)
    rows = -(-count // columns)
    fig = Figure(figsize=(4.2 * columns, 3.4 * rows), layout="constrained")
    panels = np.atleast_1d(fig.subplots(rows, columns, squeeze=False).ravel())
    for ax, (path, data) in zip(panels, axes_data.items(), strict=False):
        _axis_panel(ax, path, data)
    for ax in panels[len(axes_data) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"{envelope['scenario']}: share of runs in which every guarantee held "
        f"({envelope['runs_per_value']} runs per value, {envelope['duration']:g} s)"
    )
    return fig


def _axis_panel(ax: Axes, path: str, data: dict[str, Any]) -> None:
    values = np.array(data["values"], dtype=float)
    shares = np.array([np.nan if f is None else f for f in data["held_fraction"]], dtype=float)
    intervals = np.array([[np.nan] * 2 if i is None else i for i in data["interval"]], dtype=float)
    below = np.clip(shares - intervals[:, 0], 0.0, None)
    above = np.clip(intervals[:, 1] - shares, 0.0, None)
    ax.errorbar(values, shares, yerr=[below, above], fmt="o-", capsize=3, label="held, 95 % CI")
    edge_name = "safe_min" if "safe_min" in data else "safe_max"
    edge = data[edge_name]
    if edge is not None:
        ax.axvline(edge, color="C2", linestyle=":", label=f"{edge_name} = {edge:g}")
    _set_scale(ax, "x", values)
    ax.set_ylim(-0.05, 1.05)
    ax.tick_params(axis="x", labelrotation=30, labelsize="small")
    unit = f" [{data['unit']}]" if data["unit"] else ""
    ax.set_xlabel(path + unit)
    ax.set_ylabel("held [share of runs]")
    extra = ", ".join(f"{k} = {v}" for k, v in data["set"].items() if k != "simulation.duration")
    if extra:
        ax.set_title(extra, fontsize="small")
    ax.legend(fontsize="small", frameon=False, loc="best")


def plot_separation(envelope: dict[str, Any], path: str) -> Figure:
    """Two panels along axis ``path`` of ``envelope`` (the avoidance distance D, m): the least
    distance between two agents and from an agent to an obstacle over each value's runs
    (m), with the line ``distance = D`` (none of the filter's runs should fall below it), and
    the largest ``r/rho``, ``|u|/U_leader`` and ``|du/dt|/A`` over them, with the bound 1."""
    data = envelope["axes"][path]
    values = np.array(data["values"], dtype=float)
    fig = Figure(figsize=(9.0, 3.6), layout="constrained")
    near, ratios = fig.subplots(1, 2)
    for key, label, marker in (
        ("min_pair_distance", "two agents", "o"),
        ("min_obstacle_distance", "agent and obstacle", "s"),
    ):
        shown = _numbers(data[key])
        if np.isfinite(shown).any():
            near.plot(values, shown, marker=marker, label=label)
    near.plot(values, values, color="black", ls="--", lw=1.0, label="D")
    near.set_ylim(bottom=0.0)
    near.set_ylabel("least distance [m]")
    near.set_title("closest approach over the runs", fontsize="medium")
    drawn = []
    for name, label in (
        ("distance", "r/rho"),
        ("speed", "|u|/U_leader"),
        ("acceleration", "|du/dt|/A"),
    ):
        shown = _numbers(data["guarantees"][name]["max_ratio"])
        ratios.plot(values, shown, marker="o", label=label)
        drawn += list(shown[np.isfinite(shown)])
    ratios.axhline(1.0, color="black", ls="--", lw=1.0, label="bound")
    scale, options = axis_scale([*drawn, 1.0])  # a log scale when a ratio runs far off
    ratios.set_yscale(scale, **options)
    ratios.set_ylabel("largest ratio over the runs")
    ratios.set_title("each guarantee's margin", fontsize="medium")
    for ax in (near, ratios):
        _set_scale(ax, "x", values)
        ax.set_xlabel(f"{path} [{data['unit']}]")
        ax.legend(fontsize="small", frameon=False, loc="best")
    fig.suptitle(
        f"{envelope['scenario']}: along the avoidance distance D "
        f"({envelope['runs_per_value']} runs per value; D = 0: without [avoidance])"
    )
    return fig


def _numbers(values: Sequence[Any]) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def plot_grid(
    envelope: dict[str, Any],
    speed_factors: np.ndarray,
    margin: np.ndarray,
    sigmas: float = MARGIN_SIGMAS,
) -> Figure:
    """The held share over noise (rows) x leader speed factor (columns) of ``envelope``, each
    cell labelled ``held/runs``, and the curve ``noise = margin(f) / sigmas`` from Theorem 1's
    margin ``margin`` (m) at ``speed_factors``: below it every follower keeps at least
    ``sigmas`` noise standard deviations from its distance bounds."""
    grid = envelope["grid"]
    noise = np.array(grid["noise"], dtype=float)
    speed = np.array(grid["speed_factor"], dtype=float)
    shares = np.array(
        [[np.nan if f is None else f for f in row] for row in grid["held_fraction"]], dtype=float
    )
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.add_subplot()
    _set_scale(ax, "x", speed)
    _set_scale(ax, "y", noise)
    mesh = ax.pcolormesh(
        _edges(speed, ax, "x"), _edges(noise, ax, "y"), shares, cmap=_HELD_CMAP, vmin=0, vmax=1
    )
    fig.colorbar(mesh, ax=ax, label="held [share of runs]")
    for i, j in np.ndindex(shares.shape):
        label = f"{grid['held'][i][j]}/{grid['runs'][i][j]}"
        ax.text(speed[j], noise[i], label, ha="center", va="center", fontsize="small")
    kept = margin >= 0
    ax.plot(
        speed_factors[kept],
        margin[kept] / sigmas,
        color="k",
        linewidth=1.5,
        label=f"Theorem 1 margin = {sigmas:g} noise std (safer below)",
    )
    _set_scale(ax, "x", speed)  # again: plotting the curve moved the limits
    _set_scale(ax, "y", noise)
    ax.set_xlabel("leader speed factor f [x U_leader]")
    ax.set_ylabel("sensing noise std [m, per component]")
    fig.legend(fontsize="small", loc="outside lower center", frameon=False)
    ax.set_title(f"{envelope['scenario']}: every guarantee held, noise x leader speed")
    return fig


def _edges(values: np.ndarray, ax: Axes, which: str) -> np.ndarray:
    """Cell edges around ``values``: midway between neighbours in the axis's own scale, and
    as far again beyond the first and last."""
    forward, backward = _transforms(ax, which)
    scaled = forward(np.asarray(values, dtype=float))
    if len(scaled) == 1:
        return backward(scaled[0] + np.array([-0.5, 0.5]))
    middles = (scaled[1:] + scaled[:-1]) / 2.0
    first, last = 2.0 * scaled[0] - middles[0], 2.0 * scaled[-1] - middles[-1]
    return backward(np.concatenate([[first], middles, [last]]))


def _transforms(ax: Axes, which: str) -> tuple[Any, Any]:
    """The axis's scale as (forward, inverse) functions of arrays."""
    scale = ax.get_xscale() if which == "x" else ax.get_yscale()
    if scale == "linear":
        return (lambda x: x), (lambda x: x)
    transform = (ax.xaxis if which == "x" else ax.yaxis).get_transform()
    inverse = transform.inverted()
    return (
        lambda x: transform.transform(x.reshape(-1, 1)).ravel(),
        lambda x: inverse.transform(x.reshape(-1, 1)).ravel(),
    )
