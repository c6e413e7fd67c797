"""The plain NumPy reference engine: a Python loop over time steps, NumPy across followers.

It is the oracle the compiled engine (:mod:`swarmnav.engine.loop`) is tested against and the
baseline of the benchmarks; it is far too slow for real use. It shares no code with the
compiled path beyond the scenario's raw numbers (the followers' eight parameters, the
positions, the leader's segments): it derives its own gains and leader bound from
docs/method.md, evaluates the plain law (:func:`swarmnav.method.law.law_terms`), selects
targets with the plain NumPy selection (:func:`swarmnav.method.selection.choose_target`, with
its own tie-break key), writes its own tolerance, monitors and connectivity search, and so
can see an error in any of them. Like the engine, it works in coordinates relative to the
leader's start (so a translated scenario gives the same run). Its step is the one of the
README's "Discrete time":

1. resting followers pick targets from the crossings of the step just ended;
2. every follower with a target evaluates the law at the current displacement, and the
   monitors check the new command;
3. the sensing graph is searched at every step at which the target tree is not whole;
4. a frame is recorded every ``record_every`` steps and at the last step;
5. every agent moves by explicit Euler.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..frames.metrics import METRIC_NAMES, frame_metrics, scheduled
from ..method.law import law_terms
from ..method.selection import choose_target
from ..results.result import SimulationResult, Violation
from ..scenario.scenario import Scenario

TOLERANCE = 1e-9
"""Relative slack before a bound counts as broken (docs/method.md: rounding is no violation)."""


@dataclass
class _Swarm:
    """The followers' parameters and gains as arrays over agents (row 0, the leader, NaN)."""

    rho: np.ndarray
    outer: np.ndarray
    inner: np.ndarray
    low: np.ndarray
    accel: np.ndarray
    k: np.ndarray
    sigma: np.ndarray
    a: np.ndarray
    a_inner: np.ndarray
    l: np.ndarray  # noqa: E741 - the paper's symbol
    bound: float


def _swarm(scenario: Scenario) -> _Swarm:
    """Gains of eq. 9 and the bound of eq. 2, from the parameters alone (docs/method.md);
    with ``gains = "corrected"``, ``V`` is also capped at ``sqrt(A (rho'' - rho''') / g(x))``,
    ``x = (rho'' - rho''') / rho'''`` (docs/method.md, "Corrected gains")."""
    rows = [f.as_dict() for f in scenario.followers]  # the eight parameters by name
    raw = {name: np.array([np.nan, *(row[name] for row in rows)]) for name in rows[0]}
    rho, outer = raw["sensing_radius"], raw["outer_radius"]
    inner, low = raw["inner_radius"], raw["min_radius"]
    accel = raw["max_accel"]
    h = np.minimum(rho - outer, inner - low)
    v = np.minimum(raw["max_speed"], np.sqrt(accel * h / (math.sqrt(5) * (2 + math.sqrt(3)))))
    if scenario.gains == "corrected":
        x2 = ((inner - low) / low) ** 2
        turn = np.where(x2 >= 2, x2 / np.sqrt(np.abs(x2 - 1) + (x2 < 2)), 2.0)
        v = np.minimum(v, np.sqrt(accel * (inner - low) / turn))
    band_limit = (outer - inner) * accel / (2 * math.sqrt(9 + 2 * math.sqrt(6)) * v**2)
    return _Swarm(
        rho=rho,
        outer=outer,
        inner=inner,
        low=low,
        accel=accel,
        k=raw["k"],
        sigma=raw["sigma"],
        a=v / (rho - outer),
        a_inner=v / (inner - low),
        l=np.minimum(1.0, band_limit),
        bound=float(np.min(v[1:])),
    )


@dataclass
class _Monitors:
    """Maxima and minima over the run and the first violation of each per-follower bound."""

    max_r_ratio: np.ndarray
    min_r: np.ndarray
    max_speed: np.ndarray
    max_accel: np.ndarray
    window_accel: np.ndarray
    first: dict[str, tuple[np.ndarray, np.ndarray]]
    disconnected_at: float = math.inf

    @classmethod
    def empty(cls, n_agents: int) -> _Monitors:
        def first() -> tuple[np.ndarray, np.ndarray]:
            return np.full(n_agents, np.inf), np.zeros(n_agents)

        return cls(
            max_r_ratio=np.zeros(n_agents),
            min_r=np.full(n_agents, np.inf),
            max_speed=np.zeros(n_agents),
            max_accel=np.zeros(n_agents),
            window_accel=np.zeros(n_agents),
            first={name: first() for name in ("distance", "speed", "acceleration")},
        )

    def note(self, name: str, t: float, agents: np.ndarray, broken: np.ndarray, values) -> None:
        times, found = self.first[name]
        fresh = broken & np.isinf(times[agents])
        times[agents[fresh]] = t
        found[agents[fresh]] = np.asarray(values)[fresh]


def simulate_reference(
    scenario: Scenario, steps: int | None = None, targets: np.ndarray | None = None
) -> SimulationResult:
    """Simulate ``scenario`` step by step in NumPy; ``steps`` caps the number of steps and
    ``targets`` starts from a given target tree, as in :func:`swarmnav.simulate`."""
    started = time.perf_counter()
    swarm = _swarm(scenario)
    n_agents = scenario.n + 1
    origin = np.array(scenario.positions[0], dtype=float)
    pos = np.array(scenario.positions, dtype=float) - origin
    prev_pos = pos.copy()
    vel = np.zeros_like(pos)
    target = np.full(n_agents, -1)
    t_select = np.full(n_agents, np.nan)
    if targets is not None:
        target[1:] = targets[1:]
        t_select[target >= 0] = 0.0
    u_prime = np.zeros(n_agents)
    monitors = _Monitors.empty(n_agents)
    total = scenario.steps if steps is None else min(steps, scenario.steps)
    followers = np.arange(1, n_agents)
    frames: list[tuple] = []
    for s in range(total + 1):
        t = s * scenario.dt
        if s >= 1:
            _select(swarm, prev_pos, pos, target, t_select, s, scenario)
        u = np.zeros((n_agents, 3))
        u[0] = scenario.leader.velocity_at(t)
        moving = followers[target[followers] >= 0]
        r = np.full(n_agents, np.nan)
        cos_theta = np.full(n_agents, np.nan)
        for i in moving:
            d = tuple((pos[target[i]] - pos[i]).tolist())
            u[i], u_prime[i], r[i], cos_theta[i] = law_terms(
                swarm.outer[i], swarm.inner[i], swarm.a[i], swarm.a_inner[i], swarm.l[i],
                swarm.k[i], swarm.sigma[i], d, u_prime[i],
            )  # fmt: skip
        if len(moving):
            _monitor(swarm, monitors, moving, u, vel, r, t, s, scenario.dt)
        tree_whole = len(moving) == n_agents - 1 and np.all(
            r[moving] <= swarm.rho[moving] * (1 + TOLERANCE)
        )
        is_frame = s % scenario.record_every == 0 or s == total
        if (
            not tree_whole
            and math.isinf(monitors.disconnected_at)
            and not leader_semi_connected(swarm.rho, pos)
        ):
            monitors.disconnected_at = t
        if is_frame:
            theta = np.arccos(np.clip(cos_theta, -1.0, 1.0))
            frame = (t, pos + origin, u.copy(), r, theta, monitors.window_accel.copy())
            frames.append(frame)
            monitors.window_accel[:] = 0.0
        if s < total:
            prev_pos, pos = pos, pos + scenario.dt * u
            vel = u
    return _result(scenario, swarm, monitors, frames, target, t_select, started)


def _select(
    swarm: _Swarm,
    prev_pos: np.ndarray,
    pos: np.ndarray,
    target: np.ndarray,
    t_select: np.ndarray,
    s: int,
    scenario: Scenario,
) -> None:
    """Resting followers pick targets from the crossings of step ``s - 1 -> s``."""
    resting = [i for i in range(1, len(pos)) if target[i] < 0]
    for i in resting:
        others = np.flatnonzero(np.arange(len(pos)) != i)
        j, tau = choose_target(
            others,
            prev_pos[others] - prev_pos[i],
            pos[others] - pos[i],
            swarm.rho[i],
            swarm.outer[i],
            swarm.inner[i],
            int(i),
            scenario.seed,
        )
        if j is not None:
            target[i] = j
            t_select[i] = (s - 1) * scenario.dt + tau * scenario.dt


def _monitor(
    swarm: _Swarm,
    monitors: _Monitors,
    moving: np.ndarray,
    u: np.ndarray,
    previous_u: np.ndarray,
    r: np.ndarray,
    t: float,
    s: int,
    dt: float,
) -> None:
    """Theorems 1-4 checked on the new commands of the followers that have a target."""
    ratio = r[moving] / swarm.rho[moving]
    monitors.max_r_ratio[moving] = np.maximum(monitors.max_r_ratio[moving], ratio)
    monitors.min_r[moving] = np.minimum(monitors.min_r[moving], r[moving])
    too_close = r[moving] < swarm.low[moving] * (1 - TOLERANCE)
    monitors.note("distance", t, moving, (ratio > 1 + TOLERANCE) | too_close, r[moving])
    speed = np.linalg.norm(u[moving], axis=1) / swarm.bound
    monitors.max_speed[moving] = np.maximum(monitors.max_speed[moving], speed)
    monitors.note("speed", t, moving, speed > 1 + TOLERANCE, speed)
    if s >= 1:
        change = np.linalg.norm(u[moving] - previous_u[moving], axis=1)
        accel = change / dt / swarm.accel[moving]
        monitors.max_accel[moving] = np.maximum(monitors.max_accel[moving], accel)
        monitors.window_accel[moving] = np.maximum(monitors.window_accel[moving], accel)
        monitors.note("acceleration", t, moving, accel > 1 + TOLERANCE, accel)


def leader_semi_connected(rho: np.ndarray, pos: np.ndarray) -> bool:
    """Whether every follower is reachable from the leader in the sensing graph (edge
    ``j -> i`` when ``|x_j - x_i| <= rho_i``, with the same slack as every bound), by
    repeated frontier expansion over the all-pairs distance matrix."""
    distance = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    senses = distance <= rho[None, :] * (1 + TOLERANCE)  # senses[j, i]: i senses j
    senses[:, 0] = False
    reached = np.zeros(len(pos), dtype=bool)
    reached[0] = True
    frontier = reached.copy()
    while frontier.any():
        frontier = senses[frontier].any(axis=0) & ~reached
        reached |= frontier
    return bool(reached.all())


def _first_violation(times: np.ndarray, values: np.ndarray) -> Violation | None:
    """The earliest violation over followers; the lowest follower number on a tie."""
    if not np.isfinite(times).any():
        return None
    agent = int(np.flatnonzero(times == times.min())[0])
    return Violation(float(times[agent]), agent, float(values[agent]))


def _result(
    scenario: Scenario,
    swarm: _Swarm,
    monitors: _Monitors,
    frames: list[tuple],
    target: np.ndarray,
    t_select: np.ndarray,
    started: float,
) -> SimulationResult:
    names = ("times", "positions", "velocities", "distances", "theta", "accel_peak_ratio")
    recorded = {name: np.array([f[k] for f in frames]) for k, name in enumerate(names)}
    metrics = _metrics(scenario, swarm, recorded, target, t_select)
    violations = {name: _first_violation(*monitors.first[name]) for name in monitors.first}
    disconnected = monitors.disconnected_at
    violations["connectivity"] = (
        None if math.isinf(disconnected) else Violation(float(disconnected), None, 0.0)
    )
    has_target = target >= 0
    return SimulationResult(
        scenario=scenario,
        **recorded,
        **metrics,
        targets=target.astype(np.int64),
        t_select=t_select,
        max_distance_ratio=np.where(has_target, monitors.max_r_ratio, np.nan),
        min_distance=np.where(has_target, monitors.min_r, np.nan),
        max_speed_ratio=monitors.max_speed,
        max_accel_ratio=monitors.max_accel,
        violations=violations,
        wall_time=time.perf_counter() - started,
    )


def _metrics(
    scenario: Scenario,
    swarm: _Swarm,
    recorded: dict[str, np.ndarray],
    target: np.ndarray,
    t_select: np.ndarray,
) -> dict[str, np.ndarray]:
    """Swarm metrics at every ``scenario.metrics_period``-th frame (``lambda_2`` every
    ``scenario.connectivity_period``-th), NaN elsewhere."""
    count = len(recorded["times"])
    out = {name: np.full(count, np.nan) for name in METRIC_NAMES}
    chosen, spectrum = scheduled(0, count, scenario.metrics_period, scenario.connectivity_period)
    if len(chosen):
        rho = np.nan_to_num(swarm.rho, nan=0.0)
        times, positions = recorded["times"][chosen], recorded["positions"][chosen]
        values = frame_metrics(times, positions, rho, target, t_select, spectrum)
        for name in METRIC_NAMES:
            out[name][chosen] = values[name]
    return out
