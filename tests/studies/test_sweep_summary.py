"""Reading results back (de-duplicated parts), per-axis summaries, figures, and the TOML
writer used to export a run's scenario."""

from __future__ import annotations

import math
import subprocess
import tomllib
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from helpers import COMMAND, ENV

from swarmnav.scenario.scenario import scenario_dict
from swarmnav.studies.rows import closest_pair, swarm_extent
from swarmnav.studies.runner import run_sweep
from swarmnav.studies.store import RESULTS, load_sweep, part_files
from swarmnav.studies.summary import (
    axis_table,
    slug,
    swept_parameters,
    wilson_interval,
    write_summary,
)
from swarmnav.util.errors import SweepError
from swarmnav.util.toml import dumps

SWEEP = """
base = "paper"
seed = 9
repeats = 3
[set]
"simulation.duration" = 5.0
[axes]
"leader.speed_factor" = [0.5, 2.5]
[random]
"followers.*.k" = { uniform = [-1.0, 1.0] }
"""


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    path = tmp_path_factory.mktemp("summary")
    (path / "sweep.toml").write_text(SWEEP)
    run_sweep(path / "sweep.toml", path / "out", workers=1, batch=1)
    return path / "out"


def test_wilson_interval_reference_values():
    # Wilson (1927) score interval, z = 1.96: 0 of 10 -> [0, 0.2775]; 5 of 10 -> 0.2366..0.7634
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    low, high = wilson_interval(3, 7)
    assert wilson_interval(4, 7) == pytest.approx((1 - high, 1 - low))
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_load_sweep_counts_each_run_once_the_latest_part_winning(folder):
    frame = load_sweep(folder)
    assert len(frame) == 6 and frame["run_id"].is_unique
    parts = part_files(folder / RESULTS)
    assert len(parts) == 1
    edited = frame.iloc[:2].copy()
    edited["error"] = "edited"
    edited.to_parquet(folder / RESULTS / "part-999999.parquet", index=False)
    try:
        again = load_sweep(folder)
        assert len(again) == 6
        assert again["error"].eq("edited").sum() == 2
        assert again["run_id"].tolist() == frame["run_id"].tolist()
    finally:
        (folder / RESULTS / "part-999999.parquet").unlink()


def test_random_parameters_are_recorded_and_binned(folder):
    frame = load_sweep(folder)
    assert swept_parameters(frame) == ["leader.speed_factor", "followers.*.k"]
    assert frame["followers.*.k"].between(-1, 1).all() and frame["followers.*.k"].nunique() == 6
    table = axis_table(frame, "followers.*.k", bins=3)
    assert table["runs"].sum() == 6 and len(table) <= 3


def test_axis_table_aggregates_per_value(folder):
    frame = load_sweep(folder)
    table = axis_table(frame, "leader.speed_factor")
    assert table.index.tolist() == [0.5, 2.5]
    for value, row in table.iterrows():
        runs = frame[frame["leader.speed_factor"] == value]
        assert row["runs"] == 3 and row["failed"] == 0
        assert row["kept"] == runs["connected_always"].mean()
        assert row["kept_low"] <= row["kept"] <= row["kept_high"]
        assert row["speed_max_ratio"] == runs["speed_max_ratio"].max()
        assert row["min_agent_distance"] == runs["min_agent_distance"].min()
    assert table.loc[2.5, "speed_max_ratio"] > 1.0 > table.loc[0.5, "speed_max_ratio"]


def test_summarize_prints_tables_and_writes_figures(folder):
    done = subprocess.run(
        [*COMMAND, "summarize", str(folder)], capture_output=True, text=True, env=ENV, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "leader.speed_factor" in done.stdout and "followers.*.k" in done.stdout
    for parameter in ("leader.speed_factor", "followers.*.k"):
        for suffix in (".png", ".csv"):
            path = folder / "summary" / f"{slug(parameter)}{suffix}"
            assert path.stat().st_size > 0
    table = pd.read_csv(folder / "summary" / "leader-speed_factor.csv", index_col=0)
    assert table["runs"].tolist() == [3, 3]


def test_closest_pair_and_extent_against_brute_force():
    rng = np.random.default_rng(0)
    positions = rng.normal(size=(7, 12, 3)) * 5
    pairs = [
        np.linalg.norm(f[i] - f[j]) for f in positions for i in range(12) for j in range(i + 1, 12)
    ]
    unevaluated = SimpleNamespace(positions=positions, min_pair_distance=None)
    assert closest_pair(unevaluated) == pytest.approx(min(pairs), rel=1e-12)
    partly = np.full(7, np.nan)
    partly[::3] = 100.0  # metrics at some frames only: computed from the frames instead
    assert closest_pair(SimpleNamespace(positions=positions, min_pair_distance=partly)) == (
        pytest.approx(min(pairs), rel=1e-12)
    )
    every = np.linspace(3.0, 2.0, 7)  # metrics at every frame: the run's own value
    assert closest_pair(SimpleNamespace(positions=positions, min_pair_distance=every)) == 2.0
    followers = positions[:, 1:]
    spread = np.linalg.norm(followers - followers.mean(axis=1, keepdims=True), axis=2).max(axis=1)
    assert swarm_extent(positions) == pytest.approx((spread.mean(), spread.max(), spread[-1]))


def test_toml_writer_round_trips_a_scenario():
    data, _ = scenario_dict("paper")
    data["name"] = 'quote " and \\ backslash'
    data["simulation"]["dt"] = 1e-05
    assert tomllib.loads(dumps(data)) == data


def test_list_valued_parameters_are_stored_as_json_text(tmp_path):
    (tmp_path / "sweep.toml").write_text(
        'base = "paper"\nrepeats = 2\n[set]\n"simulation.duration" = 2.0\n'
        '[swarm]\nn = 4\n[axes]\n"swarm.sigma" = [[-1.0, 0.0], [0.0, 1.0]]\n'
    )
    run_sweep(tmp_path / "sweep.toml", tmp_path / "out", workers=1)
    frame = load_sweep(tmp_path / "out")
    assert frame["status"].eq("done").all() and frame["n_followers"].eq(4).all()
    assert frame["swarm.sigma"].tolist() == ["[-1.0, 0.0]"] * 2 + ["[0.0, 1.0]"] * 2
    table = axis_table(frame, "swarm.sigma")
    assert table.index.tolist() == ["[-1.0, 0.0]", "[0.0, 1.0]"]
    assert table["runs"].tolist() == [2, 2]
    written = write_summary(frame, tmp_path / "summary")
    assert sorted(p.name for p in written) == ["swarm-sigma.csv", "swarm-sigma.png"]


@pytest.mark.parametrize("runs", [1, 7, 80, 100, 1000])
def test_wilson_interval_holds_its_estimate_and_stays_in_0_1(runs):
    for kept in range(runs + 1):
        low, high = wilson_interval(kept, runs)
        assert 0.0 <= low <= kept / runs <= high <= 1.0
    assert wilson_interval(runs, runs)[1] == 1.0 and wilson_interval(0, runs)[0] == 0.0


def test_a_second_store_is_refused_and_the_lock_file_goes_with_the_first(tmp_path):
    from swarmnav.studies.store import LOCK, SweepStore

    manifest = {"format": 1, "sweep": {}, "base": {}}
    with SweepStore(tmp_path, manifest):
        assert (tmp_path / LOCK).exists()
        with pytest.raises(SweepError, match=r"another sweep( \(process \d+\))? is writing here"):
            SweepStore(tmp_path, manifest)
    assert not (tmp_path / LOCK).exists()
    with SweepStore(tmp_path, manifest):  # free again
        pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs", "sweep.json"]


def test_results_of_an_older_sweep_are_still_read(tmp_path):
    from swarmnav.studies.store import LEGACY_RESULTS, parts_folder

    (tmp_path / LEGACY_RESULTS).mkdir()
    assert parts_folder(tmp_path) == tmp_path / LEGACY_RESULTS
    (tmp_path / LEGACY_RESULTS).rmdir()
    assert parts_folder(tmp_path).name == "runs"


def test_a_sweep_begun_with_the_old_ids_is_not_resumed(tmp_path):
    import json

    from swarmnav.studies.store import FORMAT, MANIFEST, SweepStore

    manifest = {"format": FORMAT, "sweep": {}, "base": {}}
    (tmp_path / MANIFEST).write_text(json.dumps({**manifest, "format": 1}))
    with pytest.raises(SweepError, match="different sweep"):
        SweepStore(tmp_path, manifest)
