"""Random swarms and leader paths for studies, as scenario-file tables.

Every generator takes an explicit seed and returns plain dicts and lists (what a scenario
file parses to), so a generated run can be written out and replayed with ``swarmnav run``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..method.parameters import PARAMETER_NAMES, Follower
from ..method.placement import generate_placement
from .random_swarm import random_followers


def random_follower_tables(
    n: int, seed: int, ranges: dict[str, tuple[float, float]]
) -> list[dict[str, float]]:
    """``n`` random followers (see :func:`swarmnav.random_followers`) as follower tables."""
    return [f.as_dict() for f in random_followers(n, seed, **ranges)]


def place_followers(
    tables: list[dict[str, Any]], leader_position: Sequence[float], seed: int, planar: bool
) -> None:
    """Give every follower table a ``position`` (m) from :func:`generate_placement`."""
    followers = [Follower(**{name: t[name] for name in PARAMETER_NAMES}) for t in tables]
    positions = generate_placement(followers, leader_position, seed, planar=planar)
    for table, position in zip(tables, positions[1:], strict=True):
        table["position"] = [float(x) for x in position]


def random_leader_segments(
    turns: int, sharpness: float, segment_time: float, seed: int, planar: bool = False
) -> list[dict[str, Any]]:
    """``turns + 1`` segments of ``segment_time`` s, each heading turned from the previous
    one by ``sharpness`` x 180 degrees about a random axis (``planar``: about ``e_z``).

    The first heading is a random unit vector (horizontal when ``planar``). Returns
    scenario-file segment tables ``{until, direction}``.
    """
    rng = np.random.default_rng(seed)
    heading = _unit(rng.normal(size=3), planar)
    angle = np.pi * sharpness
    segments = []
    for k in range(turns + 1):
        segments.append({"until": (k + 1) * segment_time, "direction": heading.tolist()})
        heading = _turned(heading, angle, rng, planar)
    return segments


def _unit(vector: np.ndarray, planar: bool) -> np.ndarray:
    if planar:
        vector = np.array([vector[0], vector[1], 0.0])
    return vector / np.linalg.norm(vector)


def _turned(
    heading: np.ndarray, angle: float, rng: np.random.Generator, planar: bool
) -> np.ndarray:
    """``heading`` rotated by ``angle`` (rad) about a random axis orthogonal to it."""
    if planar:
        axis = np.array([0.0, 0.0, 1.0 if rng.random() < 0.5 else -1.0])
    else:
        axis = rng.normal(size=3)
        axis -= axis.dot(heading) * heading
        axis /= np.linalg.norm(axis)
    turned = np.cos(angle) * heading + np.sin(angle) * np.cross(axis, heading)
    return turned / np.linalg.norm(turned)
