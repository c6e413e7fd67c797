"""The result of a simulation: recorded frames, per-follower monitors and the report."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import __version__
from .compare import dataclass_equal
from .model import PARAMETER_NAMES
from .scenario import Scenario

GUARANTEES = ("distance", "speed", "acceleration", "connectivity")


@dataclass(frozen=True)
class Violation:
    """First time (s) a guarantee broke, the follower (number, or None for the swarm) and the
    offending value (m for distance, a ratio for speed and acceleration)."""

    time: float
    follower: int | None
    value: float


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """What a run produced. Agent axes have the leader at index 0, follower ``i`` at ``i``.

    Recorded every ``record_every`` steps and at the end (``F`` frames):
    ``times`` (s, (F,)), ``positions`` (m, (F, n+1, 3)), ``velocities`` (m/s, (F, n+1, 3)),
    ``distances`` (``r_i``, m, (F, n+1), NaN before selection), ``theta`` (rad, (F, n+1)),
    ``accel_peak_ratio`` (largest ``|du_i/dt|/A_i`` since the previous frame, (F, n+1)).

    Over every step: ``targets`` ((n+1,), 0 is the leader, -1 none), ``t_select`` (s, NaN if
    never), ``max_distance_ratio`` (max ``r/rho``), ``min_distance`` (min ``r``, m),
    ``max_speed_ratio`` (max ``|u|/U_leader``), ``max_accel_ratio`` (max ``|du/dt|/A``),
    and ``violations``: the first :class:`Violation` of each guarantee, or None.

    Swarm metrics (see :mod:`swarmnav.metrics`), shape (F,), NaN at frames where they were not
    evaluated (every ``scenario.metrics_period`` frames): ``algebraic_connectivity`` (second
    smallest Laplacian eigenvalue of the mutual sensing graph), ``components`` (its connected
    components), ``tree_depth`` (of the target tree) and ``min_pair_distance`` (m, between any
    two agents).
    """

    __eq__ = dataclass_equal

    scenario: Scenario
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    distances: np.ndarray
    theta: np.ndarray
    accel_peak_ratio: np.ndarray
    targets: np.ndarray
    t_select: np.ndarray
    max_distance_ratio: np.ndarray
    min_distance: np.ndarray
    max_speed_ratio: np.ndarray
    max_accel_ratio: np.ndarray
    violations: dict[str, Violation | None]
    algebraic_connectivity: np.ndarray | None = None
    components: np.ndarray | None = None
    tree_depth: np.ndarray | None = None
    min_pair_distance: np.ndarray | None = None
    wall_time: float = field(default=0.0, compare=False)

    @property
    def distance_ratio(self) -> np.ndarray:
        """``r_i / rho_i`` at each frame, shape (F, n+1) (leader column NaN)."""
        rho = np.array([np.nan] + [f.sensing_radius for f in self.scenario.followers])
        return self.distances / rho

    @property
    def speed_ratio(self) -> np.ndarray:
        """``|u_i| / U_leader`` at each frame, shape (F, n+1)."""
        return np.linalg.norm(self.velocities, axis=2) / self.scenario.leader_speed_bound

    @property
    def held(self) -> bool:
        """Whether every guarantee held over the whole run."""
        return all(v is None for v in self.violations.values())

    @property
    def report(self) -> dict[str, Any]:
        """The machine-readable report (what ``report.json`` holds)."""
        return build_report(self)

    def plot(self) -> dict[str, Any]:
        """Every figure (:data:`swarmnav.plots.FIGURES`), as matplotlib Figures by name."""
        from .plots import plot_all

        return plot_all(self)

    def to_dataframe(self) -> Any:
        """One row per agent per recorded frame, as a pandas DataFrame
        (:func:`swarmnav.tables.to_dataframe` lists the columns)."""
        from .tables import to_dataframe

        return to_dataframe(self)


def build_report(result: SimulationResult) -> dict[str, Any]:
    """The report dict of ``result``; every value is JSON-serialisable."""
    sc = result.scenario
    connectivity = result.violations["connectivity"]
    return {
        "swarmnav_version": __version__,
        "scenario": sc.source,
        "n_followers": sc.n,
        "leader_speed_bound": sc.leader_speed_bound,
        "leader_speed": sc.leader_speed,
        "guarantees_apply": not sc.unsafe,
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
        "guarantees": {name: _guarantee(result, name) for name in GUARANTEES},
        "metrics": _metrics_entry(result),
        "followers": [
            _follower_entry(result, i, detailed=sc.n <= DETAILED_FOLLOWERS)
            for i in range(1, sc.n + 1)
        ],
        "wall_time_s": result.wall_time,
    }


_LIMITS = {
    "distance": "min_radius <= r <= sensing_radius",
    "speed": "|u| <= U_leader",
    "acceleration": "|du/dt| <= max_accel",
    "connectivity": "sensing graph leader semi-connected",
}


def _guarantee(result: SimulationResult, name: str) -> dict[str, Any]:
    violation = result.violations[name]
    entry: dict[str, Any] = {"held": violation is None, "rule": _LIMITS[name]}
    maxima = {
        "distance": result.max_distance_ratio,
        "speed": result.max_speed_ratio,
        "acceleration": result.max_accel_ratio,
    }
    if name in maxima:
        entry["max_ratio"] = _finite_max(maxima[name][1:])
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
    """Extremes of the swarm metrics over the frames where they were evaluated."""
    if result.min_pair_distance is None:
        return None
    evaluated = np.isfinite(np.asarray(result.min_pair_distance))
    if not evaluated.any():
        return None
    gaps = np.asarray(result.min_pair_distance)
    closest = int(np.nanargmin(gaps))
    return {
        "frames_evaluated": int(evaluated.sum()),
        "every_frames": result.scenario.metrics_period,
        "min_algebraic_connectivity": float(np.nanmin(result.algebraic_connectivity)),
        "max_components": int(np.nanmax(result.components)),
        "max_tree_depth": int(np.nanmax(result.tree_depth)),
        "min_pair_distance": float(gaps[closest]),
        "min_pair_distance_time": float(result.times[closest]),
    }


DETAILED_FOLLOWERS = 1000
"""Up to this many followers, each report entry also repeats its parameters and gains."""


def _follower_entry(result: SimulationResult, i: int, detailed: bool) -> dict[str, Any]:
    follower = result.scenario.followers[i - 1]
    target = int(result.targets[i])
    entry = {
        "number": i,
        "target": None if target < 0 else ("leader" if target == 0 else target),
        "t_select": _number(result.t_select[i]),
        "max_distance_ratio": _number(result.max_distance_ratio[i]),
        "min_distance": _number(result.min_distance[i]),
        "max_speed_ratio": float(result.max_speed_ratio[i]),
        "max_accel_ratio": float(result.max_accel_ratio[i]),
    }
    if detailed:
        entry["parameters"] = {name: getattr(follower, name) for name in PARAMETER_NAMES}
        entry["gains"] = vars(follower.gains)
    return entry


def _number(value: float) -> float | None:
    return None if not math.isfinite(value) else float(value)


def _finite_max(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(finite.max()) if len(finite) else None


def _finite_min(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(finite.min()) if len(finite) else None
