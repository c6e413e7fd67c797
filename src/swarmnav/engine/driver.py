"""The simulation driver: runs the compiled time loop in chunks and gathers the result."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

from ..frames.metrics import METRIC_NAMES, MetricsTracker, frame_metrics, scheduled
from ..frames.store import FrameSink, MemoryFrames, frame_bytes
from ..method.guarantees import PER_FOLLOWER
from ..method.imperfections import vanish_times
from ..method.parameters import RHO
from ..method.selection_compiled import NO_TARGET
from ..results.result import SimulationResult, Violation
from ..scenario.scenario import Scenario
from ..util.interrupts import raise_if_interrupted
from . import avoidance, loop
from .robots import RobotState, advance_robots
from .state import EngineState, loop_settings
from .storage import frames_between

ProgressCallback = Callable[[int, int], None]
"""Called as ``progress(steps_done, steps_total)`` between chunks."""

CHUNK_SECONDS = 0.1
"""Target wall time of one compiled chunk: short enough for a live progress bar."""
CHUNK_FRAME_BYTES = 256 * 2**20
"""Most bytes of recorded frames one chunk holds before they go to the sink (at least one
frame): a million followers record 3 frames a chunk."""
PARALLEL_THRESHOLD = 2000
"""Followers updated per step from which the update runs on all threads (below, one
thread): in the ideal loop the followers with a target (a resting follower costs nothing),
with imperfect robots every follower."""


def use_threads(n_followers: int) -> bool:
    """Whether updating this many followers per step is worth all of Numba's threads."""
    return n_followers >= PARALLEL_THRESHOLD and numba.get_num_threads() > 1


def simulate(
    scenario: Scenario,
    progress: ProgressCallback | None = None,
    parallel: bool | None = None,
    targets: np.ndarray | None = None,
    frames_to: FrameSink | None = None,
    robot_loop: bool | None = None,
) -> SimulationResult:
    """Simulate ``scenario`` with the compiled engine; see :class:`SimulationResult`.

    ``parallel`` forces the threaded (True) or serial (False) update; by default it is used,
    chunk by chunk, from :data:`PARALLEL_THRESHOLD` followers updated per step on. Both give
    bitwise the same result.
    ``targets`` (shape (n + 1,), 0 the leader, -1 none) starts followers already following
    those targets, selected at t = 0 (for instance the tree of
    :func:`swarmnav.method.placement.placement_tree`); by default every follower starts at rest.
    ``frames_to`` receives the recorded frames chunk by chunk (default: kept in memory; see
    :class:`swarmnav.frames.store.HDF5Frames` to stream them to disk).
    ``robot_loop`` runs the loop of imperfect robots (:mod:`swarmnav.engine.robot_loop`),
    by default when the scenario models any imperfection or has ``[avoidance]``.
    """
    started = time.perf_counter()
    table = scenario.table
    # In coordinates relative to the leader's start, so that translation changes nothing
    origin = np.asarray(scenario.positions[0], dtype=float).copy()
    imperfect = robot_loop
    if robot_loop is None:
        imperfect = not scenario.imperfections.ideal or scenario.avoidance is not None
    start = scenario.positions - origin
    state = RobotState.for_scenario(scenario, start) if imperfect else EngineState.initial(start)
    if targets is not None:
        state.target[:] = targets
        state.target[0] = NO_TARGET
        state.t_select[state.target >= 0] = 0.0
    total = scenario.steps
    scratch = _scratch(len(table))
    n_frames = frames_between(0, total + 1, total, scenario.record_every)
    sink = MemoryFrames(n_frames, len(table)) if frames_to is None else frames_to
    metrics: list[dict[str, np.ndarray]] = []
    tracker = MetricsTracker(table[:, RHO])
    begin, chunk, recorded = 0, 1000, 0
    most = max(1, CHUNK_FRAME_BYTES // frame_bytes(len(table), 1)) * scenario.record_every
    while begin <= total:
        end = min(total + 1, begin + min(chunk, most))
        frames = sink.buffers(frames_between(begin, end, total, scenario.record_every))
        tick = time.perf_counter()
        if isinstance(state, RobotState):
            threaded = use_threads(scenario.n) if parallel is None else parallel
            advance_robots(scenario, table, state, frames, begin, end, threaded)
        else:
            movers = int(np.count_nonzero(state.target[1:] >= 0))
            threaded = use_threads(movers) if parallel is None else parallel
            _advance(scenario, table, state, frames, scratch, begin, end, threaded)
        metrics.append(chunk_metrics(scenario, state, frames, recorded, tracker))
        if origin.any():
            frames[1][...] += origin
        recorded += len(frames[0])
        sink.append(frames)
        chunk = _next_chunk(chunk, end - begin, time.perf_counter() - tick)
        raise_if_interrupted()  # one Python swallowed (say, while Numba compiled)
        begin = end
        if progress is not None:
            progress(min(begin, total), total)
    joined = {name: np.concatenate([m[name] for m in metrics]) for name in METRIC_NAMES}
    return assemble_result(
        scenario, state, {**sink.frames(), **joined}, time.perf_counter() - started
    )


def chunk_metrics(
    scenario: Scenario,
    state: EngineState,
    frames: tuple[np.ndarray, ...],
    first: int,
    tracker: MetricsTracker | None = None,
) -> dict[str, np.ndarray]:
    """Swarm metrics of a chunk of frames (``first`` is the index of its first frame in the
    run): NaN except every ``scenario.metrics_period``-th frame, and ``algebraic_connectivity``
    only every ``scenario.connectivity_period``-th. Targets are those held at the end of the
    chunk, which at each frame's time are the ones held then. ``tracker`` carries the previous
    graph and Fiedler vectors from chunk to chunk."""
    times, positions = frames[0], frames[1]
    out = {name: np.full(len(times), np.nan) for name in METRIC_NAMES}
    chosen, spectrum = scheduled(
        first, len(times), scenario.metrics_period, scenario.connectivity_period
    )
    if len(chosen):
        rho = scenario.table[:, RHO].copy()
        values = frame_metrics(
            times[chosen],
            positions[chosen],
            rho,
            state.target,
            state.t_select,
            spectrum,
            tracker,
            vanish_times(scenario.imperfections, scenario.n, scenario.dt),
        )
        for name in METRIC_NAMES:
            out[name][chosen] = values[name]
    return out


def _advance(
    scenario: Scenario,
    table: np.ndarray,
    state: EngineState,
    frames: tuple[np.ndarray, ...],
    scratch: tuple[np.ndarray, ...],
    begin: int,
    end: int,
    threaded: bool,
) -> None:
    settings = loop_settings(scenario, begin, end)
    advance = loop.advance_parallel if threaded else loop.advance_serial
    written, disconnected_at = advance(
        table,
        (
            state.pos,
            state.prev_pos,
            state.vel,
            state.target,
            state.t_select,
            state.u_prime,
            state.traveled,
            state.gap,
        ),
        (scenario.leader.until, scenario.leader.velocity),
        settings,
        frames,
        state.monitors,
        state.first_time,
        state.first_value,
        scratch,
    )
    assert written == len(frames[0])
    state.disconnected_at = min(state.disconnected_at, disconnected_at)


def _scratch(n_agents: int) -> tuple[np.ndarray, ...]:
    """Work arrays of target selection (earliest crossing, best candidate and its key, the
    followers touched this step and their count), then the spanning tree of the last
    connectivity search (parent, and its child lists; none yet), kept across
    chunks so that a chunk does not start with a search of the whole swarm."""
    return (
        np.full(n_agents, np.inf),
        np.full(n_agents, NO_TARGET, dtype=np.int64),
        np.zeros(n_agents, dtype=np.uint64),
        np.zeros(n_agents, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
        np.full(n_agents, -1, dtype=np.int64),
        np.full((3, n_agents), -1, dtype=np.int64),
    )


def _next_chunk(previous: int, done: int, elapsed: float) -> int:
    if elapsed <= 0.0:
        return previous * 4
    return int(min(max(done * CHUNK_SECONDS / elapsed, 100), previous * 8))


def _collisions(scenario: Scenario, state: EngineState) -> dict[str, Violation | None]:
    robot = getattr(state, "robot", None)
    if scenario.avoidance is None or robot is None:
        return {}
    return {"collision_free": collision_violation(robot["avoid_run"])}


def first_violations(state: EngineState) -> dict[str, Violation | None]:
    """The earliest violation of each guarantee over all followers (lowest number on ties)."""
    violations: dict[str, Violation | None] = {}
    for kind, name in enumerate(PER_FOLLOWER):
        times = state.first_time[kind]
        agent = int(np.argmin(times))
        violations[name] = (
            None
            if math.isinf(times[agent])
            else Violation(float(times[agent]), agent, float(state.first_value[kind, agent]))
        )
    violations["connectivity"] = (
        None
        if math.isinf(state.disconnected_at)
        else Violation(float(state.disconnected_at), None, 0.0)
    )
    return violations


def _avoidance_fields(scenario: Scenario, state: EngineState) -> dict[str, Any]:
    """The safety filter's monitors (:mod:`.avoidance`) as result fields; none without
    ``[avoidance]``."""
    robot = getattr(state, "robot", None)
    if scenario.avoidance is None or robot is None:
        return {}
    columns = [avoidance.ACTIVE_TIME, avoidance.MAX_CHANGE, avoidance.FIRST_ACTIVE]
    columns += [avoidance.BAND_LEFT, avoidance.BAND_LEFT_TIME]
    return {
        "avoidance_followers": robot["avoid_followers"][:, columns].copy(),
        "avoidance_run": robot["avoid_run"].copy(),
        "avoidance_obstacles": robot["avoid_obstacles"].copy(),
    }


def collision_violation(run: np.ndarray) -> Violation | None:
    """The first contact closer than D of the run monitors ``run``, or None."""
    if math.isinf(run[avoidance.FIRST_TIME]):
        return None
    return Violation(
        float(run[avoidance.FIRST_TIME]),
        int(run[avoidance.FIRST_AGENT]),
        float(run[avoidance.FIRST_VALUE]),
    )


def assemble_result(
    scenario: Scenario, state: EngineState, frames: dict[str, np.ndarray], wall: float
) -> SimulationResult:
    """A :class:`SimulationResult` from the final state and the recorded frames (arrays by
    :data:`swarmnav.frames.store.FRAME_FIELDS` name; ``times`` is read into memory)."""
    has_target = state.target >= 0
    robot = getattr(state, "robot", None)
    speed2, accel2 = state.max_speed2, state.max_accel2
    if robot is not None:
        speed2, accel2 = robot["max_cmd_speed2"], robot["max_cmd_accel2"]
    return SimulationResult(
        **_avoidance_fields(scenario, state),
        scenario=scenario,
        **{**frames, "times": np.asarray(frames["times"])},
        targets=state.target.copy(),
        t_select=state.t_select.copy(),
        max_distance_ratio=np.where(has_target, state.max_r_ratio, np.nan),
        min_distance=np.where(has_target, state.min_r, np.nan),
        max_speed_ratio=np.sqrt(state.max_speed2),
        max_accel_ratio=np.sqrt(state.max_accel2),
        violations=first_violations(state) | _collisions(scenario, state),
        max_command_speed_ratio=np.sqrt(speed2),
        max_command_accel_ratio=np.sqrt(accel2),
        lost_target_time=np.zeros(len(has_target)) if robot is None else robot["lost_time"].copy(),
        wall_time=wall,
    )
