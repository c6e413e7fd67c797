"""Target selection in plain NumPy: the reference of :mod:`.selection_compiled`.

A resting follower ``i`` takes as its target the first agent that crosses its sphere of radius
``rho'_i`` (``outer_radius``) or ``rho''_i`` (``inner_radius``), in either direction, at
``t > 0``. Within a step of explicit Euler every agent moves on a straight line, so the
relative position ``d(tau) = d0 + tau (d1 - d0)``, ``tau`` in [0, 1], is exact and the crossing
instant is a root of ``|d(tau)|^2 = R^2``. Simultaneous crossings (within
:data:`TIE_TOLERANCE` of a step) are resolved by a seeded pseudo-random key.
"""

from __future__ import annotations

import numpy as np

TIE_TOLERANCE = 1e-12
"""Crossings closer than this (as a fraction of a step) are simultaneous."""

_MASK = (1 << 64) - 1
_GOLDEN, _MIX1, _MIX2 = 0x9E3779B97F4A7C15, 0xBF58476D1CE4E5B9, 0x94D049BB133111EB


def tie_key(seed: int, follower: int, candidate: int) -> int:
    """The seeded pseudo-random key ranking simultaneous candidates of ``follower``: the
    SplitMix64 finaliser of ``seed * golden ^ follower * mix1 ^ candidate * mix2 + golden``,
    in 64-bit unsigned arithmetic (Python integers masked to 64 bits)."""
    x = (seed * _GOLDEN) & _MASK
    x ^= (follower * _MIX1) & _MASK
    x ^= (candidate * _MIX2) & _MASK
    x = (x + _GOLDEN) & _MASK
    x = ((x ^ (x >> 30)) * _MIX1) & _MASK
    x = ((x ^ (x >> 27)) * _MIX2) & _MASK
    return x ^ (x >> 31)


def crossing_fractions(d0: np.ndarray, d1: np.ndarray, radius: np.ndarray | float) -> np.ndarray:
    """First crossing of the sphere ``radius`` (m) as a fraction of the step, per row.

    ``d0`` and ``d1`` are relative positions at the start and end of the step, shape
    ``(m, 3)``. Returns shape ``(m,)``: values in [0, 1], ``inf`` where there is no crossing.
    Inside means ``|d| < radius``; a chord entering and leaving within the step counts at its
    entry.
    """
    delta = d1 - d0
    qa = np.einsum("ij,ij->i", delta, delta)
    qb = 2.0 * np.einsum("ij,ij->i", d0, delta)
    r2 = np.asarray(radius, dtype=float) ** 2
    qc = np.einsum("ij,ij->i", d0, d0) - r2
    end = np.einsum("ij,ij->i", d1, d1) - r2
    disc = qb * qb - 4.0 * qa * qc
    sq = np.sqrt(np.maximum(disc, 0.0))
    moving = qa > 0.0
    leaving = moving & (qc < 0.0) & (end >= 0.0)
    entering = moving & (qc >= 0.0) & (end < 0.0)
    grazing = moving & (qc >= 0.0) & (end >= 0.0) & (qb < 0.0) & (-qb < 2.0 * qa) & (disc > 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # unused branches
        exit_root = np.where(qb >= 0.0, 2.0 * qc / (-qb - sq), (sq - qb) / (2.0 * qa))
        entry_root = 2.0 * qc / (sq - qb)
    tau = np.full(d0.shape[0], np.inf)
    tau = np.where(leaving, exit_root, tau)
    tau = np.where(entering | grazing, entry_root, tau)
    return np.where(np.isfinite(tau), np.clip(tau, 0.0, 1.0), np.inf)


def choose_target(
    candidate_ids: np.ndarray,
    d0: np.ndarray,
    d1: np.ndarray,
    sensing_radius: float,
    outer_radius: float,
    inner_radius: float,
    follower_id: int,
    seed: int,
) -> tuple[int | None, float]:
    """The target a resting follower picks this step, and the crossing fraction.

    ``candidate_ids`` (m,) are integer ids of other agents, ``d0``/``d1`` (m, 3) their
    relative positions at the start and end of the step. Only agents within
    ``sensing_radius`` (rho, m) at both ends count. Returns ``(None, inf)`` when nothing
    crossed.
    """
    if len(candidate_ids) == 0:
        return None, np.inf
    rho2 = sensing_radius**2
    sensed = (np.einsum("ij,ij->i", d0, d0) <= rho2) & (np.einsum("ij,ij->i", d1, d1) <= rho2)
    tau = np.minimum(
        crossing_fractions(d0, d1, outer_radius), crossing_fractions(d0, d1, inner_radius)
    )
    tau = np.where(sensed, tau, np.inf)
    earliest = tau.min()
    if not np.isfinite(earliest):
        return None, np.inf
    tied = np.flatnonzero(tau <= earliest + TIE_TOLERANCE)
    keys = [tie_key(int(seed), int(follower_id), int(candidate_ids[m])) for m in tied]
    winner = tied[int(np.argmin(keys))]
    return int(candidate_ids[winner]), float(earliest)
