"""What an envelope measured: per value of an axis, how many runs held, and the safe edge.

A run *held* when it finished and every guarantee (distance, speed, acceleration,
connectivity) held over the whole run: the row's ``status`` is ``done`` and its ``held`` is
true, which is when ``swarmnav run`` of the same scenario exits 0. A run that did not finish
(``status = failed``) counts as not held.

The safe edge of an axis along which a larger value is less safe is ``safe_max``: the largest
value ``v`` such that every run at every value ``<= v`` held (None when a run at the smallest
value broke a guarantee). Along an axis where larger is safer (``control.rate``) it is
``safe_min``: the smallest ``v`` such that every run at every value ``>= v`` held.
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


def axis_result(
    frame: pd.DataFrame, path: str, values: Sequence[float], larger_is_safer: bool
) -> dict[str, Any]:
    """The envelope of one axis from its sweep's table: ``runs``, ``held``, ``failed``,
    ``held_fraction``, ``interval`` (95 % Wilson, ``[low, high]`` per value) and ``safe_max``
    (or ``safe_min`` when ``larger_is_safer``)."""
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
