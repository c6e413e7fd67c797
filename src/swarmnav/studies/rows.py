"""One sweep run as one table row: the report's figures, flattened, plus swarm geometry.

Columns (units): ``n_followers``; ``leader_speed_bound`` and ``leader_speed`` (m/s);
``speed_factor`` (leader speed / bound); ``guarantees_apply``; ``held`` (every guarantee);
``connected_always``; ``first_disconnection_time`` (s, NaN if never); ``all_followers_selected``;
for ``distance``, ``speed`` and ``acceleration``: ``*_held``, ``*_max_ratio`` (max ``r/rho``,
``|u|/U_leader``, ``|du/dt|/A``) and ``*_first_violation`` (s, NaN if never);
``distance_min`` (m, closest any follower came to its target); ``min_agent_distance`` (m,
closest pair of agents, leader included, over the recorded frames); with ``[avoidance]``
(:func:`separation_row`): ``collision_free`` (the guarantee; NA without ``[avoidance]``),
``min_pair_distance`` (m, closest pair of agents: the report's
``avoidance.min_pair_distance``, seen at every step, or ``min_agent_distance`` without
``[avoidance]``), ``min_obstacle_distance`` (m, closest any agent came to any obstacle, NaN
without ``[[obstacles]]``) and ``contacts`` (times an agent came closer than D to another
agent or an obstacle; NA without ``[avoidance]``); ``extent_mean``,
``extent_max`` and ``extent_final`` (m, the swarm extent: the largest follower distance from
the followers' centroid, averaged over the frames, its maximum, and at the last frame);
``sim_time_s`` (s, time in :func:`swarmnav.simulate`). Scalar entries of a report ``metrics``
table, when there is one, become ``metrics.NAME`` columns.

A flown run (``--backend crazyflow``) has its figures from the true state of the drones, and
:data:`FLIGHT_DTYPES`' columns from the comparison with the ideal robots at the same rate:
``flight.targets_agree``, ``flight.max_t_select_difference_s`` (s),
``flight.ideal_held``, ``flight.ideal_speed_max_ratio``,
``flight.ideal_acceleration_max_ratio``, ``flight.rate_hz``, ``flight.start_s`` (s starting
the simulator) and ``flight.real_time_factor``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..frames.metrics import min_pair_distance
from ..results.result import SimulationResult

if TYPE_CHECKING:
    from ..flight.fly import Flight

RATIOS = ("distance", "speed", "acceleration")
FIGURE_DTYPES: dict[str, str] = {
    "n_followers": "Int64",
    "leader_speed_bound": "float64",
    "leader_speed": "float64",
    "speed_factor": "float64",
    "guarantees_apply": "boolean",
    "held": "boolean",
    "connected_always": "boolean",
    "first_disconnection_time": "float64",
    "all_followers_selected": "boolean",
    **{
        f"{name}_{what}": dtype
        for name in RATIOS
        for what, dtype in (("held", "boolean"), ("max_ratio", "float64"))
    },
    **{f"{name}_first_violation": "float64" for name in RATIOS},
    "distance_min": "float64",
    "min_agent_distance": "float64",
    "collision_free": "boolean",
    "min_pair_distance": "float64",
    "min_obstacle_distance": "float64",
    "contacts": "Int64",
    "extent_mean": "float64",
    "extent_max": "float64",
    "extent_final": "float64",
    "sim_time_s": "float64",
}

FLIGHT_DTYPES: dict[str, str] = {
    "flight.targets_agree": "boolean",
    "flight.max_t_select_difference_s": "float64",
    "flight.ideal_held": "boolean",
    "flight.ideal_speed_max_ratio": "float64",
    "flight.ideal_acceleration_max_ratio": "float64",
    "flight.rate_hz": "float64",
    "flight.start_s": "float64",
    "flight.real_time_factor": "float64",
}


def result_row(result: SimulationResult) -> dict[str, Any]:
    """The figures of one run (see the module docstring), JSON-like scalars only."""
    report = result.report
    guarantees = report["guarantees"]
    row: dict[str, Any] = {
        "n_followers": report["n_followers"],
        "leader_speed_bound": report["leader_speed_bound"],
        "leader_speed": report["leader_speed"],
        "speed_factor": report["leader_speed"] / report["leader_speed_bound"],
        "guarantees_apply": report["guarantees_apply"],
        "held": all(entry["held"] for entry in guarantees.values()),
        "connected_always": report["connected_always"],
        "first_disconnection_time": _float(report["first_disconnection_time"]),
        "all_followers_selected": report["all_followers_selected"],
        "distance_min": _float(guarantees["distance"]["min_distance"]),
    }
    for name in RATIOS:
        entry = guarantees[name]
        row[f"{name}_held"] = entry["held"]
        row[f"{name}_max_ratio"] = _float(entry["max_ratio"])
        first = entry["first_violation"]
        row[f"{name}_first_violation"] = math.nan if first is None else first["time"]
    row["min_agent_distance"] = closest_pair(result)
    row.update(separation_row(report, row["min_agent_distance"]))
    row["extent_mean"], row["extent_max"], row["extent_final"] = swarm_extent(result.positions)
    row["sim_time_s"] = result.wall_time
    row.update(_metrics(report))
    return row


def _float(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _metrics(report: dict[str, Any]) -> dict[str, Any]:
    metrics = report.get("metrics")
    if not isinstance(metrics, dict):
        return {}
    return {  # as floats, so a failed run's missing values (NaN) keep the column's type
        f"metrics.{name}": _float(value)
        for name, value in metrics.items()
        if (isinstance(value, (int, float)) and not isinstance(value, bool)) or value is None
    }


def separation_row(report: dict[str, Any], closest: float) -> dict[str, Any]:
    """The columns of what the separation monitors saw (see the module docstring), from the
    report and the closest pair over the frames (m, ``closest``)."""
    avoidance = report.get("avoidance")
    if avoidance is None:
        return {
            "collision_free": None,
            "min_pair_distance": closest,
            "min_obstacle_distance": math.nan,
            "contacts": None,
        }
    obstacles = [
        o["distance"] for o in avoidance["min_obstacle_distance"] if o["distance"] is not None
    ]
    return {
        "collision_free": report["guarantees"]["collision_free"]["held"],
        "min_pair_distance": _float(avoidance["min_pair_distance"]),
        "min_obstacle_distance": min(obstacles, default=math.nan),
        "contacts": avoidance["agent_contacts"] + avoidance["obstacle_contacts"],
    }


def swarm_extent(positions: np.ndarray) -> tuple[float, float, float]:
    """The swarm extent (m): the largest distance of a follower from the followers' centroid,
    from frames ``positions`` (F, n+1, 3; leader in column 0), as its mean over the frames,
    its maximum and its value at the last frame."""
    followers = positions[:, 1:, :]
    if followers.shape[0] == 0 or followers.shape[1] == 0:
        return math.nan, math.nan, math.nan
    centroid = followers.mean(axis=1, keepdims=True)
    extent = np.linalg.norm(followers - centroid, axis=2).max(axis=1)
    return float(extent.mean()), float(extent.max()), float(extent[-1])


def closest_pair(result: SimulationResult) -> float:
    """Smallest distance (m) between any two agents over the recorded frames: the run's own
    ``min_pair_distance`` metric where it was evaluated at every frame, else computed."""
    evaluated = result.min_pair_distance
    if evaluated is not None and len(evaluated) and np.isfinite(evaluated).all():
        return float(np.min(evaluated))
    gaps = [min_pair_distance(frame) for frame in np.asarray(result.positions)]
    return float(np.nanmin(gaps)) if gaps and not np.isnan(gaps).all() else math.nan


def flight_row(flight: Flight) -> dict[str, Any]:
    """The :data:`FLIGHT_DTYPES` columns of a flown run."""
    ideal = result_row(flight.ideal)
    compared = flight.comparison
    return {
        "flight.targets_agree": compared["targets_agree"],
        "flight.max_t_select_difference_s": _float(compared["max_t_select_difference_s"]),
        "flight.ideal_held": ideal["held"],
        "flight.ideal_speed_max_ratio": ideal["speed_max_ratio"],
        "flight.ideal_acceleration_max_ratio": ideal["acceleration_max_ratio"],
        "flight.rate_hz": flight.settings["rate_hz"],
        "flight.start_s": flight.start_s,
        "flight.real_time_factor": flight.result.scenario.duration / flight.fly_s,
    }
