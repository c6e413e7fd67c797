"""What the time plots share beyond their data: the leader's manoeuvres marked on the time axis,
and the envelope over followers that replaces one line each in large swarms."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes

if TYPE_CHECKING:  # annotations only: the result object is a layer above
    from ..method.leader import LeaderPath

BAND_ABOVE = 12
"""Above this many followers the indicator figures draw an envelope over followers (median,
5-95 % band, min-max, the worst follower's line named) instead of one line each."""


def manoeuvres(leader: LeaderPath, end: float) -> list[tuple[float, str]]:
    """The leader's manoeuvres up to ``end`` (s): (time in s, short label) at each change of
    segment (a turn, a change of speed, a stop); the label is the new heading, e.g. ``+z`` or
    ``stop``."""
    marks = []
    velocity = np.asarray(leader.velocity, dtype=float)
    for k, t in enumerate(np.asarray(leader.until, dtype=float)):
        if not 0.0 < t < end:
            continue
        after = velocity[k + 1] if k + 1 < len(velocity) else np.zeros(3)
        if k + 1 < len(velocity) and np.array_equal(after, velocity[k]):
            continue  # not a manoeuvre: the same velocity goes on
        marks.append((float(t), heading_label(after)))
    return marks


def heading_label(velocity: np.ndarray) -> str:
    """``stop``, an axis (``+x``, ``-z``) or the direction rounded to 2 decimals."""
    speed = float(np.linalg.norm(velocity))
    if speed == 0.0:
        return "stop"
    unit = velocity / speed
    axis = int(np.argmax(np.abs(unit)))
    if abs(unit[axis]) > 1.0 - 1e-9:
        return ("+" if unit[axis] > 0 else "-") + "xyz"[axis]
    return "(" + ", ".join(f"{c:.2g}" for c in unit) + ")"


def mark_manoeuvres(ax: Axes, marks: list[tuple[float, str]], labels: bool = True) -> None:
    """A thin grey vertical line at each manoeuvre, labelled at the top of ``ax``."""
    for t, label in marks:
        ax.axvline(t, color="0.45", lw=0.6, ls=":", zorder=0.5)
        if labels:
            ax.annotate(
                label,
                (t, 1.0),
                xycoords=ax.get_xaxis_transform(),
                xytext=(2, -2),
                textcoords="offset points",
                fontsize="x-small",
                color="0.3",
                va="top",
                ha="left",
            )


def envelope(times: np.ndarray, values: np.ndarray, ax: Axes, **style: object) -> None:
    """Median, 5-95 % band and min-max envelope over followers (``values`` (F, n), column
    ``j`` follower ``j + 1``), and the line of the follower that reaches the largest value,
    named in the legend. Frames where no follower has a value (NaN) are left blank."""
    some = np.any(np.isfinite(values), axis=1)
    stats = np.full((5, len(times)), np.nan)
    if some.any():
        stats[:, some] = np.nanpercentile(values[some], [0, 5, 50, 95, 100], axis=1)
    low, p5, median, p95, high = stats
    step = "pre" if style.get("drawstyle") == "steps-pre" else None
    band = {"lw": 0, "step": step, "color": "tab:blue"}
    ax.fill_between(times, low, high, alpha=0.15, label="min-max over followers", **band)
    ax.fill_between(times, p5, p95, alpha=0.35, label="5-95 % of followers", **band)
    ax.plot(times, median, color="tab:blue", lw=1.2, label="median", **style)
    if some.any():
        peaks = np.where(np.isfinite(values), values, -np.inf).max(axis=0)
        worst = int(np.argmax(peaks))
        label = f"worst: follower {worst + 1} (peak {peaks[worst]:.4g})"
        ax.plot(times, values[:, worst], color="tab:red", lw=0.9, label=label, **style)
