"""The report of a run (what ``report.json`` holds): guarantees, metrics and followers."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..frames.metrics import METRIC_NAMES
from ..method.avoidance import SEPARATION_MONITORS, leader_clearance
from ..method.guarantees import GUARANTEES, RULES
from ..method.imperfections import steps_of
from ..method.parameters import PARAMETER_NAMES
from ..util.version import __version__

if TYPE_CHECKING:  # annotations only
    from ..scenario.scenario import Scenario
    from .result import SimulationResult

AVOIDANCE_RUN = SEPARATION_MONITORS
"""The entries of ``SimulationResult.avoidance_run``, in order."""


def build_report(result: SimulationResult) -> dict[str, Any]:
    """The report dict of ``result``; every value is JSON-serialisable."""
    sc = result.scenario
    connectivity = result.violations["connectivity"]
    faults = {f.follower: {"time": f.time, "mode": f.mode} for f in sc.imperfections.faults}
    return {
        "swarmnav_version": __version__,
        "scenario": sc.source,
        "n_followers": sc.n,
        "leader_speed_bound": sc.leader_speed_bound,
        "leader_speed": sc.leader_speed,
        "leader_margin": sc.leader_margin,
        "guarantees_apply": sc.guarantees_apply,
        "imperfections": imperfections_entry(sc),
        "gains": sc.gains,
        "dt": sc.dt,
        "duration": sc.duration,
        "steps": sc.steps,
        "seed": sc.seed,
        "record_every": sc.record_every,
        "graph_every": sc.graph_every or sc.record_every,
        "placement_generated": sc.placement_generated,
        "connected_always": connectivity is None,
        "first_disconnection_time": None if connectivity is None else connectivity.time,
        "all_followers_selected": bool(np.all(result.targets[1:] >= 0)),
        "guarantees": {name: _guarantee(result, name) for name in GUARANTEES}
        | _collision_entry(result),
        "avoidance": avoidance_entry(result),
        "metrics": _metrics_entry(result),
        "followers": _follower_entries(result, sc.n <= DETAILED_FOLLOWERS, faults),
        "wall_time_s": result.wall_time,
    }


COLLISION_RULE = "no two agents, nor an agent and an obstacle, closer than avoidance.distance"


def _collision_entry(result: SimulationResult) -> dict[str, Any]:
    """The guarantee ``collision_free`` of a run with ``[avoidance]`` (none without)."""
    if "collision_free" not in result.violations:
        return {}
    v = result.violations["collision_free"]
    first = None
    if v is not None:
        run = dict(zip(AVOIDANCE_RUN, np.asarray(result.avoidance_run).tolist(), strict=True))
        other = int(run["first_collision_other"])
        first = {
            "time": v.time,
            "agent": "leader" if v.follower == 0 else v.follower,
            "other": f"obstacle {-other}" if other < 0 else ("leader" if other == 0 else other),
            "distance": v.value,
        }
    return {"collision_free": {"held": v is None, "rule": COLLISION_RULE, "first_violation": first}}


def avoidance_entry(result: SimulationResult) -> dict[str, Any] | None:
    """What the safety filter did and what the separation monitors saw (None without
    ``[avoidance]``): the settings, the least distances (between agents, to each obstacle),
    contacts counted, the leader's clearance from the obstacles, and per follower whose
    filter acted its time active (s), largest change of the command (m/s), first time, and
    where it was held out of its band (``band_left``, m; avoidance won over the band)."""
    spec = result.scenario.avoidance
    if spec is None or result.avoidance_run is None:
        return None
    run = dict(zip(AVOIDANCE_RUN, np.asarray(result.avoidance_run).tolist(), strict=True))
    per = np.asarray(result.avoidance_followers)
    obstacles = np.asarray(result.avoidance_obstacles)
    clearance = leader_clearance(result.scenario)
    closest, closest_time = _closest_pair(result, run)
    return {
        **spec.as_dict(),
        "min_pair_distance": closest,
        "min_pair_time": closest_time,
        "agent_contacts": int(run["agent_contacts"]),
        "obstacle_contacts": int(run["obstacle_contacts"]),
        "min_obstacle_distance": [
            {"obstacle": k + 1, "distance": _number(row[0]), "time": _number(row[1])}
            for k, row in enumerate(obstacles)
        ],
        "leader_clearance": clearance,
        "leader_too_close": [c["obstacle"] for c in clearance if c["distance"] < spec.distance],
        "filtered_followers": [
            {
                "follower": i,
                "active_time": float(per[i, 0]),
                "max_change": float(per[i, 1]),
                "first_time": _number(per[i, 2]),
                "band_left": float(per[i, 3]),
                "band_left_time": _number(per[i, 4]),
            }
            for i in range(1, len(per))
            if per[i, 0] > 0.0
        ],
        "overridden": [
            {"follower": i, "time": float(per[i, 4]), "band_left": float(per[i, 3])}
            for i in range(1, len(per))
            if math.isfinite(per[i, 4])
        ],
    }


def imperfections_entry(sc: Scenario) -> dict[str, Any]:
    """The robots' imperfections as the report (and ``check --json``) gives them: ``ideal``,
    the scenario's tables (:meth:`~swarmnav.method.imperfections.Imperfections.as_dict`),
    and what was simulated of them: ``tick_period`` (s between control ticks, whole steps of
    ``dt``) and ``simulated_delay`` (s, ``sensing.delay`` rounded to whole steps)."""
    imp = sc.imperfections
    return {
        "ideal": imp.ideal,
        **imp.as_dict(),
        "tick_period": imp.tick_steps(sc.dt) * sc.dt,
        "simulated_delay": float(steps_of(imp.delay, sc.dt)) * sc.dt,
    }


def command_ratios(result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """Per agent, max ``|u_cmd|/U_leader`` and max ``|du_cmd/dt|/A`` of the commands; for a
    result without them (saved before imperfect robots) those of the actual velocity, which
    ideal robots follow exactly."""
    speed, accel = result.max_command_speed_ratio, result.max_command_accel_ratio
    return (
        result.max_speed_ratio if speed is None else speed,
        result.max_accel_ratio if accel is None else accel,
    )


def _guarantee(result: SimulationResult, name: str) -> dict[str, Any]:
    violation = result.violations[name]
    entry: dict[str, Any] = {"held": violation is None, "rule": RULES[name]}
    maxima = {
        "distance": result.max_distance_ratio,
        "speed": result.max_speed_ratio,
        "acceleration": result.max_accel_ratio,
    }
    if name in maxima:
        entry["max_ratio"] = _finite_max(maxima[name][1:])
    commands = dict(zip(("speed", "acceleration"), command_ratios(result), strict=True))
    if name in commands:
        entry["max_command_ratio"] = _finite_max(commands[name][1:])
    if name == "distance":
        entry["min_distance"] = _finite_min(result.min_distance[1:])
    entry["first_violation"] = None if violation is None else _violation_entry(result, name)
    return entry


def _violation_entry(result: SimulationResult, name: str) -> dict[str, Any]:
    v = result.violations[name]
    assert v is not None
    entry: dict[str, Any] = {"time": v.time, "follower": v.follower}
    if name == "distance" and v.follower is not None:
        f = result.scenario.followers[v.follower - 1]
        entry["distance"] = v.value
        entry["limit"] = (
            f"sensing_radius = {f.sensing_radius:g} m"
            if v.value > f.sensing_radius
            else f"min_radius = {f.min_radius:g} m"
        )
    elif name in ("speed", "acceleration"):
        entry["ratio"] = v.value
    return entry


def _metrics_entry(result: SimulationResult) -> dict[str, Any] | None:
    """Extremes of the swarm metrics over the frames where they were evaluated, and how often
    each was: ``evaluated[name]`` gives the frames and the period (recorded frames)."""
    if result.min_pair_distance is None:
        return None
    evaluated = np.isfinite(np.asarray(result.min_pair_distance))
    if not evaluated.any():
        return None
    gaps = np.asarray(result.min_pair_distance)
    closest = int(np.nanargmin(gaps))
    lam = np.asarray(result.algebraic_connectivity)
    periods = dict.fromkeys(METRIC_NAMES, result.scenario.metrics_period)
    periods["algebraic_connectivity"] = result.scenario.connectivity_period
    return {
        "frames_evaluated": int(evaluated.sum()),
        "every_frames": result.scenario.metrics_period,
        "evaluated": {
            name: {
                "frames": int(np.isfinite(np.asarray(getattr(result, name))).sum()),
                "every_frames": periods[name],
            }
            for name in METRIC_NAMES
        },
        "min_algebraic_connectivity": _finite_min(lam),
        "max_components": int(np.nanmax(result.components)),
        "max_tree_depth": int(np.nanmax(result.tree_depth)),
        "min_pair_distance": float(gaps[closest]),
        "min_pair_distance_time": float(result.times[closest]),
    }


DETAILED_FOLLOWERS = 1000
"""Up to this many followers, each report entry also repeats its parameters and gains."""


def _follower_entries(
    result: SimulationResult, detailed: bool, faults: dict[int, dict[str, Any]]
) -> list[dict[str, Any]]:
    """One entry per follower, built column by column (a million followers take seconds)."""
    n = result.scenario.n
    speed, accel = command_ratios(result)
    lost = result.lost_target_time
    targets = [None if t < 0 else ("leader" if t == 0 else t) for t in result.targets[1:].tolist()]
    columns = zip(
        range(1, n + 1),
        targets,
        _numbers(result.t_select[1:]),
        _numbers(result.max_distance_ratio[1:]),
        _numbers(result.min_distance[1:]),
        np.asarray(result.max_speed_ratio[1:], dtype=float).tolist(),
        np.asarray(result.max_accel_ratio[1:], dtype=float).tolist(),
        np.asarray(speed[1:], dtype=float).tolist(),
        np.asarray(accel[1:], dtype=float).tolist(),
        [0.0] * n if lost is None else np.asarray(lost[1:], dtype=float).tolist(),
        strict=True,
    )
    entries = [
        {
            "number": i,
            "target": target,
            "t_select": t_select,
            "max_distance_ratio": distance_ratio,
            "min_distance": min_distance,
            "max_speed_ratio": speed_ratio,
            "max_accel_ratio": accel_ratio,
            "max_command_speed_ratio": command_speed,
            "max_command_accel_ratio": command_accel,
            "lost_target_time": lost_time,
            "fault": faults.get(i),
        }
        for (
            i, target, t_select, distance_ratio, min_distance, speed_ratio, accel_ratio,
            command_speed, command_accel, lost_time,
        ) in columns
    ]  # fmt: skip
    if detailed:
        for entry, follower in zip(entries, result.scenario.followers, strict=True):
            entry["parameters"] = {name: getattr(follower, name) for name in PARAMETER_NAMES}
            entry["gains"] = vars(follower.gains)
    return entries


def _closest_pair(result: SimulationResult, run: dict[str, float]) -> tuple[Any, Any]:
    """The least distance (m) between two agents and when (s): the loop's monitor sees every
    step but only pairs within its grid cell (at least D), the swarm metrics every pair at
    the frames where they were evaluated; the smaller of the two."""
    best, when = run["min_pair_distance"], run["min_pair_time"]
    if result.min_pair_distance is not None:
        gaps = np.asarray(result.min_pair_distance)
        if np.isfinite(gaps).any() and np.nanmin(gaps) < best:
            frame = int(np.nanargmin(gaps))
            best, when = float(gaps[frame]), float(result.times[frame])
    return _number(best), _number(when)


def _number(value: float) -> float | None:
    """``value`` as a JSON number, None where it is not finite."""
    return None if not math.isfinite(value) else float(value)


def _numbers(values: np.ndarray) -> list[float | None]:
    """``values`` as floats, None where not finite."""
    values = np.asarray(values, dtype=float)
    return [
        v if finite else None
        for v, finite in zip(values.tolist(), np.isfinite(values).tolist(), strict=True)
    ]


def _finite_max(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(finite.max()) if len(finite) else None


def _finite_min(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(finite.min()) if len(finite) else None
