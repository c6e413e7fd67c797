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
