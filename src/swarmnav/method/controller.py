"""The per-robot controller: what one follower runs on board, from what it senses alone."""

from __future__ import annotations

import math
import zlib
from collections.abc import Collection, Hashable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from .avoidance import Avoidance
from .law import control_law
from .parameters import Follower
from .robot_filter import RobotFilter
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
    avoidance : Avoidance or None
        A safety filter on every command (a scenario's ``[avoidance]`` and
        ``[[obstacles]]``, ``Scenario.avoidance``): the command nearest the law's that keeps
        every sensed agent and every obstacle at least ``distance`` away, as the engine
        filters (docs/avoidance.md; :mod:`.robot_filter` says what it needs beyond
        displacements). Off by default.
    speed_bound : float
        With ``avoidance``, the bound (m/s) on every filtered command: the swarm's
        ``U_leader`` (``Scenario.leader_speed_bound``), as the engine's filter.
    leader : hashable
        With ``avoidance``, the id of the leader in ``sensed`` (the engine's is 0): the
        follower takes all of the avoidance from it.

    State: ``target`` (id of the agent followed, ``None`` until selected), ``u_prime``
    (``U'``, m/s), ``t_select`` (s, interpolated crossing instant, ``None`` until selected),
    ``target_lost`` (whether the target was not sensed at the last tick), ``lost_since`` (s,
    when it was last lost; ``None`` while sensed), ``filter_active`` (whether the safety
    filter changed the command at the last tick).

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
        avoidance: Avoidance | None = None,
        speed_bound: float | None = None,
        leader: Hashable = 0,
    ) -> None:
        if on_lost_target not in ("stop", "hold"):
            raise ValueError(f"on_lost_target must be 'stop' or 'hold' (got {on_lost_target!r})")
        self.filter: RobotFilter | None = None
        if avoidance is not None:
            if not isinstance(avoidance, Avoidance):
                raise ValueError(f"avoidance must be an Avoidance or None (got {avoidance!r})")
            if not (isinstance(speed_bound, int | float) and math.isfinite(speed_bound)):
                raise ValueError(f"speed_bound must be a finite number of m/s with avoidance "
                                 f"(got {speed_bound!r})")  # fmt: skip
            if speed_bound <= 0:
                raise ValueError(f"speed_bound must be > 0 m/s (got {speed_bound!r})")
            self.filter = RobotFilter(avoidance, speed_bound, follower.sensing_radius, leader)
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
        self._own_velocity = np.zeros(3)
        self._command = np.zeros(3)
        self._time: float | None = None

    @property
    def filter_active(self) -> bool:
        """Whether the safety filter changed the command at the last tick."""
        return self.filter is not None and self.filter.active

    def step(
        self,
        t: float,
        sensed: Mapping[Hashable, ArrayLike],
        up: ArrayLike = (0.0, 0.0, 1.0),
        position: ArrayLike | None = None,
        following: Collection[Hashable] | None = None,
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

        With ``avoidance``, once it has a target, the command goes through the safety
        filter: its own velocity over the last tick is read from ``position`` (or its last
        command), the obstacles are sensed from ``position``, which must then be given in
        their frame, and ``following`` holds the ids of the sensed agents that follow a
        target (moving followers: the two take half each); a sensed agent not in it, other
        than the leader, is taken at rest. Without ``following``, every sensed agent is
        taken as not cooperating (the follower takes all of the avoidance).
        """
        sensed = {key: np.asarray(d, dtype=float) for key, d in sensed.items()}
        if self.filter is not None and len(self.filter.obstacles) and position is None:
            raise ValueError("position (the robot's, in the obstacles' frame) is needed to "
                             "avoid obstacles")  # fmt: skip
        self._track_position(t, position)
        velocity = self._law_command(t, sensed, up)
        if self.filter is not None:
            if velocity is not None:
                velocity = self.filter.command(
                    velocity, t, sensed, self._own_velocity, self._position, following
                )
            self.filter.remember(t, sensed)
        return self._commanded(np.zeros(3) if velocity is None else velocity)

    def _law_command(
        self, t: float, sensed: Mapping[Hashable, np.ndarray], up: ArrayLike
    ) -> np.ndarray | None:
        """The paper's command (m/s), zero while the target is lost; None without a target."""
        if self.target is None:
            self._select(t, sensed)
            if self.target is None:
                return None
        displacement = self._target_displacement(t, sensed)
        if displacement is None:
            return np.zeros(3)
        velocity, self.u_prime = control_law(
            self.follower, displacement, self.u_prime, up, self.gains
        )
        return velocity

    def _track_position(self, t: float, position: ArrayLike | None) -> None:
        before = self._position
        if position is not None:
            self._position = np.asarray(position, dtype=float).copy()
        elif self._time is not None:
            self._position = self._position + self._command * (t - self._time)
        if self._time is not None and t != self._time:
            self._own_velocity = (self._position - before) / (t - self._time)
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
