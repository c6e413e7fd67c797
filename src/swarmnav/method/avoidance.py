"""Avoidance: the distance no two agents may come within, and the obstacles of the space.

A scenario's ``[avoidance]`` table (``distance`` D in m, ``horizon`` in s) turns on a safety
filter on every follower (:mod:`.avoidance_compiled`, docs/avoidance.md): the paper's command
where it keeps every sensed agent and obstacle at least D away, the nearest command that does
otherwise. ``[[obstacles]]`` are convex solids: a half-space ``plane`` (the side opposite its
``normal``), a ``sphere``, an axis-aligned ``box`` and a finite solid ``cylinder``. Off by
default: with no ``[avoidance]`` table nothing of this runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

SHAPES = {"plane": 0, "sphere": 1, "box": 2, "cylinder": 3}
"""Obstacle shapes and their codes in the rows of :func:`obstacle_rows`."""
SHAPE_KEYS = {
    "plane": ("point", "normal"),
    "sphere": ("center", "radius"),
    "box": ("min", "max"),
    "cylinder": ("base", "axis", "radius", "height"),
}
"""The keys each shape takes, all required."""
OBSTACLE_COLUMNS = 11
"""Columns of an obstacle row: the shape's code, then its numbers (see :func:`obstacle_row`)."""
SEPARATION_MONITORS = (
    "min_pair_distance",
    "min_pair_time",
    "first_collision_time",
    "first_collision_agent",
    "first_collision_other",
    "first_collision_distance",
    "agent_contacts",
    "obstacle_contacts",
)
"""The run's separation monitors, in order: least distance between two agents (m) and when
(s); the first contact closer than D (time s, inf if none; the agent; the other agent, or
``-(k + 1)`` for obstacle ``k``; the distance, m); how many times an agent came into contact
with another agent, with an obstacle."""
DEFAULT_HORIZON = 0.25
"""s: how far ahead a follower looks by default (the barrier's rate is ``1 / horizon``)."""


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: ``shape`` (a key of :data:`SHAPES`) and its values by key (m; vectors
    as 3-tuples, ``normal`` and ``axis`` of any non-zero length)."""

    shape: str
    values: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        return {"shape": self.shape, **{k: _plain(v) for k, v in self.values.items()}}


@dataclass(frozen=True)
class Avoidance:
    """``distance`` (m, D): no two agents, and no agent and obstacle, closer than this;
    ``horizon`` (s): the barrier's rate is ``gamma = 1 / horizon``; ``obstacles``."""

    distance: float
    horizon: float = DEFAULT_HORIZON
    obstacles: tuple[Obstacle, ...] = field(default_factory=tuple)

    @property
    def gamma(self) -> float:
        """The barrier's rate (1/s): the gap ``|d| - D`` shrinks at most as ``exp(-gamma t)``."""
        return 1.0 / self.horizon

    def as_dict(self) -> dict[str, Any]:
        """As the tables of a scenario file (``report.json`` and run folders)."""
        return {
            "distance": self.distance,
            "horizon": self.horizon,
            "obstacles": [o.as_dict() for o in self.obstacles],
        }

    @classmethod
    def from_dict(cls, tables: dict[str, Any]) -> Avoidance:
        """The inverse of :meth:`as_dict`."""
        obstacles = tuple(
            Obstacle(o["shape"], {k: _tupled(v) for k, v in o.items() if k != "shape"})
            for o in tables["obstacles"]
        )
        return cls(float(tables["distance"]), float(tables["horizon"]), obstacles)

    def rows(self) -> np.ndarray:
        """The obstacles as rows for the compiled kernels, shape (k, :data:`OBSTACLE_COLUMNS`)."""
        return obstacle_rows(self.obstacles)


def obstacle_row(obstacle: Obstacle) -> np.ndarray:
    """One obstacle as ``[code, ...]``: plane ``point, unit normal``; sphere ``center,
    radius``; box ``min, max``; cylinder ``base, unit axis, radius, height``."""
    v = obstacle.values
    if obstacle.shape == "plane":
        numbers = [*v["point"], *_unit(v["normal"])]
    elif obstacle.shape == "sphere":
        numbers = [*v["center"], v["radius"]]
    elif obstacle.shape == "box":
        numbers = [*v["min"], *v["max"]]
    else:
        numbers = [*v["base"], *_unit(v["axis"]), v["radius"], v["height"]]
    row = np.zeros(OBSTACLE_COLUMNS)
    row[0] = SHAPES[obstacle.shape]
    row[1 : 1 + len(numbers)] = numbers
    return row


def translated_rows(rows: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Obstacle rows (:func:`obstacle_row`) in coordinates whose origin is at ``offset`` (m):
    every point (a plane's point, a sphere's centre, a box's corners, a cylinder's base) less
    ``offset``; directions and sizes unchanged."""
    moved = rows.copy()
    moved[:, 1:4] -= offset
    boxes = rows[:, 0] == SHAPES["box"]
    moved[boxes, 4:7] -= offset
    return moved


def obstacle_rows(obstacles: Sequence[Obstacle]) -> np.ndarray:
    """Every obstacle's row (:func:`obstacle_row`), shape (k, :data:`OBSTACLE_COLUMNS`)."""
    rows = np.zeros((len(obstacles), OBSTACLE_COLUMNS))
    for k, obstacle in enumerate(obstacles):
        rows[k] = obstacle_row(obstacle)
    return rows


def _unit(vector: Sequence[float]) -> list[float]:
    size = math.sqrt(sum(c * c for c in vector))
    return [c / size for c in vector]


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple | list) else value


def _tupled(value: Any) -> Any:
    return tuple(float(c) for c in value) if isinstance(value, list | tuple) else float(value)


def leader_clearance(scenario: Any, samples_per_metre: float = 20.0) -> list[dict[str, Any]]:
    """Per obstacle, the least signed distance (m) from the leader's path to it and when
    (s): its path sampled every ``1 / samples_per_metre`` m and at every corner. Empty
    without ``[avoidance]``."""
    from .avoidance_compiled import obstacle_distance

    spec = scenario.avoidance
    if spec is None or not spec.obstacles:
        return []
    times = _path_times(scenario, samples_per_metre)
    points = _leader_points(scenario.leader, times)
    clearance = []
    for k, row in enumerate(spec.rows()):
        signed = np.array([obstacle_distance(row, *p)[0] for p in points])
        at = int(np.argmin(signed))
        clearance.append(
            {"obstacle": k + 1, "distance": float(signed[at]), "time": float(times[at])}
        )
    return clearance


def start_contacts(scenario: Any) -> dict[str, Any]:
    """What is already closer than D at the start: ``pairs``, the number of pairs of agents
    whose start positions are closer than D, with the ``closest`` of them ``(i, j, distance
    m)`` (agent 0 is the leader), and per obstacle within D of some agent at the start,
    ``obstacles`` entries ``(obstacle number, agents within D, nearest agent, its signed
    distance m)``. Empty without ``[avoidance]``."""
    from scipy.spatial import cKDTree

    from .avoidance_compiled import obstacle_distance

    spec = scenario.avoidance
    if spec is None:
        return {}
    positions = np.asarray(scenario.positions, dtype=float)
    pairs = cKDTree(positions).query_pairs(spec.distance, output_type="ndarray")
    closest = None
    if len(pairs):
        gaps = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
        at = int(np.argmin(gaps))
        closest = (int(pairs[at, 0]), int(pairs[at, 1]), float(gaps[at]))
    obstacles = []
    for k, row in enumerate(spec.rows()):
        signed = np.array([obstacle_distance(row, *p)[0] for p in positions])
        inside = np.flatnonzero(signed < spec.distance)
        if len(inside):
            at = int(np.argmin(signed))
            obstacles.append((k + 1, len(inside), at, float(signed[at])))
    return {"pairs": len(pairs), "closest": closest, "obstacles": obstacles}


def _path_times(scenario: Any, samples_per_metre: float) -> np.ndarray:
    """Times (s) that sample the leader's path: its corners and about ``samples_per_metre``
    points per metre travelled, at most 200,000."""
    leader = scenario.leader
    speed = max(leader.max_speed, 1e-12)
    count = int(min(200_000, max(2, scenario.duration * speed * samples_per_metre)))
    corners = np.asarray(leader.until, dtype=float)
    corners = corners[np.isfinite(corners) & (corners <= scenario.duration)]
    return np.unique(np.concatenate([np.linspace(0.0, scenario.duration, count), corners]))


def _leader_points(leader: Any, times: np.ndarray) -> np.ndarray:
    """The leader's positions (m) at ``times`` (s), integrating its piecewise-constant
    velocity."""
    until = np.asarray(leader.until, dtype=float)
    velocity = np.asarray(leader.velocity, dtype=float)
    starts = np.concatenate([[0.0], until[:-1]])
    points = np.repeat(np.asarray(leader.position, dtype=float)[None], len(times), axis=0)
    for begin, end, v in zip(starts, until, velocity, strict=True):
        span = np.clip(times, begin, end) - begin
        points += span[:, None] * v
    return points
