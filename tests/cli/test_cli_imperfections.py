"""Imperfect robots through the command line: every key of ``[sensing]``, ``[control]``,
``[actuation]``, ``[[faults]]``, the followers' own values (in ``[[followers]]`` tables and
in swarm-table columns) and ``leader.margin``, run by ``swarmnav run`` and echoed by
``report.json`` and ``swarmnav check``; the run folder read back by ``plot``, ``view`` and
``export`` says what the run said."""

from __future__ import annotations

import json
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from helpers import run_cli, small_scenario

import swarmnav as sn
from swarmnav.util.toml import dumps as to_toml

MEASURED = (
    "with imperfect robots the guarantees are measured on the run, not proven (the theorems "
    "assume ideal robots)"
)
TABLES = {
    "sensing": {"noise": 0.02, "delay": 0.034, "dropout": 0.1},
    "control": {"rate": 50.0, "on_lost_target": "hold", "lost_timeout": 0.5},
    "actuation": {"model": "second_order", "time_constant": 0.1},
    "faults": [
        {"follower": 2, "time": 6.0, "mode": "stop"},
        {"follower": 3, "time": 7.0, "mode": "vanish"},
    ],
}
OWN = {"sensing_noise": [0.01, None, None], "sensing_delay": [0.05, None, None]}
OWN["time_constant"] = [None, None, 0.2]


def moving_scenario() -> dict[str, Any]:
    """The small scenario for 8 s, the leader climbing for 4 s (each follower selects it),
    then along +x."""
    data = small_scenario()
    data["simulation"].update(duration=8.0, record_every=10)
    data["leader"]["segments"] = [
        {"until": 4.0, "direction": [0.0, 0.0, 1.0]},
        {"until": 8.0, "direction": [1.0, 0.0, 0.0]},
    ]
    return data


def _files(tmp: Path) -> dict[str, Path]:
    every = {**moving_scenario(), **TABLES}
    for number, follower in enumerate(every["followers"]):
        follower.update({k: v[number] for k, v in OWN.items() if v[number] is not None})
    swarm = {**moving_scenario(), **TABLES}
    rows = pd.DataFrame(
        [{k: v for k, v in f.items() if k != "position"} for f in swarm["followers"]]
    )
    for axis, name in enumerate("xyz"):
        rows[name] = [f["position"][axis] for f in swarm["followers"]]
    for key, values in OWN.items():
        rows[key] = values
    rows.to_csv(tmp / "swarm.csv", index=False)
    swarm["followers"] = {"file": "swarm.csv"}
    margin = moving_scenario()
    del margin["leader"]["speed"]
    margin["leader"]["margin"] = 0.2
    files = {"every": every, "swarm": swarm, "margin": margin}
    for name, data in files.items():
        (tmp / f"{name}.toml").write_text(to_toml(data))
    return {name: tmp / f"{name}.toml" for name in files}


@pytest.fixture(scope="module")
def done(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    tmp = tmp_path_factory.mktemp("robots")
    files = _files(tmp)
    jobs = {f"run {k}": ("run", v, "--out", tmp / k, "--quiet") for k, v in files.items()}
    jobs["run text"] = ("run", files["every"], "--out", tmp / "text")
    jobs["run stream"] = ("run", files["every"], "--out", tmp / "stream", "--stream", "-q")
    jobs.update({f"check {k}": ("check", v, "--json") for k, v in files.items()})
    jobs["check text"] = ("check", files["every"])
    jobs["check margin text"] = ("check", files["margin"])
    with ThreadPoolExecutor(2) as pool:
        results = dict(zip(jobs, pool.map(lambda a: run_cli(*a), jobs.values()), strict=True))
    folder = tmp / "every"
    later = {
        "plot": ("plot", folder),
        "view": ("view", folder),
        "export": ("export", folder, "--out", tmp / "every.csv"),
    }
    results.update({name: run_cli(*args) for name, args in later.items()})
    results["tmp"] = tmp
    return results


def _report(done: dict[str, Any], name: str) -> dict[str, Any]:
    return json.loads((done["tmp"] / name / "report.json").read_text())


@pytest.mark.parametrize("name", ["every", "swarm", "margin"])
def test_runs_exit_as_their_measured_guarantees(done, name):
    proc = done[f"run {name}"]
    report = _report(done, name)
    held = all(g["held"] for g in report["guarantees"].values())
    assert proc.returncode == (0 if held else 1), proc.stderr
    assert proc.stderr == ""


@pytest.mark.parametrize("name", ["every", "swarm"])
def test_report_echoes_every_key_and_the_followers_own_values(done, name):
    report = _report(done, name)
    entry = report["imperfections"]
    assert entry["ideal"] is False
    assert {key: entry[key] for key in TABLES} == TABLES
    assert entry["per_follower"] == OWN
    assert entry["tick_period"] == pytest.approx(0.02, abs=1e-15)  # 1 / (50 Hz 0.01 s) = 2
    assert entry["simulated_delay"] == pytest.approx(0.03, abs=1e-15)  # 3.4 steps
    assert report["guarantees_apply"] is False
    faults = [f["fault"] for f in report["followers"]]
    assert faults == [None, {"time": 6.0, "mode": "stop"}, {"time": 7.0, "mode": "vanish"}]


def test_a_swarm_table_and_followers_tables_run_alike(done):
    every, swarm = _report(done, "every"), _report(done, "swarm")
    for report in (every, swarm):
        del report["scenario"], report["wall_time_s"]
    assert every == swarm


def test_check_gives_the_imperfections_and_keeps_them_out_of_unsafe_reasons(done):
    proc = done["check every"]
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["imperfections"] == _report(done, "every")["imperfections"]
    assert summary["guarantees_apply"] is False
    assert summary["unsafe_reasons"] == []


def test_check_and_run_say_the_guarantees_are_measured(done):
    line = (
        "imperfect robots: sensing noise 0.02 m; sensing delay 0.034 s (0.03 s simulated); "
        "dropout 0.1; commands at 50 Hz (every 0.02 s); a lost target held for 0.5 s; "
        "second_order actuation (0.1 s); own sensing_noise for follower 1; own sensing_delay "
        "for follower 1; own time_constant for follower 3; follower 2 stops at 6 s; "
        "follower 3 vanishes at 7 s"
    )
    for name in ("check text", "run text"):
        lines = done[name].stdout.splitlines()
        assert line in lines, name
        assert MEASURED in lines, name
    assert "cmd |du/dt|/A" in done["run text"].stdout


def test_ideal_robots_print_no_such_line(done):
    assert "imperfect robots" not in done["check margin text"].stdout
    assert MEASURED not in done["check margin text"].stdout
    assert json.loads(done["check margin"].stdout)["imperfections"]["ideal"] is True


def test_leader_margin_sets_the_leader_speed(done):
    """``min_i V_i (1 - M / h_i)`` for followers 1-3 of Table 1 and M = 0.2 m:
    V = 0.6, 0.692, 0.671 m/s and h = 2, 2, 2.5 m give 0.54, 0.623, 0.617 m/s."""
    report = _report(done, "margin")
    assert report["leader_speed"] == pytest.approx(0.54, rel=1e-12)
    assert report["leader_margin"] == 0.2
    assert report["guarantees_apply"] is True
    assert json.loads(done["check margin"].stdout)["leader_speed"] == report["leader_speed"]
    assert "leader speed 0.54 m/s (from leader.margin = 0.2 m" in done["check margin text"].stdout


def test_a_streamed_run_reports_the_same(done):
    streamed, kept = _report(done, "stream"), _report(done, "every")
    assert (done["tmp"] / "stream" / "trajectory.h5").is_file()
    for report in (streamed, kept):
        del report["wall_time_s"]
    assert streamed == kept


def test_the_run_folder_says_what_the_run_said(done):
    folder = done["tmp"] / "every"
    for name in ("plot", "view", "export"):
        assert done[name].returncode == 0, done[name].stderr
    assert sn.load_run(folder).report == _report(done, "every")
    assert "imperfect robots: measured, not proven" in (folder / "viewer.html").read_text()
    table = pd.read_csv(done["tmp"] / "every.csv")
    assert len(table) == len(sn.load_run(folder).times) * 4


README = Path(__file__).resolve().parents[2] / "README.md"
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "two_followers.toml"


def test_the_readme_example_runs_as_documented(tmp_path):
    """The tables of the README's example, added to the quick start's file, are what the
    report echoes."""
    text = README.read_text(encoding="utf-8").split("### Imperfect robots", 1)[1]
    block = text.split("\n```\n", 2)[1]
    tables = tomllib.loads(block)
    path = tmp_path / "imperfect.toml"
    path.write_text(EXAMPLE.read_text() + "\n" + block)
    done = run_cli("run", path, "--out", tmp_path / "out", "--quiet")
    assert done.returncode in (0, 1), done.stderr
    entry = json.loads((tmp_path / "out" / "report.json").read_text())["imperfections"]
    for name, table in tables.items():
        if name == "faults":
            assert entry["faults"] == table
        else:
            assert {key: entry[name][key] for key in table} == table
    assert entry["tick_period"] == pytest.approx(0.05, abs=1e-15)  # 50 steps of 1 ms
