"""Running sweeps: the same results whatever the workers (one process, a pool, a Dask
cluster), agreement with single runs, failed runs recorded, and resuming after a kill.

Sweeps are tiny: the paper scenario shortened to a few seconds. Everything but the timing
columns must be identical between two runs of the same sweep.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest
from helpers import COMMAND, ENV

from swarmnav.engine.driver import simulate
from swarmnav.studies import runner as sweeprun
from swarmnav.studies import worker as sweepworker
from swarmnav.studies.rows import result_row
from swarmnav.studies.runner import run_sweep
from swarmnav.studies.store import RESULTS, TIMING_COLUMNS, load_sweep, part_files
from swarmnav.studies.sweep import load_sweep_file
from swarmnav.util.errors import SweepError

SMALL = """
base = "paper"
seed = 2
repeats = 2
[set]
"simulation.duration" = 5.0
[axes]
"leader.speed_factor" = [0.8, 1.6]
"followers.*.sigma" = [-1.0, 1.0]
"""


def write(folder: Path, text: str, name: str = "sweep.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def comparable(frame: pd.DataFrame) -> pd.DataFrame:
    """The table without the columns that differ from one execution to the next."""
    return frame.drop(columns=[c for c in TIMING_COLUMNS if c in frame])


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> tuple[Path, pd.DataFrame]:
    """The small sweep run in this process (one worker): the reference table."""
    folder = tmp_path_factory.mktemp("small")
    path = write(folder, SMALL)
    state = run_sweep(path, folder / "out", workers=1)
    assert (state.done, state.failed) == (8, 0)
    return path, load_sweep(folder / "out")


def test_one_row_per_run_in_point_then_repeat_order(small):
    path, frame = small
    runs = load_sweep_file(path).runs()
    assert frame["run_id"].tolist() == [r.run_id for r in runs]
    assert frame["status"].eq("done").all()
    assert frame[["point", "repeat"]].values.tolist() == [[r.point, r.repeat] for r in runs]
    assert frame["speed_factor"].tolist() == pytest.approx(frame["leader.speed_factor"].tolist())
    assert frame["guarantees_apply"].tolist() == (frame["leader.speed_factor"] <= 1).tolist()


@pytest.mark.parametrize("method", ["fork", "forkserver"])
def test_two_workers_give_the_same_table(small, tmp_path, monkeypatch, method):
    if method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"no {method} here")
    monkeypatch.setattr(sweeprun, "start_method", lambda: method)
    path, reference = small
    run_sweep(path, tmp_path / "out", workers=2, batch=1)
    frame = load_sweep(tmp_path / "out")
    pd.testing.assert_frame_equal(comparable(frame), comparable(reference))
    assert frame["worker"].nunique() == 2


def test_dask_local_cluster_gives_the_same_table(small, tmp_path):
    distributed = pytest.importorskip("distributed")
    path, reference = small
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        command = [*COMMAND, "sweep", str(path), "--out", str(tmp_path / "out")]
        command += ["--scheduler", cluster.scheduler_address, "--quiet"]
        done = subprocess.run(command, env=ENV, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    frame = load_sweep(tmp_path / "out")
    assert frame["worker"].nunique() == 2  # both cluster workers took batches
    pd.testing.assert_frame_equal(comparable(frame), comparable(reference))


def test_rows_agree_with_simulating_each_point(small):
    path, frame = small
    sweep = load_sweep_file(path)
    for run, (_, row) in zip(sweep.runs(), frame.iterrows(), strict=True):
        expected = result_row(simulate(sweep.scenario(run)))
        for name, value in expected.items():
            if name not in TIMING_COLUMNS:
                assert row[name] == value or (pd.isna(row[name]) and pd.isna(value)), name


def test_rows_agree_with_swarmnav_run_of_the_exported_point(small, tmp_path):
    path, frame = small
    row = frame.iloc[-1]  # speed factor 1.6: outside the guarantees
    scenario_file = tmp_path / "point.toml"
    assert row["run_id"] == "p003-r1"
    export = [*COMMAND, "sweep-point", str(path), row["run_id"], "--out", str(scenario_file)]
    subprocess.run(export, check=True, env=ENV, timeout=300)
    done = subprocess.run(
        [*COMMAND, "run", str(scenario_file), "--out", str(tmp_path / "run"), "--quiet"],
        env=ENV,
        timeout=300,
    )
    report = json.loads((tmp_path / "run" / "report.json").read_text())
    assert done.returncode == (0 if row["held"] else 1)
    assert report["seed"] == row["seed"]
    assert report["leader_speed"] == row["leader_speed"]
    assert report["guarantees_apply"] == row["guarantees_apply"]
    assert report["connected_always"] == row["connected_always"]
    for name in ("distance", "speed", "acceleration"):
        assert report["guarantees"][name]["max_ratio"] == row[f"{name}_max_ratio"]
        assert report["guarantees"][name]["held"] == row[f"{name}_held"]


def test_a_failed_run_is_recorded_and_does_not_stop_the_sweep(tmp_path):
    # each value is valid with the other axes at their first value (so the sweep starts), but
    # min_radius 3.5 m with inner_radius 3 m breaks the radii's order: 2 speeds x 2 repeats fail
    axes = '"followers.1.min_radius" = [2.0, 3.5]\n"followers.1.inner_radius" = [4.0, 3.0]'
    text = SMALL.replace('"followers.*.sigma" = [-1.0, 1.0]', axes)
    path = write(tmp_path, text)
    done = subprocess.run(
        [*COMMAND, "sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1"],
        capture_output=True,
        text=True,
        env=ENV,
        timeout=300,
    )
    assert done.returncode == 1, done.stderr
    frame = load_sweep(tmp_path / "out")
    failed = frame[frame["status"] == "failed"]
    assert len(frame) == 16 and len(failed) == 4
    assert (failed["followers.1.min_radius"] == 3.5).all()
    assert (failed["followers.1.inner_radius"] == 3.0).all()
    rule = "follower 1: min_radius: must be smaller than inner_radius (3.5 >= 3)"
    assert failed["error"].str.contains(rule, regex=False).all()
    # listed at the end by run id: points 3 and 7 (the last axis varies fastest), 2 repeats
    ids = ["p003-r0", "p003-r1", "p007-r0", "p007-r1"]
    listed = done.stdout.splitlines()
    start = listed.index(
        "4 failed run(s) (replay one with swarmnav sweep-point SWEEP_FILE RUN_ID):"
    )
    lines = listed[start + 1 : start + 5]
    assert [line.split(":")[0].strip() for line in lines] == ids
    assert all(rule in line for line in lines)
    assert sorted(failed["run_id"].tolist()) == ids
    assert not (tmp_path / "out" / ".lock").exists()  # no lock left behind
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["runs", "sweep.json"]
    assert frame.loc[frame["status"] == "done", "connected_always"].notna().all()
    state = run_sweep(path, tmp_path / "out", workers=1)
    assert state.done == 0  # failed runs are recorded, not retried...
    state = run_sweep(path, tmp_path / "out", workers=1, retry_failed=True)
    assert (state.done, state.failed) == (4, 4)  # ...unless asked
    assert len(load_sweep(tmp_path / "out")) == 16


def test_a_folder_of_another_sweep_is_refused(small, tmp_path):
    path, _ = small
    run_sweep(path, tmp_path / "out", workers=1)
    other = write(tmp_path, SMALL.replace("seed = 2", "seed = 3"), "other.toml")
    with pytest.raises(SweepError, match="different sweep"):
        run_sweep(other, tmp_path / "out", workers=1)


def test_an_interrupted_sweep_resumes_to_the_same_table(small, tmp_path):
    path, reference = small
    calls = []

    def stop_after_three_batches(state):
        calls.append(state.done)
        if len(calls) == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(path, tmp_path / "out", workers=1, batch=1, progress=stop_after_three_batches)
    assert len(load_sweep(tmp_path / "out")) == 3
    state = run_sweep(path, tmp_path / "out", workers=1)
    assert (state.skipped, state.done) == (3, 5)
    frame = load_sweep(tmp_path / "out")
    pd.testing.assert_frame_equal(comparable(frame), comparable(reference))
    assert len(part_files(tmp_path / "out" / RESULTS)) == 1  # merged once complete


KILLED = """
base = "paper"
seed = 4
repeats = 8
[set]
"simulation.duration" = 30.0
[axes]
"leader.speed_factor" = [0.6, 0.9, 1.2, 1.5, 1.8]
"""


@pytest.fixture(scope="module")
def killed(tmp_path_factory) -> tuple[Path, pd.DataFrame]:
    folder = tmp_path_factory.mktemp("killed")
    path = write(folder, KILLED)
    run_sweep(path, folder / "reference", workers=1)
    return path, load_sweep(folder / "reference")


@pytest.mark.parametrize(
    ("how", "workers"), [(signal.SIGINT, "1"), (signal.SIGKILL, "2")], ids=["SIGINT", "SIGKILL"]
)
def test_killing_a_sweep_halfway_then_rerunning_gives_the_same_table(
    killed, tmp_path, how, workers
):
    path, reference = killed
    out = tmp_path / "out"
    command = [*COMMAND, "sweep", str(path), "--out", str(out), "--workers", workers]
    process = subprocess.Popen([*command, "--batch", "1"], env=ENV, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while len(part_files(out / RESULTS)) < 4 and time.monotonic() < deadline:
        assert process.poll() is None, "the sweep ended before it could be killed"
        time.sleep(0.01)
    process.send_signal(how)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == (130 if how == signal.SIGINT else -signal.SIGKILL), stderr
    partial = load_sweep(out)
    assert 4 <= len(partial) < len(reference)
    assert partial["run_id"].is_unique
    done = subprocess.run(command, env=ENV, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    frame = load_sweep(out)
    assert frame["run_id"].is_unique
    pd.testing.assert_frame_equal(comparable(frame), comparable(reference))


def crashing_batch(sweep, runs):
    """A worker that dies (as on a segmentation fault) when given a run of point 1."""
    if any(run.point == 1 for run in runs):
        os._exit(70)
    return sweepworker.run_batch(sweep, runs)


def test_a_dead_worker_fails_its_runs_and_the_sweep_goes_on(small, tmp_path, monkeypatch):
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("the crashing worker is patched in through fork")
    path, reference = small
    monkeypatch.setattr(sweeprun, "start_method", lambda: "fork")
    monkeypatch.setattr(sweeprun, "run_batch", crashing_batch)
    state = run_sweep(path, tmp_path / "out", workers=2, batch=1)
    frame = load_sweep(tmp_path / "out")
    assert state.remaining == 0 and len(frame) == 8
    lost = frame[frame["point"] == 1]
    assert lost["status"].eq("failed").all()
    assert lost["error"].str.startswith("worker lost (BrokenProcessPool").all()
    monkeypatch.undo()
    state = run_sweep(path, tmp_path / "out", workers=2, retry_failed=True)
    frame = load_sweep(tmp_path / "out")
    pd.testing.assert_frame_equal(comparable(frame), comparable(reference))
