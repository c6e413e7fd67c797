"""The long table of a run: values straight from the trajectory, and exact CSV/Parquet export."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import swarmnav as sn
from swarmnav.results import tables


@pytest.fixture(scope="module")
def result() -> sn.SimulationResult:
    sc = sn.load_scenario("paper")
    return sn.simulate(sc.with_changes(duration=25.0))


def test_shape_and_columns(result):
    df = result.to_dataframe()
    frames, agents = result.positions.shape[:2]
    assert list(df.columns) == list(tables.COLUMNS)
    assert len(df) == frames * agents
    assert df["agent"].dtype == np.int64 and df["target"].dtype == np.int64
    assert df["frame"].is_monotonic_increasing


def test_values_are_the_trajectory(result):
    df = result.to_dataframe()
    frames, agents = result.positions.shape[:2]
    grid = {name: df[name].to_numpy().reshape(frames, agents) for name in tables.COLUMNS}
    np.testing.assert_array_equal(grid["time"][:, 0], result.times)
    np.testing.assert_array_equal(grid["agent"][0], np.arange(agents))
    for k, axis in enumerate("xyz"):
        np.testing.assert_array_equal(grid[axis], result.positions[:, :, k])
        np.testing.assert_array_equal(grid[f"v{axis}"], result.velocities[:, :, k])
    np.testing.assert_array_equal(grid["distance"], result.distances)
    np.testing.assert_array_equal(grid["distance_ratio"], result.distance_ratio)
    np.testing.assert_array_equal(grid["speed_ratio"], result.speed_ratio)
    np.testing.assert_array_equal(grid["accel_ratio"][:, 1:], result.accel_peak_ratio[:, 1:])
    assert np.isnan(grid["accel_ratio"][:, 0]).all()  # the leader has no acceleration limit
    np.testing.assert_array_equal(grid["theta"], result.theta)


def test_target_is_held_from_selection_on(result):
    df = result.to_dataframe()
    for i in range(1, result.scenario.n + 1):
        rows = df[df["agent"] == i]
        selected = rows["time"] >= result.t_select[i]
        assert (rows.loc[selected, "target"] == result.targets[i]).all()
        assert (rows.loc[~selected, "target"] == -1).all()
        # the distance exists exactly while a target is held
        np.testing.assert_array_equal(rows["distance"].notna(), rows["target"] >= 0)
    assert (df.loc[df["agent"] == 0, "target"] == -1).all()


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_round_trips_exactly(result, tmp_path, fmt):
    path = tables.export_table(result, tmp_path / f"frames.{fmt}", fmt)
    assert sorted(tmp_path.iterdir()) == [path]  # no temporary file left
    back = pd.read_csv(path) if fmt == "csv" else pd.read_parquet(path)
    pd.testing.assert_frame_equal(back, result.to_dataframe(), check_exact=True)


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_in_blocks_equals_one_block(result, tmp_path, monkeypatch, fmt):
    whole = tables.export_table(result, tmp_path / f"whole.{fmt}", fmt)
    monkeypatch.setattr(tables, "_ROWS_PER_CHUNK", 50)  # many blocks of a few frames
    blocks = tables.export_table(result, tmp_path / f"blocks.{fmt}", fmt)
    read = pd.read_csv if fmt == "csv" else pd.read_parquet
    pd.testing.assert_frame_equal(read(blocks), read(whole), check_exact=True)


def test_export_agrees_with_the_saved_trajectory(result, tmp_path):
    sn.save_run(result, tmp_path, figures=False)
    tables.export_table(sn.load_run(tmp_path), tmp_path / "frames.parquet", "parquet")
    df = pd.read_parquet(tmp_path / "frames.parquet")
    with np.load(tmp_path / "trajectory.npz") as data:
        frames, agents = data["positions"].shape[:2]
        np.testing.assert_array_equal(
            df[["x", "y", "z"]].to_numpy().reshape(frames, agents, 3), data["positions"]
        )
        np.testing.assert_array_equal(df["theta"].to_numpy().reshape(frames, agents), data["theta"])


def test_unknown_format_writes_nothing(result, tmp_path):
    with pytest.raises(ValueError, match="fmt"):
        tables.export_table(result, tmp_path / "frames.xlsx", "xlsx")
    assert list(tmp_path.iterdir()) == []
