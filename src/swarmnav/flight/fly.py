"""A scenario flown on simulated quadrotors: every follower a Crazyflie commanded by the
:class:`~swarmnav.engine.bank.FollowerBank`, measured by the engine's own monitors.

Each control tick (``1 / rate`` s): the drones' true positions (the leader's from its path,
or from its own drone) go to the bank, which senses through the scenario's ``[sensing]`` model
and returns the commands that the drones then track for a tick (:class:`.quadrotors.Quadrotors`).
The monitors of the loop of imperfect robots (distance, speed and acceleration on the true
state, the command ratios, leader semi-connectivity) run on the true state at every tick, with
``[avoidance]`` so do its separation monitors (:func:`separation_arrays`), and frames are
recorded as ``run`` records them, so the result is a
:class:`~swarmnav.results.result.SimulationResult` of a scenario whose ``dt`` is the control
period. :func:`compare` sets it beside the ideal robots' run at the same rate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numba import njit

from ..engine.avoidance import REACH, existing_agents, separation_serial
from ..engine.bank import FollowerBank
from ..engine.driver import assemble_result, chunk_metrics, simulate
from ..engine.robot_loop import move_serial, record_serial
from ..engine.robots import RobotState, avoidance_arrays
from ..engine.state import EngineState
from ..engine.storage import frames_between
from ..frames.metrics import METRIC_NAMES, MetricsTracker
from ..method.connectivity import certificate_holds, leader_semi_connected_tree
from ..method.imperfections import ACTUATION_IDEAL
from ..method.parameters import RHO
from ..results.result import SimulationResult
from ..scenario.scenario import Scenario
from ..util import grid
from .quadrotors import DEFAULT_DRONE, DEFAULT_DYNAMICS, PHYSICS_HZ, Quadrotors

LEADER_MODES = ("path", "drone")
CLEARANCE = 2.0
"""Least height (m) above crazyflow's floor of any agent in the ideal run: the swarm is
lifted by as much as that needs (the lift is taken off again in everything recorded)."""
DEFAULT_RATE = 50.0
"""Hz: the control rate of a flight whose scenario sets no ``[control] rate``."""
HOVER = 3.0
"""Seconds the drones hover at their start before t = 0 (the rotors spin up, the trim
settles)."""


@dataclass(frozen=True)
class Flight:
    """A flight: its result, the ideal robots' run at the same rate, the settings, and the
    seconds spent starting the simulator (import, model building, JIT compilation) and
    flying."""

    result: SimulationResult
    ideal: SimulationResult
    settings: dict[str, Any]
    start_s: float
    fly_s: float

    @property
    def comparison(self) -> dict[str, Any]:
        """:func:`compare` of the flight with its ideal run."""
        return compare(self.result, self.ideal)

    @property
    def report(self) -> dict[str, Any]:
        """``report.json`` of the flight: the run's report with a ``flight`` entry (the
        settings, the timings, the comparison)."""
        timing = {
            "start_s": self.start_s,
            "fly_s": self.fly_s,
            "real_time_factor": self.result.scenario.duration / self.fly_s,
        }
        return {
            **self.result.report,
            "flight": {**self.settings, **timing, "ideal_run": self.comparison},
        }


@njit(cache=True)
def _observe(table, k, period, bound, pos, vel, true_vel, monitors, frames, written, graph):
    """Tick ``k``: the monitors of :func:`swarmnav.engine.robot_loop._move` on the true
    positions ``pos`` and velocities ``true_vel`` (``vel`` keeps the previous ones), leader
    semi-connectivity while it held, and a frame when ``written >= 0``. Returns the time the
    swarm was first found disconnected at this tick, or inf."""
    (target, exists, halted, max_r_ratio, min_r, max_speed2, max_accel2, window_accel2,
     first_time, first_value) = monitors  # fmt: skip
    t = k * period
    scratch, lag = np.empty_like(pos), np.zeros(pos.shape[0])
    loose = move_serial(
        table, ACTUATION_IDEAL, lag, pos, scratch, vel, scratch, true_vel, exists,
        halted, target, k, t, period, 1, bound, max_r_ratio, min_r, max_speed2, max_accel2,
        window_accel2, first_time, first_value, np.arange(pos.shape[0]),
    )  # fmt: skip
    vel[0] = true_vel[0]
    visited, queue, parent, valid = graph
    disconnected = math.inf
    if loose > 0 and not (valid[0] and certificate_holds(table, pos, parent, exists)):
        valid[0] = leader_semi_connected_tree(table, pos, visited, queue, parent, exists)
        if not valid[0]:
            disconnected = t
    if written >= 0:
        rec_time, rec_pos, rec_vel, rec_r, rec_theta, rec_accel = frames
        record_serial(
            rec_time, rec_pos, rec_vel, rec_r, rec_theta, rec_accel, written, t, pos, vel,
            target, exists, window_accel2,
        )  # fmt: skip
    return disconnected


def separation_arrays(flown: Scenario, bank: FollowerBank) -> dict[str, np.ndarray]:
    """The safety filter's arrays of a flight (:func:`swarmnav.engine.robots.avoidance_arrays`)
    with the bank's own per-follower monitors (:attr:`FollowerBank.filter_monitors`): what
    :func:`swarmnav.engine.driver.assemble_result` reports. Empty without ``[avoidance]``."""
    if flown.avoidance is None:
        return {}
    arrays = avoidance_arrays(flown, flown.n + 1)
    arrays["avoid_followers"], arrays["avoid_flags"] = bank.filter_monitors
    return arrays


def _separate(table: np.ndarray, pos: np.ndarray, t: float, target: np.ndarray, arrays) -> None:
    """The engine's separation monitors (:func:`swarmnav.engine.avoidance.separation_serial`)
    at tick time ``t`` (s) on the flown positions ``pos`` (m), after the tick's commands, on a
    grid of cells of the filter's reach ``D + 2 U horizon`` (m): every pair closer than that
    is seen at every tick, farther ones at the frames' swarm metrics."""
    params = arrays["avoid_params"]
    exists = np.ones(len(pos), dtype=np.bool_)
    inv_cell = 1.0 / params[REACH]
    everyone = existing_agents(exists)  # every drone moves: all are monitored at every tick
    starts, items, mask, item_cells = grid.build_keyed(pos, everyone, inv_cell)
    cells = (starts, items, mask, inv_cell, params[REACH], item_cells)
    separation_serial(
        table, pos, exists, target, t, cells, params,
        arrays["obstacles"], arrays["avoid_followers"], arrays["avoid_flags"],
        arrays["avoid_run"], arrays["avoid_obstacles"], np.zeros(len(pos), dtype=np.int64),
        everyone,
    )  # fmt: skip


def flight_scenario(scenario: Scenario, rate: float, duration: float | None) -> Scenario:
    """``scenario`` as flown: ``dt`` the control period ``1 / rate`` (s), ``[control] rate``
    that rate, frames as close to its own recording interval as whole ticks allow."""
    period = 1.0 / rate
    record = max(1, round(scenario.record_every * scenario.dt / period))
    imp = replace(scenario.imperfections, rate=float(rate))
    return scenario.with_changes(
        dt=period,
        duration=scenario.duration if duration is None else float(duration),
        record_every=record,
        imperfections=imp,
    )


def flight_rate(scenario: Scenario) -> float:
    """The control rate (Hz) ``scenario`` is flown at: its ``[control] rate``, else
    :data:`DEFAULT_RATE`."""
    return scenario.imperfections.rate or DEFAULT_RATE


def unflyable(scenario: Scenario) -> tuple[str, str] | None:
    """What of ``scenario`` a flight cannot do, as (field, rule), or None: faults (a drone
    does not stop or vanish on cue), an actuation model (the drone is the actuation), a
    control rate above the physics' :data:`~.quadrotors.PHYSICS_HZ`."""
    imp = scenario.imperfections
    if imp.faults:
        return "faults", "a flight does not model [[faults]] (remove them)"
    if imp.actuation != "ideal":
        rule = "a flight's actuation is the quadrotor itself (remove [actuation])"
        return "actuation.model", rule
    if flight_rate(scenario) > PHYSICS_HZ:
        rule = f"a flight is commanded at most at its physics rate, {PHYSICS_HZ} Hz"
        return "control.rate", f"{rule} (got {flight_rate(scenario):g})"
    return None


def ideal_run(flown: Scenario) -> SimulationResult:
    """The ideal robots (single integrators) on the flown scenario: the same rate, sensing
    and duration, commands held between ticks and followed exactly."""
    imp = replace(flown.imperfections, actuation="ideal")
    return simulate(flown.with_changes(imperfections=imp), robot_loop=True)


def fly(
    scenario: Scenario,
    rate: float = 50.0,
    drone: str = DEFAULT_DRONE,
    dynamics: str = DEFAULT_DYNAMICS,
    duration: float | None = None,
    leader: str = "path",
    progress: Callable[[int, int], None] | None = None,
) -> Flight:
    """Fly ``scenario`` on crazyflow quadrotors commanded at ``rate`` (Hz) for ``duration``
    (s, default the scenario's); the leader follows its path exactly (``"path"``) or is a
    drone tracking it (``"drone"``). ``progress(ticks_done, ticks_total)`` is called now and
    then. Raises :class:`~swarmnav.flight.quadrotors.FlightUnavailable` without crazyflow."""
    started = time.perf_counter()
    flown = flight_scenario(scenario, rate, duration)
    ideal = ideal_run(flown)
    period, ticks = flown.dt, flown.steps
    lift = np.array([0.0, 0.0, max(0.0, CLEARANCE - float(np.nanmin(ideal.positions[..., 2])))])
    drones = slice(0 if leader == "drone" else 1, None)
    quads = Quadrotors(flown.positions[drones] + lift, drone, dynamics, period)
    quads.hover(HOVER)  # also compiles the simulator's step
    bank = FollowerBank.from_scenario(flown, rate=rate)
    separation = separation_arrays(flown, bank)
    n_agents = flown.n + 1
    state = RobotState(**vars(EngineState.initial(flown.positions)))
    exists, halted = np.ones(n_agents, dtype=np.bool_), np.zeros(n_agents, dtype=np.bool_)
    monitors = (bank.target, exists, halted, *state.monitors, state.first_time, state.first_value)
    count = frames_between(0, ticks + 1, ticks, flown.record_every)
    frames = (np.empty(count), np.empty((count, n_agents, 3)), np.empty((count, n_agents, 3)),
              np.empty((count, n_agents)), np.empty((count, n_agents)),
              np.empty((count, n_agents)))  # fmt: skip
    graph = (np.zeros(n_agents, dtype=np.bool_), np.zeros(n_agents, dtype=np.int64),
             np.full(n_agents, -1, dtype=np.int64), np.zeros(1, dtype=np.bool_))  # fmt: skip
    leader_pos = flown.positions[0].astype(float)
    vel, pos, true_vel = np.zeros((n_agents, 3)), np.empty((n_agents, 3)), np.empty((n_agents, 3))
    flying = time.perf_counter()
    written = 0
    for k in range(ticks + 1):
        t = k * period
        leader_vel = flown.leader.velocity_at(t)
        drone_pos, drone_vel = quads.state()
        pos[drones], true_vel[drones] = drone_pos - lift, drone_vel
        if leader == "path":
            pos[0], true_vel[0] = leader_pos, leader_vel
        frame = written if k % flown.record_every == 0 or k == ticks else -1
        lost = _observe(flown.table, k, period, flown.leader_speed_bound, pos, vel, true_vel,
                        monitors, frames, frame, graph)  # fmt: skip
        state.disconnected_at = min(state.disconnected_at, lost)
        written += frame >= 0
        commands = bank.step(pos)  # at the last tick too, as the engine's last step
        if separation:
            _separate(flown.table, pos, t, bank.target, separation)
        if k == ticks:
            break
        leader_pos = leader_pos + period * leader_vel
        if leader == "drone":  # it tracks its path, its velocity as feed-forward
            quads.command(np.vstack([leader_vel, commands]), drone_pos, leader_pos + lift)
        else:
            quads.command(commands, drone_pos)
        if progress is not None and k % 50 == 0:
            progress(k, ticks)
    fly_s = time.perf_counter() - flying
    state.target[:], state.t_select[:] = bank.target, bank.t_select
    state.robot = {
        "max_cmd_speed2": bank.max_command_speed_ratio**2,
        "max_cmd_accel2": bank.max_command_accel_ratio**2,
        "lost_time": bank.lost_time,
        **separation,
    }
    tracker = MetricsTracker(flown.table[:, RHO])
    metrics = chunk_metrics(flown, state, frames, 0, tracker)
    names = ("times", "positions", "velocities", "distances", "theta", "accel_peak_ratio")
    recorded = {**dict(zip(names, frames, strict=True)), **metrics}
    assert set(metrics) == set(METRIC_NAMES)
    result = assemble_result(flown, state, recorded, time.perf_counter() - started)
    settings = {
        "backend": "crazyflow",
        "drone": drone,
        "dynamics": dynamics,
        "rate_hz": float(rate),
        "physics_hz": PHYSICS_HZ,
        "leader": leader,
        "lift_m": float(lift[2]),
    }
    return Flight(result, ideal, settings, flying - started, fly_s)


def compare(flight: SimulationResult, ideal: SimulationResult) -> dict[str, Any]:
    """The flight beside the ideal run: whether every follower picked the same target, the
    largest difference of selection times (s), and per follower both targets, selection
    times and ratios (distance ``r/rho``, speed and acceleration of the actual motion and of
    the commands)."""
    ratios = (
        "max_distance_ratio",
        "max_speed_ratio",
        "max_accel_ratio",
        "max_command_speed_ratio",
        "max_command_accel_ratio",
    )
    number = lambda v: None if not np.isfinite(v) else float(v)  # noqa: E731
    target = lambda v: None if v < 0 else int(v)  # noqa: E731
    followers = []
    for i in range(1, flight.scenario.n + 1):
        entry: dict[str, Any] = {
            "follower": i,
            "target": target(flight.targets[i]),
            "ideal_target": target(ideal.targets[i]),
            "t_select": number(flight.t_select[i]),
            "ideal_t_select": number(ideal.t_select[i]),
        }
        for name in ratios:
            entry[name] = number(getattr(flight, name)[i])
            entry[f"ideal_{name}"] = number(getattr(ideal, name)[i])
        followers.append(entry)
    both = (flight.targets >= 0) & (ideal.targets >= 0)
    gaps = np.abs(flight.t_select - ideal.t_select)[both]
    return {
        "targets_agree": bool(np.array_equal(flight.targets, ideal.targets)),
        "max_t_select_difference_s": float(gaps.max()) if len(gaps) else None,
        "ideal_connected_always": ideal.violations["connectivity"] is None,
        "max_speed_ratio": number(np.nanmax(flight.max_speed_ratio[1:])),
        "ideal_max_speed_ratio": number(np.nanmax(ideal.max_speed_ratio[1:])),
        "max_accel_ratio": number(np.nanmax(flight.max_accel_ratio[1:])),
        "ideal_max_accel_ratio": number(np.nanmax(ideal.max_accel_ratio[1:])),
        "followers": followers,
    }
