"""Data and helpers shared by the scenario tests: Table 1 of the paper, dict editing."""

from __future__ import annotations

import copy
from typing import Any

from swarmnav.method.parameters import PARAMETER_NAMES

# One list per parameter, one entry per follower 1..10.
TABLE_1 = {
    "sensing_radius": [9.0, 6.0, 8.0, 8.0, 7.0, 7.0, 8.0, 8.0, 7.0, 9.0],
    "outer_radius": [7.0, 4.0, 5.5, 5.5, 5.0, 5.5, 6.0, 5.5, 5.0, 7.5],
    "inner_radius": [4.0, 3.0, 4.0, 4.5, 3.0, 3.0, 4.0, 3.5, 3.0, 4.0],
    "min_radius": [2.0, 1.0, 1.5, 2.0, 1.0, 1.5, 2.0, 1.0, 1.0, 2.5],
    "max_speed": [0.6, 0.7, 0.8, 0.6, 0.7, 0.8, 0.6, 0.7, 0.8, 0.6],
    "max_accel": [2.0, 2.0, 1.5, 1.5, 2.0, 2.5, 2.0, 1.5, 2.0, 2.5],
    "k": [0.7, -0.9, 0.5, -0.3, 0.7, 0.1, -0.5, -0.9, 0.3, -0.7],
    "sigma": [1.0, -1.0, -1.0, 1.0, -1.0, -1.0, -1.0, 1.0, 1.0, -1.0],
}


def table_1_row(number: int) -> dict[str, float]:
    """Follower ``number`` (1-based) of Table 1 as follower keys."""
    return {name: TABLE_1[name][number - 1] for name in PARAMETER_NAMES}


DELETE = object()
"""Value for :func:`changed` that removes the key."""


def changed(data: dict[str, Any], path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    """A deep copy of the scenario dict ``data`` with the item at ``path`` set to ``value``
    (or removed, for :data:`DELETE`)."""
    data = copy.deepcopy(data)
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data
