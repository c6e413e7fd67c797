"""The look shared by every figure, the viewer and the animations: follower colours, which
followers are drawn, and how long runs and large swarms are thinned."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import Normalize

LEGEND_MAX = 10  # up to this many followers: tab10 colours and a legend; beyond: a colour bar


LINES_MAX = 50
"""Above this many followers, the indicator figures draw a summary band (median, 5-95 %
range and the envelope of the extremes) instead of one line per follower, and the
trajectory figure draws :data:`LINES_MAX` followers (evenly spread by number) plus every
start point."""


def follower_colors(n: int) -> np.ndarray:
    """One RGBA colour per follower ``1..n``, shape ``(n, 4)`` (row 0 is follower 1): tab10
    up to 10 followers, viridis over the follower number beyond. Every figure, the viewer and
    the animations use these."""
    if n <= LEGEND_MAX:
        return np.asarray(colormaps["tab10"](np.arange(n)), dtype=float).reshape(n, 4)
    cmap, norm = colormaps["viridis"], Normalize(1, n)
    return np.asarray(cmap(norm(np.arange(1, n + 1))), dtype=float)


def drawn_followers(n: int) -> np.ndarray:
    """Follower numbers drawn as trajectory lines: all, or :data:`LINES_MAX` evenly spread."""
    if n <= LINES_MAX:
        return np.arange(1, n + 1)
    return np.unique(np.linspace(1, n, LINES_MAX).round().astype(int))


def evenly(values: np.ndarray, count: int) -> np.ndarray:
    """At most ``count`` of ``values``, evenly spread and keeping the first and last."""
    if len(values) <= count:
        return values
    return values[np.linspace(0, len(values) - 1, count).round().astype(int)]
