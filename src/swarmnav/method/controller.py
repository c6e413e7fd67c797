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
    on_lost_target : {"stop", "hold"}
        When the target is not sensed: a zero command (the paper), or, for ``lost_timeout``
        seconds, the law on the last sensed displacement moved by the robot's own motion
        since (then zero); a scenario's ``[control] on_lost_target``.
    lost_timeout : float
        Seconds a lost target is steered on with ``"hold"``.

    State: ``target`` (id of the agent followed, ``None`` until selected), ``u_prime``
    (``U'``, m/s), ``t_select`` (s, interpolated crossing instant, ``None`` until selected),
    ``target_lost`` (whether the target was not sensed at the last tick), ``lost_since`` (s,
    when it was last lost; ``None`` while sensed).

    Each :meth:`step` takes the ids and relative displacements ``x_j - x_self`` (m) of the
    agents within the sensing radius, and "up"; all vectors in one frame whose orientation
    does not change between ticks (for instance gravity-aligned with a fixed heading). The
    returned velocity command is in that frame.
    """

    def __init__(
        self,
        follower: Follower,
        robot_id: int = 0,
        seed: int = 0,
        gains: str = "paper",
        on_lost_target: str = "stop",
        lost_timeout: float = 1.0,
    ) -> None:
        if on_lost_target not in ("stop", "hold"):
            raise ValueError(f"on_lost_target must be 'stop' or 'hold' (got {on_lost_target!r})")
        self.follower = follower
        self.gains = gains
        self.robot_id = int(robot_id)
        self.seed = int(seed)
        self.on_lost_target = on_lost_target
        self.lost_timeout = float(lost_timeout)
        self.target: Hashable | None = None
        self.u_prime = 0.0
        self.t_select: float | None = None
        self.target_lost = False
        self.lost_since: float | None = None
        self._previous: dict[Hashable, np.ndarray] = {}
        self._previous_time: float | None = None
        self._last_seen: np.ndarray | None = None
        self._seen_from: np.ndarray | None = None
        self._position = np.zeros(3)
        self._command = np.zeros(3)
        self._time: float | None = None

    def step(
        self,
        t: float,
        sensed: Mapping[Hashable, ArrayLike],
        up: ArrayLike = (0.0, 0.0, 1.0),
        position: ArrayLike | None = None,
    ) -> np.ndarray:
        """Velocity command (m/s, shape (3,)) at control tick ``t`` (s), held until the next.

        ``sensed`` maps the id of every agent within the sensing radius to its displacement
        ``x_j - x_self`` (m, shape (3,)). Before a target is selected the command is zero.
        If the target is out of sight (which the guarantees exclude for ideal robots),
        ``target_lost`` is set, the target is kept, and the command is zero, or with
        ``on_lost_target = "hold"`` the law on the last sensed displacement moved by the
        robot's own motion since, for ``lost_timeout`` s. ``position`` (m) is the robot's own
        position in the same frame, from its odometry; without it, the robot's motion is
        taken as its commands times the time between ticks.
        """
        self._track_position(t, position)
        if self.target is None:
            self._select(t, sensed)
            if self.target is None:
                return self._commanded(np.zeros(3))
        displacement = self._target_displacement(t, sensed)
        if displacement is None:
            return self._commanded(np.zeros(3))
        velocity, self.u_prime = control_law(
            self.follower, displacement, self.u_prime, up, self.gains
        )
        return self._commanded(velocity)

    def _track_position(self, t: float, position: ArrayLike | None) -> None:
        if position is not None:
            self._position = np.asarray(position, dtype=float).copy()
        elif self._time is not None:
            self._position = self._position + self._command * (t - self._time)
        self._time = t

    def _commanded(self, velocity: np.ndarray) -> np.ndarray:
        self._command = np.asarray(velocity, dtype=float)
        return velocity

    def _target_displacement(
        self, t: float, sensed: Mapping[Hashable, ArrayLike]
    ) -> np.ndarray | None:
        """The displacement the law steers on: the sensed one, a held estimate, or None."""
        if self.target in sensed:
            self.target_lost = False
            self.lost_since = None
            self._last_seen = np.asarray(sensed[self.target], dtype=float)
            self._seen_from = self._position.copy()
            return self._last_seen
        self.target_lost = True
        if self.lost_since is None:
            self.lost_since = t
        holding = self.on_lost_target == "hold" and t - self.lost_since < self.lost_timeout
        if not holding or self._last_seen is None or self._seen_from is None:
            return None
        return self._last_seen - (self._position - self._seen_from)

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
