"""What an envelope measured: per value of an axis, how many runs held, and the safe edge.

A run *held* when it finished and every guarantee (distance, speed, acceleration,
connectivity) held over the whole run: the row's ``status`` is ``done`` and its ``held`` is
true, which is when ``swarmnav run`` of the same scenario exits 0. A run that did not finish
(``status = failed``) counts as not held.

The safe edge of an axis along which a larger value is less safe is ``safe_max``: the largest
value ``v`` such that every run at every value ``<= v`` held (None when a run at the smallest
value broke a guarantee). Along an axis where larger is safer (``control.rate``) it is
``safe_min``: the smallest ``v`` such that every run at every value ``>= v`` held.

Per value, an axis also gives each guarantee apart (:data:`GUARANTEE_COLUMNS`: the runs in
which it held, and the largest ratio of its bound over the runs) and what the separation
monitors saw (:data:`SEPARATION`: the least distance between two agents, the least from an
agent to an obstacle, the contacts closer than D), over the finished runs; None where no run
at the value measures it (``collision_free`` and the contacts need ``[avoidance]``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..method.margins import margins
from ..scenario.scenario import Scenario
from .summary import wilson_interval


def safe_edge(values: Sequence[float], all_held: Sequence[bool], larger_is_safer: bool) -> Any:
    """The safe edge (see the module docstring) of ``values`` (ascending), where
    ``all_held[k]`` says whether every run at ``values[k]`` held; None when there is none."""
    order = range(len(values) - 1, -1, -1) if larger_is_safer else range(len(values))
    edge = None
    for k in order:
        if not all_held[k]:
            break
        edge = values[k]
    return edge


def held_counts(frame: pd.DataFrame, path: str, values: Sequence[float]) -> tuple[list, list]:
    """Per value of ``path``: the runs recorded and the runs that held (two lists)."""
    held = (frame["status"] == "done") & frame["held"].fillna(False).astype(bool)
    runs, kept = [], []
    for value in values:
        at = frame[path] == value
        runs.append(int(at.sum()))
        kept.append(int((held & at).sum()))
    return runs, kept


def failed_counts(frame: pd.DataFrame, path: str, values: Sequence[float]) -> list[int]:
    """Per value of ``path``: the runs that did not finish."""
    failed = frame["status"] != "done"
    return [int((failed & (frame[path] == value)).sum()) for value in values]


GUARANTEE_COLUMNS = {
    "distance": ("distance_held", "distance_max_ratio"),
    "speed": ("speed_held", "speed_max_ratio"),
    "acceleration": ("acceleration_held", "acceleration_max_ratio"),
    "connectivity": ("connected_always", None),
    "collision_free": ("collision_free", None),
}
"""Each guarantee's columns in a sweep's table: whether it held, and its largest ratio."""
SEPARATION = {
    "min_pair_distance": ("min_pair_distance", "min"),
    "min_obstacle_distance": ("min_obstacle_distance", "min"),
    "contacts": ("contacts", "sum"),
}
"""The envelope's separation entries: the column each is taken from and how."""


def guarantee_counts(frame: pd.DataFrame, path: str, values: Sequence[float]) -> dict[str, Any]:
    """Per guarantee of :data:`GUARANTEE_COLUMNS` and per value of ``path``: ``held``, the
    finished runs in which it held (None where none measures it), and ``max_ratio``, the
    largest ratio over them (for the guarantees with one)."""
    done = frame[frame["status"] == "done"]
    out: dict[str, Any] = {}
    for name, (held_column, ratio_column) in GUARANTEE_COLUMNS.items():
        held = []
        for value in values:
            measured = _column(done, path, value, held_column)
            held.append(int(measured.astype(bool).sum()) if len(measured) else None)
        out[name] = {"held": held}
        if ratio_column is not None:
            out[name]["max_ratio"] = _per_value(done, path, values, ratio_column, "max")
    return out


def separation(frame: pd.DataFrame, path: str, values: Sequence[float]) -> dict[str, Any]:
    """Per value of ``path``, over the finished runs: the entries of :data:`SEPARATION`."""
    done = frame[frame["status"] == "done"]
    return {key: _per_value(done, path, values, *how) for key, how in SEPARATION.items()}


def _per_value(
    frame: pd.DataFrame, path: str, values: Sequence[float], column: str, how: str
) -> list[Any]:
    """``how`` (``min``, ``max``, ``sum``) of ``column`` at each value; None where no run has
    a value of it."""
    out = []
    for value in values:
        numbers = _column(frame, path, value, column).astype(float)
        numbers = numbers[np.isfinite(numbers)]
        out.append(None if numbers.empty else _plain_number(getattr(numbers, how)(), how))
    return out


def _column(frame: pd.DataFrame, path: str, value: float, column: str) -> pd.Series:
    """The values of ``column`` in the rows at ``path = value``, missing ones left out (none
    in a table without the column)."""
    if column not in frame:
        return pd.Series([], dtype=float)
    return frame.loc[frame[path] == value, column].dropna()


def _plain_number(value: Any, how: str) -> float | int:
    return int(value) if how == "sum" else float(value)


def axis_result(
    frame: pd.DataFrame, path: str, values: Sequence[float], larger_is_safer: bool
) -> dict[str, Any]:
    """The envelope of one axis from its sweep's table: ``runs``, ``held``, ``failed``,
    ``held_fraction``, ``interval`` (95 % Wilson, ``[low, high]`` per value), ``safe_max``
    (or ``safe_min`` when ``larger_is_safer``), ``guarantees`` (:func:`guarantee_counts`) and
    the entries of :func:`separation`."""
    runs, kept = held_counts(frame, path, values)
    all_held = [k == n and n > 0 for k, n in zip(kept, runs, strict=True)]
    edge = safe_edge(values, all_held, larger_is_safer)
    return {
        "values": list(values),
        "runs": runs,
        "held": kept,
        "failed": failed_counts(frame, path, values),
        "held_fraction": [k / n if n else None for k, n in zip(kept, runs, strict=True)],
        "interval": [_interval(k, n) for k, n in zip(kept, runs, strict=True)],
        ("safe_min" if larger_is_safer else "safe_max"): edge,
        "guarantees": guarantee_counts(frame, path, values),
        **separation(frame, path, values),
    }


def _interval(kept: int, runs: int) -> list[float] | None:
    return list(wilson_interval(kept, runs)) if runs else None


def grid_result(
    frame: pd.DataFrame, rows: tuple[str, Sequence[float]], columns: tuple[str, Sequence[float]]
) -> dict[str, Any]:
    """The envelope over a grid, from its sweep's table: ``held_fraction``, ``held``, ``runs``
    and ``interval`` as lists of rows (one row per value of ``rows``, one entry per value of
    ``columns``), and per row the safe edge along the columns (``safe_max``, a list)."""
    row_path, row_values = rows
    column_path, column_values = columns
    table: dict[str, list] = {"runs": [], "held": [], "failed": [], "held_fraction": []}
    table["interval"], table["safe_max"] = [], []
    for value in row_values:
        result = axis_result(frame[frame[row_path] == value], column_path, column_values, False)
        for key in ("runs", "held", "failed", "held_fraction", "interval", "safe_max"):
            table[key].append(result[key])
    return table


def theorem1_margin(scenario: Scenario, speed_factors: Sequence[float]) -> np.ndarray:
    """Theorem 1's margin (m) at each leader speed factor ``f``: the least distance any
    follower keeps from either of its bounds, ``min_i h_i (1 - f U_leader / V_i)`` with
    ``h_i = min(rho - rho', rho'' - rho''')`` (see :mod:`swarmnav.method.margins`);
    negative where ``f U_leader`` exceeds some ``V_i``."""
    bound = scenario.leader_speed_bound
    out = []
    for factor in speed_factors:
        kept = margins(scenario.followers, factor * bound, scenario.gains)
        out.append(min(kept["margin_outer"].min(), kept["margin_inner"].min()))
    return np.array(out, dtype=float)
