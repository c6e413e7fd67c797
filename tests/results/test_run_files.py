"""Saved runs: atomic files and an exact round trip through load_run."""

from __future__ import annotations

import json

import numpy as np
import pytest

import swarmnav as sn


@pytest.fixture(scope="module")
def result():
    return sn.simulate(sn.load_scenario("paper").with_changes(duration=12.0))


def test_load_run_gives_back_the_saved_result(result, tmp_path):
    sn.save_run(result, tmp_path, figures=False)
    loaded = sn.load_run(tmp_path)
    assert loaded == result
    assert loaded.report == result.report
    assert loaded.scenario.leader == result.scenario.leader


def test_equality_sees_a_changed_value(result, tmp_path):
    sn.save_run(result, tmp_path, figures=False)
    loaded = sn.load_run(tmp_path)
    loaded.positions[-1, 3, 0] += 1e-12
    assert loaded != result


def test_report_json_matches_report_and_no_temporary_files_remain(result, tmp_path):
    sn.save_run(result, tmp_path, figures=False)
    assert json.loads((tmp_path / "report.json").read_text()) == result.report
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json", "trajectory.npz"]


def test_trajectory_arrays_have_consistent_shapes(result, tmp_path):
    sn.save_run(result, tmp_path, figures=False)
    with np.load(tmp_path / "trajectory.npz") as data:
        frames, agents = data["times"].shape[0], result.scenario.n + 1
        assert data["positions"].shape == (frames, agents, 3)
        assert data["velocities"].shape == (frames, agents, 3)
        assert data["targets"].shape == (agents,)
        assert data["parameters"].shape == (result.scenario.n, 8)


def test_load_run_of_a_folder_without_a_run_names_it(tmp_path):
    with pytest.raises(sn.RunError, match=r"no trajectory\.npz"):
        sn.load_run(tmp_path)


def test_thinned_result_keeps_every_per_frame_array_aligned(result):
    from swarmnav.results.run_files import thinned

    frames = len(result.times)
    half = thinned(result, max_frames=(frames + 1) // 2)
    assert len(half.times) == (frames + 1) // 2
    for name in ("positions", "distances", "min_pair_distance", "components"):
        assert len(getattr(half, name)) == len(half.times), name
    np.testing.assert_array_equal(half.positions, result.positions[::2])
    np.testing.assert_array_equal(half.min_pair_distance, result.min_pair_distance[::2])


def test_report_json_gives_each_follower_one_line(result, tmp_path):
    sn.save_run(result, tmp_path, figures=False)
    lines = (tmp_path / "report.json").read_text().splitlines()
    entries = [json.loads(line.strip().rstrip(",")) for line in lines if '{"number": ' in line]
    assert entries == result.report["followers"]
    assert len(entries) == result.scenario.n


def test_figures_of_a_streamed_run_read_at_most_the_byte_budget(result, tmp_path, monkeypatch):
    from swarmnav.frames.store import HDF5Frames, frame_bytes
    from swarmnav.results import run_files

    agents = result.scenario.n + 1
    streamed = sn.simulate(result.scenario, frames_to=HDF5Frames(tmp_path / "f.h5", agents))
    frames = len(result.times)
    monkeypatch.setattr(run_files, "PLOT_MAX_BYTES", frame_bytes(agents, 5))
    few = run_files.thinned(streamed, max_frames=frames)
    step = -(-frames // 5)
    assert isinstance(few.positions, np.ndarray) and len(few.times) == len(range(0, frames, step))
    np.testing.assert_array_equal(few.positions, result.positions[::step])
    np.testing.assert_array_equal(few.accel_peak_ratio, result.accel_peak_ratio[::step])
