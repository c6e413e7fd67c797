"""One robot's safety filter: the engine's filter (docs/avoidance.md) from what the robot senses.

:class:`RobotFilter` builds the constraints of the sensed agents and of the obstacles with the
engine's own functions (:func:`~.avoidance_compiled.agent_constraint`,
:func:`~.avoidance_compiled.add_obstacle_constraints`) and solves them with its solver
(:func:`~.avoidance_compiled.safe_command`). What it needs beyond relative displacements:

- its own velocity over the last tick (odometry; the caller's, see
  :class:`~.controller.FollowerController`);
- each sensed agent's velocity: the change of its sensed displacement since the last tick,
  over the tick, plus its own velocity; zero for an agent not sensed at the last tick (as the
  engine takes every agent's at the first tick);
- which sensed agents move as followers (``following``, each then takes half of the
  avoidance between the two), and which one is the leader (it takes none: the follower takes
  all, with the leader's sensed velocity). Positions alone do not tell a follower at rest
  from one that is about to move; the engine knows it, a robot must be told (by its
  neighbours, for instance). Without ``following`` every sensed agent is taken as not
  cooperating, as the leader: the follower takes all of the avoidance, which is safe (as long
  as the agent's velocity does not change within a tick) but more cautious than the engine
  between two moving followers;
- its position in the obstacles' frame, for the obstacles.
"""

from __future__ import annotations

from collections.abc import Collection, Hashable, Mapping

import numpy as np

from .avoidance import Avoidance
from .avoidance_compiled import (
    AT_REST,
    CONSTRAINTS,
    FULL_SHARE,
    HALF_SHARE,
    add_constraint,
    add_obstacle_constraints,
    agent_constraint,
    in_reach,
    safe_command,
)


class RobotFilter:
    """The safety filter of one follower of sensing radius ``rho`` (m): ``avoidance`` gives D,
    the horizon and the obstacles, ``speed_bound`` the bound ``U`` (m/s, the swarm's
    ``U_leader``) of every filtered command, ``leader`` the id of the leader."""

    def __init__(
        self, avoidance: Avoidance, speed_bound: float, rho: float, leader: Hashable
    ) -> None:
        self.distance = avoidance.distance
        self.gamma = avoidance.gamma
        self.reach = avoidance.distance + 2.0 * speed_bound * avoidance.horizon
        self.speed_bound = float(speed_bound)
        self.rho = float(rho)
        self.leader = leader
        self.obstacles = avoidance.rows()
        self.active = False
        self._rows = np.zeros((CONSTRAINTS, 7))
        self._before: dict[Hashable, np.ndarray] = {}
        self._before_time: float | None = None

    def command(
        self,
        u: np.ndarray,
        t: float,
        sensed: Mapping[Hashable, np.ndarray],
        own: np.ndarray,
        position: np.ndarray | None,
        following: Collection[Hashable] | None,
    ) -> np.ndarray:
        """The command (m/s) nearest ``u`` that keeps what the robot senses at tick ``t``
        (s) at least D away (``u`` itself when it does); ``own`` its velocity over the last
        tick (m/s), ``position`` its own (m, in the obstacles' frame)."""
        count = 0
        interval = None if self._before_time is None else t - self._before_time
        for key, d in sensed.items():
            r = float(np.sqrt(d @ d))
            if not in_reach(r, self.reach):
                continue
            share, v = self._share(key, following), np.zeros(3)
            if share != AT_REST and interval and key in self._before:
                v = (d - self._before[key]) / interval + own
            constraint = agent_constraint(
                *d, r, self.distance, self.gamma, share, *own, *v
            )  # fmt: skip
            count = add_constraint(self._rows, count, *constraint)
        if len(self.obstacles):
            x, y, z = position  # type: ignore[misc]
            count = add_obstacle_constraints(
                self._rows, count, self.obstacles, x, y, z, self.rho, self.reach,
                self.distance, self.gamma,
            )  # fmt: skip
        vx, vy, vz, self.active = safe_command(*u, self._rows, count, self.speed_bound)
        return np.array([vx, vy, vz]) if self.active else u

    def remember(self, t: float, sensed: Mapping[Hashable, np.ndarray]) -> None:
        """Keep tick ``t``'s sensed displacements, for the velocities at the next tick."""
        self._before, self._before_time = dict(sensed), t

    def _share(self, key: Hashable, following: Collection[Hashable] | None) -> int:
        if key == self.leader or following is None:
            return FULL_SHARE
        return HALF_SHARE if key in following else AT_REST
