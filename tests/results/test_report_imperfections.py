"""The report of a run of imperfect robots, and its round trip through the run folder
(``trajectory.npz`` and ``trajectory.h5``); folders saved before imperfect robots still load."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers import small_scenario

import swarmnav as sn
from swarmnav.engine.storage import frame_sink
from swarmnav.results.run_files import ROBOT_ARRAYS
from swarmnav.scenario.scenario import scenario_from_dict


def moving_scenario() -> dict:
    """:func:`helpers.small_scenario` for 8 s with the leader climbing for 4 s, then along
    +x: it enters follower 1's ``rho''`` at 0.39 s, follower 2's at 2.5 s and follower 3's
    at 3.1 s, so each selects it."""
    data = small_scenario()
    data["simulation"].update(duration=8.0, record_every=10)
    data["leader"]["segments"] = [
        {"until": 4.0, "direction": [0.0, 0.0, 1.0]},
        {"until": 8.0, "direction": [1.0, 0.0, 0.0]},
    ]
    return data


def imperfect_scenario() -> dict:
    data = moving_scenario()
    data["sensing"] = {"noise": 0.02, "delay": 0.034, "dropout": 0.2}
    data["control"] = {"rate": 30.0, "on_lost_target": "hold", "lost_timeout": 0.5}
    data["actuation"] = {"model": "first_order", "time_constant": 0.2}
    data["faults"] = [{"follower": 2, "time": 6.0, "mode": "stop"}]
    data["followers"][2]["sensing_noise"] = 0.05
    return data


@pytest.fixture(scope="module")
def result() -> sn.SimulationResult:
    return sn.simulate(scenario_from_dict(imperfect_scenario(), "imperfect.toml"))


@pytest.fixture(scope="module")
def ideal() -> sn.SimulationResult:
    return sn.simulate(scenario_from_dict(moving_scenario(), "ideal.toml"))


def test_imperfect_robots_measure_the_guarantees_they_do_not_prove(result):
    report = result.report
    assert report["guarantees_apply"] is False
    assert not result.scenario.unsafe  # inside the theorems: only the robots are imperfect
    assert all(f["target"] == "leader" for f in report["followers"])


def test_report_echoes_the_imperfections_and_what_was_simulated(result):
    entry = result.report["imperfections"]
    assert entry == {
        "ideal": False,
        "sensing": {"noise": 0.02, "delay": 0.034, "dropout": 0.2},
        "control": {"rate": 30.0, "on_lost_target": "hold", "lost_timeout": 0.5},
        "actuation": {"model": "first_order", "time_constant": 0.2},
        "faults": [{"follower": 2, "time": 6.0, "mode": "stop"}],
        "per_follower": {"sensing_noise": [None, None, 0.05]},
        # 1 / (30 Hz * 0.01 s) = 3.33 steps, so a tick every 3 steps; 0.034 s is 3.4 steps
        "tick_period": pytest.approx(0.03, abs=1e-15),
        "simulated_delay": pytest.approx(0.03, abs=1e-15),
    }


def test_guarantees_give_the_actual_and_the_commanded_maxima(result):
    guarantees = result.report["guarantees"]
    speed, accel = guarantees["speed"], guarantees["acceleration"]
    assert speed["max_ratio"] == result.max_speed_ratio[1:].max()
    assert speed["max_command_ratio"] == result.max_command_speed_ratio[1:].max()
    assert accel["max_ratio"] == result.max_accel_ratio[1:].max()
    assert accel["max_command_ratio"] == result.max_command_accel_ratio[1:].max()
    # a lag of 0.2 s smooths the steps of a command held for 0.03 s: the robot accelerates
    # less than its command changes
    assert accel["max_ratio"] < accel["max_command_ratio"]
    assert "max_command_ratio" not in guarantees["distance"]


def test_each_follower_has_its_command_maxima_lost_time_and_fault(result):
    followers = result.report["followers"]
    for f in followers:
        i = f["number"]
        assert f["max_command_speed_ratio"] == result.max_command_speed_ratio[i]
        assert f["max_command_accel_ratio"] == result.max_command_accel_ratio[i]
        assert f["lost_target_time"] == result.lost_target_time[i]
    assert [f["fault"] for f in followers] == [None, {"time": 6.0, "mode": "stop"}, None]
    # a fifth of the detections dropped: every follower misses its target at some ticks
    assert all(f["lost_target_time"] > 0 for f in followers)
    assert max(f["lost_target_time"] for f in followers) < 8.0


def test_ideal_robots_command_what_they_do(ideal):
    report = ideal.report
    assert report["guarantees_apply"] is True
    assert report["imperfections"]["ideal"] is True
    assert report["imperfections"]["tick_period"] == 0.01
    for name in ("speed", "acceleration"):
        entry = report["guarantees"][name]
        assert entry["max_command_ratio"] == entry["max_ratio"]
    for f in report["followers"]:
        assert f["max_command_speed_ratio"] == f["max_speed_ratio"]
        assert f["max_command_accel_ratio"] == f["max_accel_ratio"]
        assert (f["lost_target_time"], f["fault"]) == (0.0, None)


def test_load_run_gives_back_an_imperfect_run(result, tmp_path):
    sn.save_run(result, tmp_path, figures=False)
    loaded = sn.load_run(tmp_path)
    assert loaded == result
    assert loaded.scenario.imperfections == result.scenario.imperfections
    assert loaded.report == result.report
    assert json.loads((tmp_path / "report.json").read_text()) == result.report


def test_a_streamed_imperfect_run_loads_the_same(tmp_path):
    sc = scenario_from_dict(imperfect_scenario(), "imperfect.toml")
    streamed = sn.simulate(sc, frames_to=frame_sink(sc, tmp_path, stream=True))
    sn.save_run(streamed, tmp_path, figures=False)
    loaded = sn.load_run(tmp_path)
    assert (tmp_path / "trajectory.h5").is_file()
    assert loaded.report == streamed.report
    assert loaded.scenario.imperfections == sc.imperfections
    loaded.positions.file.close()


def test_a_run_saved_before_imperfect_robots_still_loads(ideal, tmp_path):
    sn.save_run(ideal, tmp_path, figures=False)
    path = tmp_path / "trajectory.npz"
    with np.load(path) as archive:
        old = {k: v for k, v in archive.items() if k not in {*ROBOT_ARRAYS, "imperfections"}}
    del old["leader_margin"]
    np.savez_compressed(path, **old)
    loaded = sn.load_run(tmp_path)
    assert loaded.max_command_speed_ratio is None and loaded.lost_target_time is None
    assert loaded.scenario.imperfections.ideal
    report = loaded.report
    assert report["guarantees_apply"] is True
    for f, new in zip(report["followers"], ideal.report["followers"], strict=True):
        assert f == new  # the fallbacks: the actual ratios, no time lost, no fault


def test_damaged_imperfections_are_a_run_error(ideal, tmp_path):
    sn.save_run(ideal, tmp_path, figures=False)
    path = tmp_path / "trajectory.npz"
    with np.load(path) as archive:
        data = dict(archive.items())
    data["imperfections"] = np.array('{"sensing": 3}')
    np.savez_compressed(path, **data)
    with pytest.raises(sn.RunError, match="not a readable swarmnav run"):
        sn.load_run(tmp_path)
