"""Where a run's recorded frames go: memory, or an HDF5 file streamed as they are recorded.

The rule: frames stream to disk when asked, or when they would take more than
:data:`STREAM_BYTES` of memory. ``swarmnav run`` applies it; library users pass
``frames_to=frame_sink(scenario, folder)`` to :func:`swarmnav.simulate`.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..frames.store import FrameSink, HDF5Frames, frame_bytes
from ..scenario.scenario import Scenario

STREAM_BYTES = 256 * 2**20
"""Recorded frames larger than this (bytes) stream to disk by default."""


def frames_between(begin: int, end: int, total_steps: int, record_every: int) -> int:
    """Number of recorded frames among steps ``begin <= s < end``."""
    first = -(-begin // record_every) * record_every
    count = len(range(first, end, record_every))
    if begin <= total_steps < end and total_steps % record_every:
        count += 1
    return count


def recorded_frames(scenario: Scenario) -> int:
    """How many frames a run of ``scenario`` records."""
    return frames_between(0, scenario.steps + 1, scenario.steps, scenario.record_every)


def streams(scenario: Scenario) -> bool:
    """Whether the frames of ``scenario`` are too large to keep in memory by default."""
    return frame_bytes(scenario.n + 1, recorded_frames(scenario)) > STREAM_BYTES


def frame_sink(scenario: Scenario, folder: Path, stream: bool | None = None) -> FrameSink | None:
    """An HDF5 frame stream in ``folder`` when ``stream`` is true, or when it is None and
    :func:`streams` says so; None (frames kept in memory) otherwise. The file is a hidden
    temporary one until :func:`swarmnav.save_run` renames it ``trajectory.h5``."""
    if not (streams(scenario) if stream is None else stream):
        return None
    for stale in Path(folder).glob(".trajectory.h5.*"):
        stale.unlink()
    return HDF5Frames(Path(folder) / f".trajectory.h5.{os.getpid()}", scenario.n + 1)
