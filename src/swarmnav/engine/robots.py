"""The state of imperfect robots and the call into their compiled loop (:mod:`.robot_loop`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..method.avoidance import Avoidance, translated_rows
from ..method.avoidance_compiled import CONSTRAINTS
from ..method.imperfections import (
    ACTUATION_MODELS,
    FAULT_MODES,
    LOST_TARGET_MODES,
    NO_FAULT,
    steps_of,
)
from ..scenario.scenario import Scenario
from . import avoidance, robot_loop
from .state import EngineState, loop_settings


@dataclass
class RobotState(EngineState):
    """:class:`EngineState` and what imperfect robots add, per agent (row 0 the leader):
    ``acc`` (actuation state, m/s^2), ``cmd`` (held command, m/s), ``hist`` (past true
    positions, a ring of steps), ``halted`` / ``exists`` (faults), ``last_d`` / ``last_own``
    (the last sensed displacement of the target and the robot's own position then),
    ``lost_since`` (s, inf while the target is sensed), ``lost_time`` (s the target was not
    sensed), ``max_cmd_speed2`` / ``max_cmd_accel2`` (squared command ratios), ``fastest``
    (largest actual speed of any agent so far, m/s) and the per-agent imperfections
    ``noise`` (m), ``delay`` (steps), ``time_constant`` (s), ``fault_step``, ``fault_mode``;
    the travel budgets ``path``, ``partner``, ``due``, ``pair_count``, ``renew`` (see
    :func:`swarmnav.engine.robot_loop.select_all`).
    """

    robot: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def for_scenario(cls, scenario: Scenario, positions: np.ndarray) -> RobotState:
        base = EngineState.initial(positions)
        state = cls(**vars(base))
        state.robot = robot_arrays(scenario, state.pos)
        return state


def robot_arrays(scenario: Scenario, pos: np.ndarray) -> dict[str, np.ndarray]:
    """The arrays of :attr:`RobotState.robot` for a run of ``scenario`` from ``pos``."""
    imp = scenario.imperfections
    n_agents = len(pos)
    n = n_agents - 1
    dt = scenario.dt
    with_leader = lambda values, fill: np.concatenate([[fill], values])  # noqa: E731
    delay = with_leader(steps_of(imp.follower_values("sensing_delay", imp.delay, n), dt), 0)
    fault_step = np.full(n_agents, -1, dtype=np.int64)
    fault_mode = np.full(n_agents, NO_FAULT, dtype=np.int64)
    for fault in imp.faults:
        fault_step[fault.follower] = fault.step(dt)
        fault_mode[fault.follower] = FAULT_MODES[fault.mode]
    ring = int(delay.max()) + imp.tick_steps(dt) + 1
    return {
        "acc": np.zeros((n_agents, 3)),
        "cmd": np.zeros((n_agents, 3)),
        "hist": np.repeat(pos[None], ring, axis=0),
        "halted": np.zeros(n_agents, dtype=np.bool_),
        "exists": np.ones(n_agents, dtype=np.bool_),
        "last_d": np.zeros((n_agents, 3)),
        "last_own": np.zeros((n_agents, 3)),
        "lost_since": np.full(n_agents, np.inf),
        "lost_time": np.zeros(n_agents),
        "max_cmd_speed2": np.zeros(n_agents),
        "max_cmd_accel2": np.zeros(n_agents),
        "fastest": np.zeros(1),
        "noise": with_leader(imp.follower_values("sensing_noise", imp.noise, n), 0.0),
        "delay": delay.astype(np.int64),
        "time_constant": with_leader(
            imp.follower_values("time_constant", imp.time_constant, n), 1.0
        ),
        "fault_step": fault_step,
        "fault_mode": fault_mode,
        "path": np.zeros((ring, n_agents)),
        "partner": np.zeros((n_agents, robot_loop.PAIRS), dtype=np.int64),
        "due": np.zeros((n_agents, robot_loop.PAIRS)),
        "pair_count": np.zeros(n_agents, dtype=np.int64),
        "renew": np.zeros(n_agents),
        **avoidance_arrays(scenario, n_agents, scenario.positions[0] - pos[0]),
    }


def filter_params(spec: Avoidance | None, bound: float) -> np.ndarray:
    """The safety filter's ``params`` (:mod:`.avoidance`: D, gamma, reach, speed bound, the
    monitors' radius) for ``[avoidance]`` ``spec`` with the speed bound ``bound`` (m/s,
    ``U_leader``); zeros without it."""
    params = np.zeros(5)
    if spec is not None:
        reach = spec.distance + 2 * bound * spec.horizon
        params[:] = (spec.distance, spec.gamma, reach, bound, reach)
    return params


def filter_monitors(n_agents: int) -> tuple[np.ndarray, np.ndarray]:
    """The filter's monitors per agent before a run: ``follower_mon`` (never active, never
    out of its band) and ``flags`` (:data:`.avoidance.FOLLOWER_COLUMNS`, ``FLAG_COLUMNS``)."""
    follower_mon = np.zeros((n_agents, len(avoidance.FOLLOWER_COLUMNS)))
    follower_mon[:, [avoidance.FIRST_ACTIVE, avoidance.BAND_LEFT_TIME]] = np.inf
    flags = np.zeros((n_agents, len(avoidance.FLAG_COLUMNS)), dtype=np.bool_)
    return follower_mon, flags


def avoidance_arrays(
    scenario: Scenario, n_agents: int, offset: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """The safety filter's settings, work space and monitors (:mod:`.avoidance`); of no
    size but the settings when the scenario has no ``[avoidance]``. ``offset`` (m) is where
    the run's origin lies in the scenario's coordinates (the leader's start, for the engine,
    which runs relative to it); the obstacles are moved with it."""
    spec = scenario.avoidance
    on = spec is not None
    rows = spec.rows() if spec is not None else np.zeros((0, 11))
    if offset is not None:
        rows = translated_rows(rows, np.asarray(offset, dtype=float))
    params = filter_params(spec, scenario.leader_speed_bound)
    follower_mon, flags = filter_monitors(n_agents)
    obstacle_mon = np.zeros((len(rows), 2))
    obstacle_mon[:, 0] = np.inf
    obstacle_mon[:, 1] = np.inf
    return {
        "avoid_on": np.bool_(on),
        "avoid_params": params,
        "obstacles": rows,
        "constraint_rows": np.zeros((n_agents if on else 1, CONSTRAINTS, 7)),
        "avoid_followers": follower_mon,
        "avoid_flags": flags,
        "avoid_run": avoidance.initial_run_monitors(),
        "avoid_obstacles": obstacle_mon,
        "moving": np.zeros(n_agents, dtype=np.bool_),
    }


def _near(table: np.ndarray, state: RobotState) -> tuple[np.ndarray, ...]:
    """The pairs at rest near a sphere (:func:`swarmnav.engine.robot_loop.near_spheres`), from
    the positions and targets of the run's start, computed at its first step, with room for
    the last tick at which each pair's noise was too small to cross, the last tick at which its
    displacement was sensed, and that displacement (none yet)."""
    robot = state.robot
    if "near" not in robot:
        near = robot_loop.near_spheres(table, state.pos, state.target, robot["noise"])
        never = np.full(len(near[1]), -2, dtype=np.int64)
        robot["near"] = (*near, never, never.copy(), np.zeros((len(near[1]), 3)))
    return robot["near"]


def advance_robots(
    scenario: Scenario,
    table: np.ndarray,
    state: RobotState,
    frames: tuple[np.ndarray, ...],
    begin: int,
    end: int,
    threaded: bool,
) -> int:
    """Run steps ``begin <= s < end`` of imperfect robots; returns the frames written."""
    imp = scenario.imperfections
    settings = (
        *loop_settings(scenario, begin, end),
        int(imp.tick_steps(scenario.dt)),
        float(imp.dropout),
        int(LOST_TARGET_MODES[imp.on_lost_target]),
        float(imp.lost_timeout),
        int(ACTUATION_MODELS[imp.actuation]),
    )
    robot = state.robot
    arrays = (
        state.pos,
        state.vel,
        robot["acc"],
        robot["cmd"],
        robot["hist"],
        state.target,
        state.t_select,
        state.u_prime,
        robot["halted"],
        robot["exists"],
        robot["last_d"],
        robot["last_own"],
        robot["lost_since"],
        robot["lost_time"],
        (robot["max_cmd_speed2"], robot["max_cmd_accel2"]),
        robot["fastest"],
        robot["noise"],
        robot["delay"],
        robot["time_constant"],
        robot["fault_step"],
        robot["fault_mode"],
        _near(table, state),
        robot["path"],
        (robot["partner"], robot["due"], robot["pair_count"], robot["renew"]),
    )
    advance = robot_loop.advance_parallel if threaded else robot_loop.advance_serial
    written, disconnected_at = advance(
        table,
        arrays,
        (scenario.leader.until, scenario.leader.velocity),
        settings,
        frames,
        state.monitors,
        state.first_time,
        state.first_value,
        (
            bool(robot["avoid_on"]),
            robot["avoid_params"],
            robot["obstacles"],
            robot["constraint_rows"],
            robot["avoid_followers"],
            robot["avoid_flags"],
            robot["avoid_run"],
            robot["avoid_obstacles"],
            robot["moving"],
        ),
    )
    state.disconnected_at = min(state.disconnected_at, disconnected_at)
    return written
