"""The simulation driver: runs the compiled time loop in chunks and gathers the result."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import kernels
from .model import parameter_table
from .result import SimulationResult, Violation
from .scenario import Scenario

ProgressCallback = Callable[[int, int], None]
"""Called as ``progress(steps_done, steps_total)`` between chunks."""

CHUNK_SECONDS = 0.1
"""Target wall time of one compiled chunk: short enough for a live progress bar."""


@dataclass
class EngineState:
    """Mutable state of a run, struct-of-arrays over agents (row 0 is the leader)."""

    pos: np.ndarray
    prev_pos: np.ndarray
    vel: np.ndarray
    target: np.ndarray
    t_select: np.ndarray
    u_prime: np.ndarray
    max_r_ratio: np.ndarray
    min_r: np.ndarray
    max_speed_ratio: np.ndarray
    max_accel_ratio: np.ndarray
    window_accel: np.ndarray
    first_time: np.ndarray
    first_agent: np.ndarray
    first_value: np.ndarray

    @classmethod
    def initial(cls, positions: np.ndarray) -> EngineState:
        n_agents = len(positions)
        pos = np.array(positions, dtype=float)
        return cls(
            pos=pos,
            prev_pos=pos.copy(),
            vel=np.zeros_like(pos),
            target=np.full(n_agents, kernels.NO_TARGET, dtype=np.int64),
            t_select=np.full(n_agents, np.nan),
            u_prime=np.zeros(n_agents),
            max_r_ratio=np.zeros(n_agents),
            min_r=np.full(n_agents, np.inf),
            max_speed_ratio=np.zeros(n_agents),
            max_accel_ratio=np.zeros(n_agents),
            window_accel=np.zeros(n_agents),
            first_time=np.full(4, np.inf),
            first_agent=np.full(4, -1, dtype=np.int64),
            first_value=np.zeros(4),
        )


def frames_between(begin: int, end: int, total_steps: int, record_every: int) -> int:
    """Number of recorded frames among steps ``begin <= s < end``."""
    first = -(-begin // record_every) * record_every
    count = len(range(first, end, record_every))
    if begin <= total_steps < end and total_steps % record_every:
        count += 1
    return count


def simulate(scenario: Scenario, progress: ProgressCallback | None = None) -> SimulationResult:
    """Simulate ``scenario`` with the compiled engine; see :class:`SimulationResult`."""
    started = time.perf_counter()
    table = parameter_table(scenario.followers)
    state = EngineState.initial(scenario.positions)
    total = scenario.steps
    record_every = scenario.record_every
    graph_every = scenario.graph_every or record_every
    bound = scenario.leader_speed_bound
    chunks: list[tuple[np.ndarray, ...]] = []
    begin, chunk = 0, 1000
    while begin <= total:
        end = min(total + 1, begin + chunk)
        frames = _frame_buffers(frames_between(begin, end, total, record_every), len(table))
        tick = time.perf_counter()
        written = kernels.advance(
            table,
            state.pos,
            state.prev_pos,
            state.vel,
            state.target,
            state.t_select,
            state.u_prime,
            scenario.leader.until,
            scenario.leader.velocity,
            bound,
            scenario.dt,
            scenario.seed,
            begin,
            end,
            total,
            record_every,
            graph_every,
            frames,
            (
                state.max_r_ratio,
                state.min_r,
                state.max_speed_ratio,
                state.max_accel_ratio,
                state.window_accel,
            ),
            state.first_time,
            state.first_agent,
            state.first_value,
        )
        assert written == len(frames[0])
        chunks.append(frames)
        elapsed = time.perf_counter() - tick
        chunk = _next_chunk(chunk, end - begin, elapsed)
        begin = end
        if progress is not None:
            progress(min(begin, total), total)
    return assemble_result(scenario, state, chunks, time.perf_counter() - started)


def _next_chunk(previous: int, done: int, elapsed: float) -> int:
    if elapsed <= 0.0:
        return previous * 4
    return int(min(max(done * CHUNK_SECONDS / elapsed, 1000), previous * 8))


def _frame_buffers(count: int, n_agents: int) -> tuple[np.ndarray, ...]:
    return (
        np.empty(count),
        np.empty((count, n_agents, 3)),
        np.empty((count, n_agents, 3)),
        np.empty((count, n_agents)),
        np.empty((count, n_agents)),
        np.empty((count, n_agents)),
    )


def assemble_result(
    scenario: Scenario, state: EngineState, chunks: list[tuple[np.ndarray, ...]], wall: float
) -> SimulationResult:
    times, pos, vel, r, theta, accel = (np.concatenate([c[k] for c in chunks]) for k in range(6))
    violations = {
        name: None
        if math.isinf(state.first_time[kind])
        else Violation(
            time=float(state.first_time[kind]),
            follower=int(state.first_agent[kind]) if state.first_agent[kind] > 0 else None,
            value=float(state.first_value[kind]),
        )
        for kind, name in enumerate(("distance", "speed", "acceleration", "connectivity"))
    }
    has_target = state.target >= 0
    return SimulationResult(
        scenario=scenario,
        times=times,
        positions=pos,
        velocities=vel,
        distances=r,
        theta=theta,
        accel_peak_ratio=accel,
        targets=state.target.copy(),
        t_select=state.t_select.copy(),
        max_distance_ratio=np.where(has_target, state.max_r_ratio, np.nan),
        min_distance=np.where(has_target, state.min_r, np.nan),
        max_speed_ratio=state.max_speed_ratio.copy(),
        max_accel_ratio=state.max_accel_ratio.copy(),
        violations=violations,
        wall_time=wall,
    )
