"""Target selection compiled with Numba: the twin of :mod:`.selection`.

:func:`crossing_fraction` is the first instant a relative position moving linearly within a
step crosses a sphere; :func:`tie_key` ranks simultaneous crossings; :func:`select_target` is
the all-pairs selection of one follower, against which the time loop's grid-based selection
(:func:`swarmnav.engine.loop.select_step`) is tested. The tests hold these kernels to the
plain NumPy selection.

Agents are rows of ``(n + 1, 3)`` arrays: row 0 is the leader, row ``i`` follower ``i``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .parameters import INNER, OUTER, RHO

NO_TARGET = -1
TIE_TOLERANCE = 1e-12
"""Crossings closer than this (as a fraction of a step) are simultaneous."""


@njit(cache=True)
def tie_key(seed, follower, candidate):
    """Seeded pseudo-random key (SplitMix64) ranking simultaneous candidates of ``follower``."""
    x = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
    x ^= np.uint64(follower) * np.uint64(0xBF58476D1CE4E5B9)
    x ^= np.uint64(candidate) * np.uint64(0x94D049BB133111EB)
    x += np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True)
def crossing_fraction(d0x, d0y, d0z, d1x, d1y, d1z, radius):
    """First instant, as a fraction of the step in (0, 1], at which the relative position
    moving linearly from ``d0`` to ``d1`` crosses the sphere of ``radius``; ``inf`` if none.

    Inside means ``|d| < radius``. A chord that enters and leaves within the step counts, at
    its entry.
    """
    ddx, ddy, ddz = d1x - d0x, d1y - d0y, d1z - d0z
    qa = ddx * ddx + ddy * ddy + ddz * ddz
    qb = 2.0 * (d0x * ddx + d0y * ddy + d0z * ddz)
    r2 = radius * radius
    qc = d0x * d0x + d0y * d0y + d0z * d0z - r2
    end = d1x * d1x + d1y * d1y + d1z * d1z - r2
    if qa == 0.0:
        return math.inf
    disc = qb * qb - 4.0 * qa * qc
    if qc < 0.0:
        if end < 0.0:
            return math.inf
        sq = math.sqrt(max(disc, 0.0))
        if qb >= 0.0:
            tau = 2.0 * qc / (-qb - sq)
        else:
            tau = (sq - qb) / (2.0 * qa)
    else:
        if end >= 0.0 and (qb >= 0.0 or -qb >= 2.0 * qa or disc <= 0.0):
            return math.inf
        sq = math.sqrt(max(disc, 0.0))
        tau = 2.0 * qc / (sq - qb)
    return min(max(tau, 0.0), 1.0)


@njit(cache=True)
def _candidate_fraction(table, prev_pos, pos, i, j, rho2):
    """Crossing fraction of agent ``j`` through follower ``i``'s spheres; ``inf`` if none or
    if ``j`` is not sensed (within ``rho_i``) at both ends of the step."""
    d0x = prev_pos[j, 0] - prev_pos[i, 0]
    d0y = prev_pos[j, 1] - prev_pos[i, 1]
    d0z = prev_pos[j, 2] - prev_pos[i, 2]
    d1x = pos[j, 0] - pos[i, 0]
    d1y = pos[j, 1] - pos[i, 1]
    d1z = pos[j, 2] - pos[i, 2]
    if d0x * d0x + d0y * d0y + d0z * d0z > rho2 or d1x * d1x + d1y * d1y + d1z * d1z > rho2:
        return math.inf
    return min(
        crossing_fraction(d0x, d0y, d0z, d1x, d1y, d1z, table[i, OUTER]),
        crossing_fraction(d0x, d0y, d0z, d1x, d1y, d1z, table[i, INNER]),
    )


@njit(cache=True)
def select_target(table, prev_pos, pos, i, seed):
    """Target of resting follower ``i`` this step, or ``NO_TARGET``; also the crossing fraction.

    Candidates are the agents sensed (within ``rho_i``) at both ends of the step that cross
    ``rho'_i`` or ``rho''_i``; the earliest wins, and among those within
    :data:`TIE_TOLERANCE` of the earliest, the smallest :func:`tie_key`.
    """
    rho2 = table[i, RHO] * table[i, RHO]
    earliest = math.inf
    for j in range(pos.shape[0]):
        if j != i:
            earliest = min(earliest, _candidate_fraction(table, prev_pos, pos, i, j, rho2))
    if earliest == math.inf:
        return NO_TARGET, earliest
    best = NO_TARGET
    best_key = np.uint64(0)
    for j in range(pos.shape[0]):
        if (
            j == i
            or _candidate_fraction(table, prev_pos, pos, i, j, rho2) > earliest + TIE_TOLERANCE
        ):
            continue
        key = tie_key(seed, i, j)
        if best == NO_TARGET or key < best_key:
            best, best_key = j, key
    return best, earliest
