"""Leader motions: piecewise-constant headings or waypoints, both as a table of segments.

Either way the leader's velocity is piecewise constant: ``velocity[k]`` (m/s) while
``t < until[k]`` (s) and after ``until[k-1]``, and zero after the last ``until``. In discrete
time the leader moves by explicit Euler like every other agent, with the velocity of the
segment that holds the step's start time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..util.compare import dataclass_equal
from ..util.errors import ParameterError


@dataclass(frozen=True, eq=False)
class LeaderPath:
    """The leader's start ``position`` (m, shape (3,)) and its segments.

    ``until`` (s, shape (K,)) is strictly increasing; ``velocity`` (m/s, shape (K, 3)).
    """

    __eq__ = dataclass_equal

    position: np.ndarray
    until: np.ndarray
    velocity: np.ndarray

    @property
    def max_speed(self) -> float:
        """Largest speed of any segment (m/s)."""
        if len(self.velocity) == 0:
            return 0.0
        return float(np.linalg.norm(self.velocity, axis=1).max())

    def velocity_at(self, t: float) -> np.ndarray:
        """Velocity at time ``t`` (s), m/s."""
        k = int(np.searchsorted(self.until, t, side="right"))
        return self.velocity[k].copy() if k < len(self.until) else np.zeros(3)


def from_segments(
    position: Sequence[float],
    speed: float,
    segments: Sequence[tuple[float, Sequence[float]]],
) -> LeaderPath:
    """Headings held until given times, then a stop.

    ``segments`` are ``(until, direction)`` pairs: the leader moves at ``speed`` (m/s) along
    ``direction`` (any length; a zero vector holds the leader still) until ``until`` (s).
    """
    until = np.array([float(u) for u, _ in segments])
    _check_increasing(until, "segments")
    velocity = np.zeros((len(segments), 3))
    for k, (_, direction) in enumerate(segments):
        d = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(d))
        velocity[k] = 0.0 if norm == 0.0 else speed * d / norm
    return LeaderPath(np.asarray(position, dtype=float), until, velocity)


def from_waypoints(
    position: Sequence[float], speed: float, waypoints: Sequence[Sequence[float]]
) -> LeaderPath:
    """Waypoints visited in order at ``speed`` (m/s) from ``position``, then a stop."""
    if speed <= 0.0:
        raise ParameterError("speed", f"must be > 0 to follow waypoints (got {speed:g})")
    points = np.vstack(
        [np.asarray(position, dtype=float), np.asarray(waypoints, dtype=float).reshape(-1, 3)]
    )
    legs = np.diff(points, axis=0)
    lengths = np.linalg.norm(legs, axis=1)
    keep = lengths > 0.0
    legs, lengths = legs[keep], lengths[keep]
    until = np.cumsum(lengths / speed)
    velocity = speed * legs / lengths[:, None] if len(legs) else np.zeros((0, 3))
    return LeaderPath(points[0], until, velocity)


def _check_increasing(until: np.ndarray, field: str) -> None:
    if len(until) and until[0] <= 0.0:
        raise ParameterError(f"{field}[1].until", f"must be > 0 (got {until[0]:g})")
    for k in range(1, len(until)):
        if until[k] <= until[k - 1]:
            raise ParameterError(
                f"{field}[{k + 1}].until",
                f"must be later than the previous segment's ({until[k]:g} <= {until[k - 1]:g})",
            )


@njit(cache=True)
def leader_velocity(until, velocity, t):
    """Leader velocity at time ``t``: ``velocity[k]`` for the first ``k`` with ``t < until[k]``,
    zero after the last."""
    for k in range(until.shape[0]):
        if t < until[k]:
            return velocity[k, 0], velocity[k, 1], velocity[k, 2]
    return 0.0, 0.0, 0.0
