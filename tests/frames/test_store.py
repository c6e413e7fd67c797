"""Frames kept in memory: each chunk written in place into the run's arrays, or copied there
when it was filled elsewhere."""

from __future__ import annotations

import numpy as np

from swarmnav.frames.store import FRAME_FIELDS, MemoryFrames, frame_buffers


def _fill(chunk, first: int) -> None:
    for k, array in enumerate(chunk):
        array[...] = first + k + np.arange(len(array)).reshape(-1, *([1] * (array.ndim - 1)))


def test_chunks_written_in_place_and_chunks_copied_end_up_in_order():
    sink = MemoryFrames(5, 2)
    in_place = sink.buffers(2)
    _fill(in_place, 0)
    sink.append(in_place)
    elsewhere = frame_buffers(3, 2)
    _fill(elsewhere, 100)
    sink.append(elsewhere)
    frames = sink.frames()
    assert list(frames) == list(FRAME_FIELDS)
    np.testing.assert_array_equal(frames["times"], [0, 1, 100, 101, 102])
    assert frames["positions"].shape == (5, 2, 3)
    np.testing.assert_array_equal(frames["positions"][:, 1, 2], [1, 2, 101, 102, 103])
    np.testing.assert_array_equal(frames["accel_peak_ratio"][:, 0], [5, 6, 105, 106, 107])


def test_a_run_stopped_early_hands_back_only_the_frames_written():
    sink = MemoryFrames(10, 1)
    chunk = sink.buffers(3)
    _fill(chunk, 0)
    sink.append(chunk)
    assert all(len(values) == 3 for values in sink.frames().values())
