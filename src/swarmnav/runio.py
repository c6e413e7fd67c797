"""Writing a run to disk: ``report.json`` and ``trajectory.npz``, never half-written.

Every file is written to a temporary name in its folder and renamed into place, so a reader
(or an interrupted run) only ever sees complete files.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .model import PARAMETER_NAMES
from .result import SimulationResult


@contextlib.contextmanager
def atomic_path(final: Path) -> Iterator[Path]:
    """A temporary path next to ``final``; renamed onto it when the block succeeds."""
    final = Path(final)
    handle, name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    os.close(handle)
    temporary = Path(name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)
    try:
        yield temporary
        os.replace(temporary, final)
    finally:
        temporary.unlink(missing_ok=True)


def write_json(data: Any, final: Path) -> Path:
    """Write ``data`` as indented JSON to ``final`` atomically."""
    with atomic_path(final) as temporary:
        temporary.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    return Path(final)


def trajectory_arrays(result: SimulationResult) -> dict[str, np.ndarray]:
    """What ``trajectory.npz`` holds. Agent axes: 0 is the leader, ``i`` follower ``i``."""
    sc = result.scenario
    gains = [f.gains for f in sc.followers]
    return {
        "times": result.times,
        "positions": result.positions,
        "velocities": result.velocities,
        "distances": result.distances,
        "theta": result.theta,
        "accel_peak_ratio": result.accel_peak_ratio,
        "targets": result.targets,
        "t_select": result.t_select,
        "parameter_names": np.array(PARAMETER_NAMES),
        "parameters": np.array([[getattr(f, p) for p in PARAMETER_NAMES] for f in sc.followers]),
        "gain_names": np.array(["h", "V", "a", "a_inner", "l"]),
        "gains": np.array([[g.h, g.V, g.a, g.a_inner, g.l] for g in gains]),
        "initial_positions": sc.positions,
        "leader_until": sc.leader.until,
        "leader_velocity": sc.leader.velocity,
        "leader_speed_bound": np.float64(sc.leader_speed_bound),
        "dt": np.float64(sc.dt),
        "duration": np.float64(sc.duration),
        "seed": np.int64(sc.seed),
        "record_every": np.int64(sc.record_every),
    }


def write_trajectory(result: SimulationResult, final: Path) -> Path:
    """Write ``trajectory.npz`` (compressed) atomically."""
    with atomic_path(final) as temporary, open(temporary, "wb") as handle:
        np.savez_compressed(handle, **trajectory_arrays(result))
    return Path(final)


def save_run(result: SimulationResult, out_dir: Path, figures: bool = True) -> list[Path]:
    """Write a run's files into ``out_dir`` (created if needed): the trajectory, the figures
    and, last, ``report.json``. Returns the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [write_trajectory(result, out_dir / "trajectory.npz")]
    if figures:
        from .plots import write_figures  # matplotlib is only loaded when figures are wanted

        written += write_figures(result, out_dir)
    written.append(write_json(result.report, out_dir / "report.json"))
    return written
