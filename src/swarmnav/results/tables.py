"""A run as a table: one row per agent per recorded frame (pandas), and CSV/Parquet export.

Columns, in order (agent 0 is the leader, ``i`` follower ``i``):

=====================  ========================================================================
column                 meaning
=====================  ========================================================================
``frame``              recorded frame index (0..F-1)
``time``               t, s
``agent``              agent number (0 the leader)
``x, y, z``            position, m
``vx, vy, vz``         velocity u, m/s
``target``             target held at this time (0 the leader, -1 none: before selection)
``distance``           r, distance to the target, m (NaN without target)
``distance_ratio``     r / rho (NaN without target and for the leader)
``speed_ratio``        |u| / U_leader
``accel_ratio``        peak |du/dt| / A since the previous frame (NaN for the leader, which
                       has no acceleration limit)
``theta``              angle from e_z to the direction of the target, rad (NaN without target)
=====================  ========================================================================

Every value is the float64 (or int64) stored in ``trajectory.npz``, unchanged.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ..frames.metrics import targets_at
from ..util.atomic import atomic_path

if TYPE_CHECKING:  # annotations only
    from .result import SimulationResult

COLUMNS = (
    "frame",
    "time",
    "agent",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "target",
    "distance",
    "distance_ratio",
    "speed_ratio",
    "accel_ratio",
    "theta",
)
EXPORT_FORMATS = ("csv", "parquet")
_ROWS_PER_CHUNK = 1_000_000  # export memory bound: frames are written in blocks of this many rows


def to_dataframe(result: SimulationResult) -> pd.DataFrame:
    """``result`` as a long table: ``F * (n+1)`` rows (frame-major), columns :data:`COLUMNS`."""
    return _frame_table(result, 0, len(result.times))


def _frame_table(result: SimulationResult, begin: int, end: int) -> pd.DataFrame:
    """Rows of frames ``begin <= f < end``."""
    frames = np.arange(begin, end)
    count, agents = len(frames), result.positions.shape[1]
    times = result.times[begin:end]
    held = np.stack([targets_at(t, result.targets, result.t_select) for t in times])
    accel = result.accel_peak_ratio[begin:end].copy()
    accel[:, 0] = np.nan
    columns = {
        "frame": np.repeat(frames, agents),
        "time": np.repeat(times, agents),
        "agent": np.tile(np.arange(agents), count),
        **_xyz(result.positions[begin:end], ("x", "y", "z")),
        **_xyz(result.velocities[begin:end], ("vx", "vy", "vz")),
        "target": held.reshape(-1).astype(np.int64),
        "distance": result.distances[begin:end].reshape(-1),
        "distance_ratio": result.distance_ratio[begin:end].reshape(-1),
        "speed_ratio": result.speed_ratio[begin:end].reshape(-1),
        "accel_ratio": accel.reshape(-1),
        "theta": result.theta[begin:end].reshape(-1),
    }
    return pd.DataFrame(columns, columns=list(COLUMNS))


def _xyz(values: np.ndarray, names: tuple[str, str, str]) -> dict[str, np.ndarray]:
    return {name: values[:, :, k].reshape(-1) for k, name in enumerate(names)}


def _chunks(result: SimulationResult) -> Iterator[pd.DataFrame]:
    frames = len(result.times)
    step = max(1, _ROWS_PER_CHUNK // result.positions.shape[1])
    for begin in range(0, frames, step):
        yield _frame_table(result, begin, min(frames, begin + step))


def export_table(result: SimulationResult, path: str | os.PathLike[str], fmt: str) -> Path:
    """Write :func:`to_dataframe` of ``result`` to ``path`` as ``csv`` or ``parquet``.

    Written in blocks of frames (memory stays bounded for large swarms) to a temporary name,
    then renamed onto ``path``. CSV floats are written in full (shortest round-trip) precision.
    """
    if fmt not in EXPORT_FORMATS:
        raise ValueError(f"fmt must be one of {', '.join(EXPORT_FORMATS)}, not {fmt!r}")
    path = Path(path)
    with atomic_path(path) as temporary:
        if fmt == "csv":
            _write_csv(result, temporary)
        else:
            _write_parquet(result, temporary)
    return path


def _write_csv(result: SimulationResult, path: Path) -> None:
    with open(path, "w", newline="") as handle:
        for index, chunk in enumerate(_chunks(result)):
            chunk.to_csv(handle, index=False, header=index == 0)


def _write_parquet(result: SimulationResult, path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    writer = None
    try:
        for chunk in _chunks(result):
            table = pa.Table.from_pandas(chunk, preserve_index=False)
            if writer is None:
                writer = pq.ParquetWriter(path, table.schema)
            writer.write_table(table)
    finally:
        if writer is not None:
            writer.close()
