"""The mutable state of a run of the compiled engine."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..method.guarantees import PER_FOLLOWER
from ..method.selection_compiled import NO_TARGET

if TYPE_CHECKING:  # annotations only
    from ..scenario.scenario import Scenario


@dataclass
class EngineState:
    """Mutable state of a run, struct-of-arrays over agents (row 0 is the leader).

    ``max_speed2``, ``max_accel2`` and ``window_accel2`` hold the largest squared speed and
    acceleration ratios (over the run, and since the last frame). Per-agent first violations
    ``first_time`` / ``first_value`` have one row per guarantee in
    :data:`PER_FOLLOWER` (time ``inf`` while unbroken); ``disconnected_at`` is the first time
    the sensing graph was found not leader semi-connected.
    """

    pos: np.ndarray
    prev_pos: np.ndarray
    vel: np.ndarray
    target: np.ndarray
    t_select: np.ndarray
    u_prime: np.ndarray
    traveled: np.ndarray
    gap: np.ndarray
    max_r_ratio: np.ndarray
    min_r: np.ndarray
    max_speed2: np.ndarray
    max_accel2: np.ndarray
    window_accel2: np.ndarray
    first_time: np.ndarray
    first_value: np.ndarray
    disconnected_at: float = math.inf

    @classmethod
    def initial(cls, positions: np.ndarray) -> EngineState:
        n_agents = len(positions)
        pos = np.array(positions, dtype=float)
        return cls(
            pos=pos,
            prev_pos=pos.copy(),
            vel=np.zeros_like(pos),
            target=np.full(n_agents, NO_TARGET, dtype=np.int64),
            t_select=np.full(n_agents, np.nan),
            u_prime=np.zeros(n_agents),
            traveled=np.zeros(n_agents),
            gap=np.zeros(n_agents),
            max_r_ratio=np.zeros(n_agents),
            min_r=np.full(n_agents, np.inf),
            max_speed2=np.zeros(n_agents),
            max_accel2=np.zeros(n_agents),
            window_accel2=np.zeros(n_agents),
            first_time=np.full((len(PER_FOLLOWER), n_agents), np.inf),
            first_value=np.zeros((len(PER_FOLLOWER), n_agents)),
        )

    @property
    def monitors(self) -> tuple[np.ndarray, ...]:
        return (
            self.max_r_ratio,
            self.min_r,
            self.max_speed2,
            self.max_accel2,
            self.window_accel2,
        )


def loop_settings(scenario: Scenario, begin: int, end: int) -> tuple[float | int, ...]:
    """What both time loops take of ``scenario`` to run steps ``begin <= s < end``:
    ``(bound, dt, seed, begin, end, total_steps, record_every)``."""
    return (
        float(scenario.leader_speed_bound),
        float(scenario.dt),
        int(scenario.seed),
        int(begin),
        int(end),
        int(scenario.steps),
        int(scenario.record_every),
    )
