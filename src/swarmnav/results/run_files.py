"""Writing a run to disk: ``report.json`` and ``trajectory.npz``, never half-written.

Every file is written to a temporary name in its folder and renamed into place, so a reader
(or an interrupted run) only ever sees complete files.
"""

from __future__ import annotations

import json
import os
import sys
import zipfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..frames.metrics import METRIC_NAMES
from ..frames.store import FRAME_FIELDS, frame_bytes
from ..method.avoidance import Avoidance
from ..method.imperfections import Imperfections
from ..method.leader import LeaderPath
from ..method.parameters import PARAMETER_NAMES, Follower, gain_columns
from ..scenario.scenario import Scenario
from ..util.atomic import atomic_path, write_json
from ..util.errors import RunError
from .result import SimulationResult, Violation

GAIN_NAMES = ("h", "V", "a", "a_inner", "l")


RESULT_ARRAYS = (
    *FRAME_FIELDS,
    "targets",
    "t_select",
    "max_distance_ratio",
    "min_distance",
    "max_speed_ratio",
    "max_accel_ratio",
)
"""The result's arrays, saved and read back under their own names (frames first)."""
ROBOT_ARRAYS = (
    "max_command_speed_ratio",
    "max_command_accel_ratio",
    "lost_target_time",
    "avoidance_followers",
    "avoidance_run",
    "avoidance_obstacles",
)
"""The result's arrays that runs saved before imperfect robots lack (then None when read)."""


def trajectory_arrays(result: SimulationResult) -> dict[str, np.ndarray]:
    """What ``trajectory.npz`` holds. Agent axes: 0 is the leader, ``i`` follower ``i``."""
    sc = result.scenario
    table = sc.table[1:]
    gains = gain_columns(dict(zip(PARAMETER_NAMES, table[:, :8].T, strict=True)), sc.gains)
    return {
        **{name: getattr(result, name) for name in RESULT_ARRAYS},
        "parameter_names": np.array(PARAMETER_NAMES),
        "parameters": table[:, :8],
        "gain_names": np.array(GAIN_NAMES),
        "gains": np.column_stack([gains[name] for name in GAIN_NAMES]),
        "initial_positions": sc.positions,
        "leader_until": sc.leader.until,
        "leader_velocity": sc.leader.velocity,
        "leader_position": sc.leader.position,
        "leader_speed_bound": np.float64(sc.leader_speed_bound),
        "dt": np.float64(sc.dt),
        "duration": np.float64(sc.duration),
        "seed": np.int64(sc.seed),
        "record_every": np.int64(sc.record_every),
        "graph_every": np.int64(sc.graph_every or 0),
        "metrics_every": np.int64(-1 if sc.metrics_every is None else sc.metrics_every),
        "allow_unsafe": np.bool_(sc.allow_unsafe),
        "gains_kind": np.array(sc.gains),
        "placement_generated": np.bool_(sc.placement_generated),
        "source": np.array(sc.source),
        "description": np.array(sc.description),
        "imperfections": np.array(json.dumps(sc.imperfections.as_dict())),
        "avoidance": np.array(json.dumps(None if sc.avoidance is None else sc.avoidance.as_dict())),
        "leader_margin": np.float64(np.nan if sc.leader_margin is None else sc.leader_margin),
        "violation_names": np.array(list(result.violations)),
        "violations": np.array([_violation_row(v) for v in result.violations.values()]),
        "wall_time": np.float64(result.wall_time),
        **{
            name: np.asarray(getattr(result, name))
            for name in (*METRIC_NAMES, *ROBOT_ARRAYS)
            if getattr(result, name) is not None
        },
    }


def _violation_row(v: Violation | None) -> tuple[float, float, float]:
    if v is None:
        return (np.inf, -1.0, 0.0)
    return (v.time, -1.0 if v.follower is None else float(v.follower), v.value)


def _result_from(data: dict[str, np.ndarray]) -> SimulationResult:
    followers = Follower.trusted_rows(data["parameters"])
    scenario = Scenario(
        followers=followers,
        positions=data["initial_positions"],
        leader=LeaderPath(data["leader_position"], data["leader_until"], data["leader_velocity"]),
        dt=float(data["dt"]),
        duration=float(data["duration"]),
        seed=int(data["seed"]),
        record_every=int(data["record_every"]),
        graph_every=int(data["graph_every"]) or None,
        metrics_every=_optional_count(data.get("metrics_every")),
        allow_unsafe=bool(data["allow_unsafe"]),
        source=str(data["source"]),
        description=str(data["description"]),
        placement_generated=bool(data["placement_generated"]),
        gains=str(data["gains_kind"]) if "gains_kind" in data else "paper",
        imperfections=_imperfections(data.get("imperfections")),
        leader_margin=_optional_float(data.get("leader_margin")),
        avoidance=_avoidance(data.get("avoidance")),
    )
    violations = {
        str(name): None
        if np.isinf(row[0])
        else Violation(float(row[0]), None if row[1] < 0 else int(row[1]), float(row[2]))
        for name, row in zip(data["violation_names"], data["violations"], strict=True)
    }
    return SimulationResult(
        scenario=scenario,
        **{name: data[name] for name in RESULT_ARRAYS},
        violations=violations,
        **{name: np.asarray(data[name]) for name in (*METRIC_NAMES, *ROBOT_ARRAYS) if name in data},
        wall_time=float(data["wall_time"]),
    )


def write_trajectory(result: SimulationResult, final: Path) -> Path:
    """Write ``trajectory.npz`` (compressed) atomically."""
    with atomic_path(final) as temporary, open(temporary, "wb") as handle:
        np.savez_compressed(handle, **trajectory_arrays(result))
    return Path(final)


def streamed_file(result: SimulationResult) -> Any:
    """The HDF5 file (``h5py.File``) a result's frames stream into, or None when they are
    in memory."""
    h5py = sys.modules.get("h5py")  # not loaded: nothing can have been streamed
    if h5py is None or not isinstance(result.positions, h5py.Dataset):
        return None
    return result.positions.file


def finish_streamed(result: SimulationResult, final: Path) -> Path:
    """Add everything but the frames to a streamed run's HDF5 file, then rename it to
    ``final`` (``trajectory.h5``). The result keeps reading its frames from it."""
    import h5py

    handle = streamed_file(result)
    assert handle is not None
    for name, values in trajectory_arrays(result).items():
        if name in FRAME_FIELDS:
            continue
        values = np.asarray(values)
        if values.dtype.kind == "U":
            values = values.astype(h5py.string_dtype())
        handle.create_dataset(name, data=values)
    handle.flush()
    os.replace(handle.filename, final)
    return Path(final)


def thinned(result: SimulationResult, max_frames: int) -> SimulationResult:
    """``result`` with at most about ``max_frames`` frames (every k-th), read into memory;
    for a streamed run also at most about :data:`PLOT_MAX_BYTES` of them."""
    if streamed_file(result) is not None:
        frame = frame_bytes(result.scenario.n + 1, 1)
        max_frames = max(2, min(max_frames, PLOT_MAX_BYTES // frame))
    step = max(1, -(-len(result.times) // max_frames))
    if step == 1 and streamed_file(result) is None:
        return result
    per_frame = [
        *FRAME_FIELDS,
        *(name for name in METRIC_NAMES if getattr(result, name) is not None),
    ]
    return replace(
        result, **{name: np.asarray(getattr(result, name)[::step]) for name in per_frame}
    )


PLOT_MAX_FRAMES = 4000
"""Figures of streamed runs are drawn from at most about this many frames."""
PLOT_MAX_BYTES = 2**30
"""... and from at most about this many bytes of them (a million followers: 14 frames)."""


def save_run(result: SimulationResult, out_dir: Path, figures: bool = True) -> list[Path]:
    """Write a run's files into ``out_dir`` (created if needed): the trajectory
    (``trajectory.npz``, or ``trajectory.h5`` for a run streamed to disk), the figures and,
    last, ``report.json``. Returns the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if streamed_file(result) is not None:
        written = [finish_streamed(result, out_dir / "trajectory.h5")]
    else:
        written = [write_trajectory(result, out_dir / "trajectory.npz")]
    for name in {"trajectory.h5", "trajectory.npz"} - {written[0].name}:
        (out_dir / name).unlink(missing_ok=True)  # an earlier run's, which load_run would read
    if figures:
        from ..viz.figures import write_figures

        written += write_figures(thinned(result, PLOT_MAX_FRAMES), out_dir)
    written.append(write_json(result.report, out_dir / "report.json", rows="followers"))
    return written


def load_run(run_dir: str | Path) -> SimulationResult:
    """The result saved in ``run_dir``, equal to the one saved. From ``trajectory.npz``, or
    from ``trajectory.h5`` (a streamed run), whose frames are then read lazily."""
    folder = Path(run_dir)
    h5_path, npz_path = folder / "trajectory.h5", folder / "trajectory.npz"
    try:
        if h5_path.is_file():
            import h5py

            handle = h5py.File(h5_path, "r")
            data = {
                name: handle[name] if name in FRAME_FIELDS else _h5_value(handle[name])
                for name in handle
            }
            return _result_from(data)
        if npz_path.is_file():
            with np.load(npz_path, allow_pickle=False) as archive:
                return _result_from(dict(archive))
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as error:
        message = " ".join(str(error).split()) or type(error).__name__
        raise RunError(str(folder), f"not a readable swarmnav run ({message})") from None
    raise RunError(str(run_dir), f"no trajectory.npz or trajectory.h5 in this folder ({folder})")


def _optional_count(value: Any) -> int | None:
    return None if value is None or int(value) < 0 else int(value)


def _optional_float(value: Any) -> float | None:
    return None if value is None or np.isnan(value) else float(value)


def _imperfections(text: Any) -> Imperfections:
    """The scenario's imperfections from their JSON (ideal robots for runs saved before)."""
    if text is None:
        return Imperfections()
    try:
        return Imperfections.from_dict(json.loads(str(text)))
    except (TypeError, AttributeError) as error:  # valid JSON of another shape
        raise ValueError(f"imperfections: {error}") from None


def _avoidance(text: Any) -> Avoidance | None:
    """The scenario's ``[avoidance]`` from its JSON (None for runs saved before or without)."""
    tables = None if text is None else json.loads(str(text))
    if tables is None:
        return None
    try:
        return Avoidance.from_dict(tables)
    except (TypeError, AttributeError, KeyError) as error:  # valid JSON of another shape
        raise ValueError(f"avoidance: {error}") from None


def _h5_value(dataset: Any) -> np.ndarray:
    import h5py

    if h5py.check_string_dtype(dataset.dtype) is not None:
        return np.asarray(dataset.asstr()[()])
    return dataset[()]
