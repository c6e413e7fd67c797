"""Swarms as tables: one row per follower in a CSV or Parquet file, and random swarms.

Columns are the follower keys (``sensing_radius, outer_radius, inner_radius, min_radius,
max_speed, max_accel, k, sigma``), optionally ``x, y, z`` (m), the initial position, and
optionally the per-follower imperfections ``sensing_noise`` (m), ``sensing_delay`` (s) and
``time_constant`` (s) (:data:`swarmnav.method.imperfections.PER_FOLLOWER_KEYS`), which override
the scenario's ``sensing.noise``, ``sensing.delay`` and ``actuation.time_constant`` for that
follower (an empty cell keeps the scenario's value). Row ``r`` (1-based, header not counted)
is follower ``r``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..method.imperfections import PER_FOLLOWER_KEYS
from ..method.parameters import PARAMETER_NAMES, Follower, parameter_problem
from ..method.placement import generate_placement
from ..util.errors import ScenarioError
from .random_swarm import random_followers

if TYPE_CHECKING:
    import pandas as pd

POSITION_COLUMNS = ("x", "y", "z")
SUFFIXES = (".csv", ".parquet", ".pq")
Overrides = dict[str, tuple[float, ...]]
"""Per-follower imperfections by key of ``PER_FOLLOWER_KEYS``, one value per follower (NaN:
the scenario's value), as :attr:`swarmnav.method.imperfections.Imperfections.per_follower`."""


def read_swarm(path: str | Path) -> tuple[tuple[Follower, ...], np.ndarray | None, Overrides]:
    """Followers, their positions (shape (n, 3), if the file has ``x, y, z``, else None) and
    the per-follower imperfections of its optional columns, from a CSV or Parquet file.
    Raises :class:`ScenarioError` naming the file, row and column."""
    path = Path(path)
    frame = _read_frame(path)
    source = str(path)
    columns = {str(c).strip(): frame[c] for c in frame.columns}
    _check_columns(columns, source)
    values = {
        name: _numbers(columns[name], name, source, empty_ok=name in PER_FOLLOWER_KEYS)
        for name in columns
    }
    if len(frame) == 0:
        raise ScenarioError(source, "", "has no rows (one row per follower is needed)")
    problem = parameter_problem({name: values[name] for name in PARAMETER_NAMES})
    if problem is not None:
        row, field, rule = problem
        raise ScenarioError(source, f"row {row + 1}, column {field}", rule)
    followers = Follower.trusted_rows(np.column_stack([values[name] for name in PARAMETER_NAMES]))
    positions = None
    if "x" in values:
        positions = np.column_stack([values[c] for c in POSITION_COLUMNS])
    return followers, positions, _overrides(values, source)


def _overrides(values: dict[str, np.ndarray], source: str) -> Overrides:
    """The per-follower imperfection columns, checked: finite, ``>= 0`` (``time_constant``
    ``> 0``); empty cells are NaN."""
    overrides = {}
    for name in PER_FOLLOWER_KEYS:
        if name not in values:
            continue
        column = values[name]
        positive = name == "time_constant"
        bad = column <= 0.0 if positive else column < 0.0
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            rule = "must be > 0" if positive else "must be >= 0"
            raise ScenarioError(
                source, f"row {row + 1}, column {name}", f"{rule} (got {column[row]:g})"
            )
        overrides[name] = tuple(column.tolist())
    return overrides


def random_swarm(
    n: int,
    seed: int = 0,
    leader_position: tuple[float, float, float] = (0.0, 0.0, 0.0),
    planar: bool = False,
    **ranges: tuple[float, float],
) -> pd.DataFrame:
    """A random heterogeneous swarm of ``n`` followers and a valid placement, as a table.

    Parameters are drawn as :mod:`swarmnav.scenario.random_swarm` documents (keyword ranges
    override the defaults), positions by :func:`swarmnav.generate_placement` around the leader at
    ``leader_position``; all from ``seed``. Columns: the follower keys, then ``x, y, z``.
    """
    import pandas as pd

    followers = random_followers(n, seed=seed, **ranges)
    positions = generate_placement(followers, leader_position, seed=seed, planar=planar)
    table = pd.DataFrame([f.as_dict() for f in followers], columns=list(PARAMETER_NAMES))
    for axis, name in enumerate(POSITION_COLUMNS):
        table[name] = positions[1:, axis]
    return table


def write_swarm(table: pd.DataFrame, path: str | Path) -> Path:
    """Write a swarm table to CSV or Parquet (by the suffix), atomically."""
    from ..util.atomic import atomic_path

    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise ScenarioError(str(path), "", "must end in .csv or .parquet")
    with atomic_path(path) as temporary:
        if path.suffix.lower() == ".csv":
            table.to_csv(temporary, index=False, float_format="%.17g")
        else:
            table.to_parquet(temporary, index=False)
    return path


def _read_frame(path: Path) -> pd.DataFrame:
    import pandas as pd  # loaded only for swarms given as tables

    if path.suffix.lower() not in SUFFIXES:
        raise ScenarioError(str(path), "", "a swarm file must end in .csv or .parquet")
    reader = pd.read_csv if path.suffix.lower() == ".csv" else pd.read_parquet
    if not path.is_file():
        raise ScenarioError(str(path), "", "no such file")
    try:
        return reader(path)
    except Exception as error:  # the readers raise many kinds; all mean "not a table"
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ScenarioError(str(path), "", f"cannot be read as a table ({message})") from None


def _check_columns(columns: dict[str, pd.Series], source: str) -> None:
    allowed = set(PARAMETER_NAMES) | set(POSITION_COLUMNS) | set(PER_FOLLOWER_KEYS)
    for name in columns:
        if name not in allowed:
            raise ScenarioError(source, f"column {name}", "unknown column")
    for name in PARAMETER_NAMES:
        if name not in columns:
            raise ScenarioError(source, f"column {name}", "required column is missing")
    present = [c for c in POSITION_COLUMNS if c in columns]
    if present and len(present) < 3:
        missing = next(c for c in POSITION_COLUMNS if c not in columns)
        raise ScenarioError(source, f"column {missing}", "give all of x, y, z or none")


def _numbers(column: pd.Series, name: str, source: str, empty_ok: bool = False) -> np.ndarray:
    """The column as floats; a row that is not a finite number (a boolean included) raises
    :class:`ScenarioError`, except, with ``empty_ok``, an empty cell (NaN). Only a column of
    mixed types is looked at value by value."""
    import pandas as pd

    values = pd.to_numeric(column, errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(values)
    if empty_ok:
        bad &= ~column.isna().to_numpy(dtype=bool)
    if column.dtype == bool:
        bad[:] = True
    elif column.dtype == object:
        bad |= column.map(lambda v: isinstance(v, bool)).to_numpy(dtype=bool)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise ScenarioError(
            source, f"row {row + 1}, column {name}", _not_a_number(column.iloc[row])
        )
    return values


def _not_a_number(cell: object) -> str:
    """Why a cell is refused, showing it as the file does."""
    if isinstance(cell, (bool, np.bool_)):
        return f"must be a finite number (got {str(bool(cell)).lower()})"
    if isinstance(cell, (float, np.floating)):
        shown = "an empty cell" if np.isnan(cell) else f"{float(cell):g}"
        return f"must be a finite number (got {shown})"
    return f"must be a finite number (got {str(cell)[:40]!r})"
