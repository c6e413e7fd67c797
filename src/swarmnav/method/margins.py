"""Robust design margins from Theorem 1: how far from its bounds each follower settles.

Theorem 1 bounds a follower's distance to its target by ``rho' + U_leader / a_i`` from above
and ``rho'' - U_leader / a'_i`` from below, with ``a_i = V_i / (rho - rho')`` and
``a'_i = V_i / (rho'' - rho''')`` (eq. 9). At leader speed ``U_L`` the follower therefore keeps

- ``margin_outer = (rho - rho') (1 - U_L / V_i)`` (m) to its sensing radius ``rho``, and
- ``margin_inner = (rho'' - rho''') (1 - U_L / V_i)`` (m) to its minimum distance ``rho'''``.

With ``U_L = U_leader = min_i V_i`` the follower whose ``V_i`` is the minimum keeps no margin at
all: it may settle at ``r = rho`` up to rounding, and any imperfection (sensing noise, a missed
detection, a lagging velocity loop) can then push it out of range. The leader speed that leaves
at least ``m`` metres to every follower on both sides is ``min_i V_i (1 - m / h_i)`` with
``h_i = min(rho - rho', rho'' - rho''')``; no speed does when ``m >= h_i`` for some follower.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .parameters import Follower


def margins(
    followers: Sequence[Follower], leader_speed: float, gains: str = "paper"
) -> dict[str, np.ndarray]:
    """``margin_outer`` and ``margin_inner`` (m) of each follower at ``leader_speed`` (m/s),
    arrays over followers (index 0 is follower 1), under ``gains`` (a scenario's
    ``[method] gains``). Negative where ``leader_speed > V_i``: the theorem then bounds
    nothing."""
    share = 1.0 - leader_speed / np.array([f.gains_for(gains).V for f in followers])
    outer = np.array([f.sensing_radius - f.outer_radius for f in followers])
    inner = np.array([f.inner_radius - f.min_radius for f in followers])
    return {"margin_outer": outer * share, "margin_inner": inner * share}


def robust_leader_speed(
    followers: Sequence[Follower], margin: float, gains: str = "paper"
) -> float | None:
    """The fastest leader speed (m/s) that leaves at least ``margin`` metres between every
    follower and both of its distance bounds, ``min_i V_i (1 - margin / h_i)``; None when no
    positive speed does (``margin >= h_i`` for some follower). ``margin`` must be >= 0."""
    if not margin >= 0.0:
        raise ValueError(f"margin must be a number >= 0 (got {margin!r})")
    derived = [f.gains_for(gains) for f in followers]
    speeds = [g.V * (1.0 - margin / g.h) for g in derived]
    fastest = min(speeds)
    return float(fastest) if fastest > 0.0 else None
