"""The per-robot controller: what one follower runs on board, from what it senses alone."""

from __future__ import annotations

import zlib
from collections.abc import Hashable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from .law import control_law
from .parameters import Follower
from .selection import choose_target


class FollowerController:
    """One follower's controller: its parameters and state, stepped once per control tick.

    Parameters
    ----------
    follower : Follower
        The robot's parameters.
    robot_id : int
        This robot's own id; with ``seed`` it drives the random choice between agents that
        cross its spheres at the same instant.
    seed : int
        Seed of that choice.
    gains : {"paper", "corrected"}
        The gains of eq. 9 as printed (default) or corrected for Theorem 4; use the same as the
        scenario's ``[method] gains``.

    State: ``target`` (id of the agent followed, ``None`` until selected), ``u_prime``
    (``U'``, m/s), ``t_select`` (s, interpolated crossing instant, ``None`` until selected).

    Each :meth:`step` takes the ids and relative displacements ``x_j - x_self`` (m) of the
    agents within the sensing radius, and "up"; all vectors in one frame whose orientation
    does not change between ticks (for instance gravity-aligned with a fixed heading). The
    returned velocity command is in that frame.
    """

    def __init__(
        self, follower: Follower, robot_id: int = 0, seed: int = 0, gains: str = "paper"
    ) -> None:
        self.follower = follower
        self.gains = gains
        self.robot_id = int(robot_id)
        self.seed = int(seed)
        self.target: Hashable | None = None
        self.u_prime = 0.0
        self.t_select: float | None = None
        self.target_lost = False
        self._previous: dict[Hashable, np.ndarray] = {}
        self._previous_time: float | None = None

    def step(
        self,
        t: float,
        sensed: Mapping[Hashable, ArrayLike],
        up: ArrayLike = (0.0, 0.0, 1.0),
    ) -> np.ndarray:
        """Velocity command (m/s, shape (3,)) at time ``t`` (s).

        ``sensed`` maps the id of every agent within the sensing radius to its displacement
        ``x_j - x_self`` (m, shape (3,)). Before a target is selected the command is zero.
        If the target is ever out of sight (which the guarantees exclude) the command is zero
        and ``target_lost`` is set; the target is kept.
        """
        if self.target is None:
            self._select(t, sensed)
            if self.target is None:
                return np.zeros(3)
        if self.target not in sensed:
            self.target_lost = True
            return np.zeros(3)
        self.target_lost = False
        velocity, self.u_prime = control_law(
            self.follower,
            np.asarray(sensed[self.target], dtype=float),
            self.u_prime,
            up,
            self.gains,
        )
        return velocity

    def _select(self, t: float, sensed: Mapping[Hashable, ArrayLike]) -> None:
        current = {key: np.asarray(d, dtype=float) for key, d in sensed.items()}
        both = [key for key in current if key in self._previous]
        if self._previous_time is not None and both:
            f = self.follower
            index, tau = choose_target(
                np.array([_id_number(key) for key in both], dtype=np.int64),
                np.array([self._previous[key] for key in both]),
                np.array([current[key] for key in both]),
                f.sensing_radius,
                f.outer_radius,
                f.inner_radius,
                self.robot_id,
                self.seed,
            )
            if index is not None:
                self.target = both[[_id_number(key) for key in both].index(index)]
                self.t_select = self._previous_time + tau * (t - self._previous_time)
        self._previous = current
        self._previous_time = t


def _id_number(key: Hashable) -> int:
    """A stable non-negative integer for an agent id (ints stand for themselves)."""
    if isinstance(key, (int, np.integer)) and key >= 0:
        return int(key)
    return zlib.crc32(repr(key).encode())
