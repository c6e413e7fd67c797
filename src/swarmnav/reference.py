"""The plain NumPy reference engine: a Python loop over time steps, NumPy across followers.

It follows the same step as :func:`swarmnav.loop.advance` but is written independently on
top of :func:`swarmnav.law.law_terms` (the law, one follower at a time) and
:func:`swarmnav.targets.choose_target`. It is the oracle the compiled engine is tested
against and the baseline of the benchmarks; it is far too slow for real use.
"""

from __future__ import annotations

import time

import numpy as np

from .engine import EngineState, assemble_result, chunk_metrics
from .framestore import FRAME_FIELDS
from .kernels import VIOLATION_TOLERANCE
from .law import law_terms
from .loop import ACCEL, DISTANCE, SPEED
from .model import A_IN, A_OUT, INNER, MIN, OUTER, RHO, SIGMA, A, K, L
from .result import SimulationResult
from .scenario import Scenario
from .targets import choose_target


def simulate_reference(
    scenario: Scenario, steps: int | None = None, targets: np.ndarray | None = None
) -> SimulationResult:
    """Simulate ``scenario`` step by step in NumPy; ``steps`` caps the number of steps and
    ``targets`` starts from a given target tree, as in :func:`swarmnav.simulate`."""
    started = time.perf_counter()
    table = scenario.table
    state = EngineState.initial(scenario.positions)
    if targets is not None:
        state.target[1:] = targets[1:]
        state.t_select[state.target >= 0] = 0.0
    total = scenario.steps if steps is None else min(steps, scenario.steps)
    bound = scenario.leader_speed_bound
    record_every = scenario.record_every
    graph_every = scenario.graph_every or record_every
    n_agents = len(table)
    followers = np.arange(1, n_agents)
    frames: list[tuple] = []
    for s in range(total + 1):
        t = s * scenario.dt
        if s >= 1:
            _select_targets(table, state, followers, s, scenario)
        u = np.zeros((n_agents, 3))
        u[0] = scenario.leader.velocity_at(t)
        moving = followers[state.target[followers] >= 0]
        r = np.full(n_agents, np.nan)
        cos_theta = np.full(n_agents, np.nan)
        displacement = state.pos[state.target[moving]] - state.pos[moving]
        for i, d in zip(moving, displacement.tolist(), strict=True):
            p = table[i]
            u[i], state.u_prime[i], r[i], cos_theta[i] = law_terms(
                p[OUTER], p[INNER], p[A_OUT], p[A_IN], p[L], p[K], p[SIGMA], d, state.u_prime[i]
            )
        if len(moving):
            _monitor(table, state, moving, u, r, t, s, bound, scenario.dt)
        tree_intact = len(moving) == n_agents - 1 and np.all(
            r[moving] <= table[moving, RHO] * (1 + VIOLATION_TOLERANCE)
        )
        is_frame = s % record_every == 0 or s == total
        if (
            not tree_intact
            and np.isinf(state.disconnected_at)
            and (s % graph_every == 0 or is_frame)
            and not _connected(table, state.pos)
        ):
            state.disconnected_at = t
        if is_frame:
            theta = np.arccos(np.clip(cos_theta, -1.0, 1.0))
            frames.append((t, state.pos.copy(), u.copy(), r, theta, np.sqrt(state.window_accel2)))
            state.window_accel2[:] = 0.0
        if s < total:
            state.prev_pos = state.pos.copy()
            state.pos = state.pos + scenario.dt * u
            state.vel = u
    recorded = {name: np.array([f[k] for f in frames]) for k, name in enumerate(FRAME_FIELDS)}
    chunk = tuple(recorded[name] for name in FRAME_FIELDS)
    metrics = chunk_metrics(scenario, state, chunk, 0)
    return assemble_result(scenario, state, {**recorded, **metrics}, time.perf_counter() - started)


def _select_targets(
    table: np.ndarray, state: EngineState, followers: np.ndarray, s: int, scenario: Scenario
) -> None:
    for i in followers[state.target[followers] < 0]:
        others = np.flatnonzero(np.arange(len(table)) != i)
        j, tau = choose_target(
            others,
            state.prev_pos[others] - state.prev_pos[i],
            state.pos[others] - state.pos[i],
            table[i, RHO],
            table[i, OUTER],
            table[i, INNER],
            int(i),
            scenario.seed,
        )
        if j is not None:
            state.target[i] = j
            state.t_select[i] = (s - 1) * scenario.dt + tau * scenario.dt


def _monitor(
    table: np.ndarray,
    state: EngineState,
    moving: np.ndarray,
    u: np.ndarray,
    r: np.ndarray,
    t: float,
    s: int,
    bound: float,
    dt: float,
) -> None:
    ratio = r[moving] / table[moving, RHO]
    state.max_r_ratio[moving] = np.maximum(state.max_r_ratio[moving], ratio)
    state.min_r[moving] = np.minimum(state.min_r[moving], r[moving])
    broken = (ratio > 1 + VIOLATION_TOLERANCE) | (
        r[moving] < table[moving, MIN] * (1 - VIOLATION_TOLERANCE)
    )
    _note_first(state, DISTANCE, t, moving, broken, r[moving])
    speed = np.linalg.norm(u[moving], axis=1) / bound
    state.max_speed2[moving] = np.maximum(state.max_speed2[moving], speed**2)
    _note_first(state, SPEED, t, moving, speed > 1 + VIOLATION_TOLERANCE, speed)
    if s >= 1:
        accel = np.linalg.norm(u[moving] - state.vel[moving], axis=1) / dt / table[moving, A]
        state.max_accel2[moving] = np.maximum(state.max_accel2[moving], accel**2)
        state.window_accel2[moving] = np.maximum(state.window_accel2[moving], accel**2)
        _note_first(state, ACCEL, t, moving, accel > 1 + VIOLATION_TOLERANCE, accel)


def _note_first(
    state: EngineState,
    kind: int,
    t: float,
    agents: np.ndarray,
    broken: np.ndarray,
    values: np.ndarray,
) -> None:
    fresh = broken & np.isinf(state.first_time[kind, agents])
    state.first_time[kind, agents[fresh]] = t
    state.first_value[kind, agents[fresh]] = values[fresh]


def _connected(table: np.ndarray, pos: np.ndarray) -> bool:
    """Leader semi-connectivity of the sensing graph, by repeated frontier expansion."""
    distance = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    senses = distance <= table[:, RHO][None, :]  # senses[j, i]: i senses j (edge j -> i)
    senses[:, 0] = False
    reached = np.zeros(len(pos), dtype=bool)
    reached[0] = True
    frontier = reached.copy()
    while frontier.any():
        frontier = senses[frontier].any(axis=0) & ~reached
        reached |= frontier
    return bool(reached.all())
