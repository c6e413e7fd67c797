"""Where recorded frames go during a run: memory, or an HDF5 file streamed chunk by chunk.

A frame holds, per agent, position and velocity (m, m/s), ``r`` (m), ``theta`` (rad) and the
acceleration-ratio peak since the previous frame; ``FRAME_FIELDS`` names them. Streaming keeps
a run's memory flat however long it is: each chunk of frames is appended to resizable HDF5
datasets and dropped, and the result reads them back lazily.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np

FRAME_FIELDS = ("times", "positions", "velocities", "distances", "theta", "accel_peak_ratio")
_FRAME_SHAPES = {"times": (), "positions": (3,), "velocities": (3,)}


class FrameSink(Protocol):
    """Receives the frames of each chunk, in order, and hands back all of them. A chunk's
    frames are written into :meth:`buffers`, then handed to :meth:`append`."""

    def buffers(self, count: int) -> tuple[np.ndarray, ...]: ...

    def append(self, chunk: tuple[np.ndarray, ...]) -> None: ...

    def frames(self) -> dict[str, np.ndarray]: ...


def frame_buffers(count: int, n_agents: int) -> tuple[np.ndarray, ...]:
    """Unfilled arrays for ``count`` frames of ``n_agents`` agents, in ``FRAME_FIELDS``
    order."""
    return (
        np.empty(count),
        np.empty((count, n_agents, 3)),
        np.empty((count, n_agents, 3)),
        np.empty((count, n_agents)),
        np.empty((count, n_agents)),
        np.empty((count, n_agents)),
    )


class MemoryFrames:
    """Frames kept in memory, in arrays for the whole run (``n_frames`` frames of
    ``n_agents`` agents) that each chunk is written into: nothing is copied at the end."""

    def __init__(self, n_frames: int, n_agents: int) -> None:
        self._arrays = frame_buffers(n_frames, n_agents)
        self._filled = 0

    def buffers(self, count: int) -> tuple[np.ndarray, ...]:
        return tuple(a[self._filled : self._filled + count] for a in self._arrays)

    def append(self, chunk: tuple[np.ndarray, ...]) -> None:
        count = len(chunk[0])
        for array, values in zip(self._arrays, chunk, strict=True):
            target = array[self._filled : self._filled + count]
            if not np.shares_memory(target, values):
                target[...] = values
        self._filled += count

    def frames(self) -> dict[str, np.ndarray]:
        return {
            name: array[: self._filled]
            for name, array in zip(FRAME_FIELDS, self._arrays, strict=True)
        }


class HDF5Frames:
    """Frames appended to an HDF5 file at ``path`` (datasets named by ``FRAME_FIELDS``,
    first axis the frame); :meth:`frames` returns the open, lazily read datasets."""

    def __init__(self, path: str | Path, n_agents: int) -> None:
        import h5py  # loaded only when frames are streamed

        self.path = Path(path)
        self.n_agents = n_agents
        self._spare: tuple[np.ndarray, ...] | None = None
        self.file = h5py.File(self.path, "w")
        for name in FRAME_FIELDS:
            tail = _FRAME_SHAPES.get(name, ())
            per_agent = () if name == "times" else (n_agents, *tail)
            self.file.create_dataset(
                name,
                shape=(0, *per_agent),
                maxshape=(None, *per_agent),
                chunks=(max(1, min(64, 2**20 // max(1, n_agents))), *per_agent),
                dtype="f8",
            )

    def buffers(self, count: int) -> tuple[np.ndarray, ...]:
        """Arrays for the next ``count`` frames, reused from chunk to chunk."""
        if self._spare is None or len(self._spare[0]) < count:
            self._spare = frame_buffers(count, self.n_agents)
        return tuple(a[:count] for a in self._spare)

    def append(self, chunk: tuple[np.ndarray, ...]) -> None:
        count = len(chunk[0])
        if count == 0:
            return
        for name, values in zip(FRAME_FIELDS, chunk, strict=True):
            dataset = self.file[name]
            start = dataset.shape[0]
            dataset.resize(start + count, axis=0)
            dataset[start:] = values

    def frames(self) -> dict[str, np.ndarray]:
        self.file.flush()
        return {name: self.file[name] for name in FRAME_FIELDS}


def frame_bytes(n_agents: int, n_frames: int) -> int:
    """Bytes the frames of a run take in memory (nine float64 per agent and frame)."""
    return 9 * 8 * n_agents * n_frames
