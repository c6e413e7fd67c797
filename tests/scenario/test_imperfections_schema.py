"""The imperfect-robot keys of scenario files and swarm tables, through the command line:
every broken rule is exit 2 with one line naming the file, the field and the rule, and
nothing written; the defaults (empty tables) are the paper's ideal robots, bit for bit."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from helpers import DELETE, changed, run_cli, run_main, small_scenario

from swarmnav.scenario.scenario import load_scenario, scenario_dict
from swarmnav.scenario.swarm_table import read_swarm
from swarmnav.util.errors import ScenarioError
from swarmnav.util.toml import dumps as to_toml

pytestmark = pytest.mark.filterwarnings("error")


def _leader_margin(margin: Any) -> dict[str, Any]:
    return changed(
        changed(small_scenario(), ("leader", "speed"), DELETE), ("leader", "margin"), margin
    )


BAD = {
    "negative noise": (
        ("sensing", {"noise": -0.1}),
        "sensing.noise: input should be greater than or equal to 0 (got -0.1)",
    ),
    "negative delay": (
        ("sensing", {"delay": -1.0}),
        "sensing.delay: input should be greater than or equal to 0 (got -1.0)",
    ),
    "dropout of 1": (
        ("sensing", {"dropout": 1.0}),
        "sensing.dropout: input should be less than 1 (got 1.0)",
    ),
    "delay beyond the history kept": (
        ("sensing", {"delay": 2000.0}),
        "sensing.delay: at most 100000 steps of dt are allowed (got 200000)",
    ),
    "misspelt sensing key": (
        ("sensing", {"nosie": 0.1}),
        "sensing.nosie: unknown key (did you mean 'noise'?)",
    ),
    "noise as text": (
        ("sensing", {"noise": "0.1"}),
        "sensing.noise: input should be a valid number (got '0.1')",
    ),
    "noise as a boolean": (
        ("sensing", {"noise": True}),
        "sensing.noise: input should be a valid number (got True)",
    ),
    "noise not finite": (
        ("sensing", {"noise": float("nan")}),
        "sensing.noise: input should be a finite number (got nan)",
    ),
    "sensing not a table": (("sensing", 3), "sensing: must be a table (got 3)"),
    "rate above 1 / dt": (
        ("control", {"rate": 200.0}),
        "control.rate: must be at most 1 / dt = 100 Hz (commands cannot change within a step)",
    ),
    "rate of zero": (
        ("control", {"rate": 0.0}),
        "control.rate: input should be greater than 0 (got 0.0)",
    ),
    "rate as text": (
        ("control", {"rate": "fast"}),
        "control.rate: input should be a valid number (got 'fast')",
    ),
    "unknown on_lost_target": (
        ("control", {"on_lost_target": "wait"}),
        "control.on_lost_target: input should be 'stop' or 'hold' (got 'wait')",
    ),
    "negative lost_timeout": (
        ("control", {"lost_timeout": -1.0}),
        "control.lost_timeout: input should be greater than or equal to 0 (got -1.0)",
    ),
    "unknown actuation model": (
        ("actuation", {"model": "third_order"}),
        "actuation.model: input should be 'ideal', 'first_order' or 'second_order' "
        "(got 'third_order')",
    ),
    "second order faster than 2 dt": (
        ("actuation", {"model": "second_order", "time_constant": 0.015}),
        "actuation.time_constant: must be at least 2 dt = 0.02 s for the second-order model",
    ),
    "time_constant of zero": (
        ("actuation", {"time_constant": 0.0}),
        "actuation.time_constant: input should be greater than 0 (got 0.0)",
    ),
    "time_constant as a list": (
        ("actuation", {"time_constant": [0.1]}),
        "actuation.time_constant: input should be a valid number (got [0.1])",
    ),
    "fault of follower 0": (
        ("faults", [{"follower": 0, "time": 1.0, "mode": "stop"}]),
        "faults[1].follower: input should be greater than 0 (got 0)",
    ),
    "fault of a follower beyond n": (
        ("faults", [{"follower": 4, "time": 1.0, "mode": "stop"}]),
        "faults[1].follower: no follower 4 (the swarm has 3)",
    ),
    "two faults of one follower": (
        (
            "faults",
            [
                {"follower": 1, "time": 1.0, "mode": "stop"},
                {"follower": 1, "time": 2.0, "mode": "vanish"},
            ],
        ),
        "faults[2].follower: follower 1 already has a fault (one per follower)",
    ),
    "unknown fault mode": (
        ("faults", [{"follower": 1, "time": 1.0, "mode": "explode"}]),
        "faults[1].mode: input should be 'stop' or 'vanish' (got 'explode')",
    ),
    "negative fault time": (
        ("faults", [{"follower": 1, "time": -1.0, "mode": "stop"}]),
        "faults[1].time: input should be greater than or equal to 0 (got -1.0)",
    ),
    "fault follower not an integer": (
        ("faults", [{"follower": 1.0, "time": 1.0, "mode": "stop"}]),
        "faults[1].follower: input should be a valid integer (got 1.0)",
    ),
    "fault without a mode": (
        ("faults", [{"follower": 1, "time": 1.0}]),
        "faults[1].mode: required key is missing",
    ),
}


def _bad_file(tmp_path: Path, table: str, value: Any) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(changed(small_scenario(), (table,), value)))
    return path


def _refused(monkeypatch, capsys, path: Path, out: Path) -> str:
    """``swarmnav run`` of ``path`` exits 2, writes nothing and prints one line; that line."""
    code, stdout, stderr = run_main(monkeypatch, capsys, "run", path, "--out", out, "--quiet")
    assert code == 2, stderr
    assert stdout == ""
    assert len(stderr.splitlines()) == 1
    assert not out.exists()
    return stderr.strip()


@pytest.mark.parametrize("case", list(BAD))
def test_every_broken_rule_is_one_line_naming_the_field(case, tmp_path, monkeypatch, capsys):
    (table, value), message = BAD[case]
    path = _bad_file(tmp_path, table, value)
    line = _refused(monkeypatch, capsys, path, tmp_path / "out")
    assert line.startswith(f"swarmnav: error: {path}: {message}")


LEADER = {
    "speed and margin both": (
        changed(small_scenario(), ("leader", "margin"), 0.1),
        "leader: give 'speed' or 'margin' (which sets the speed that leaves that margin), not both",
    ),
    "margin too large for any speed": (
        _leader_margin(5.0),
        "leader.margin: no leader speed leaves 5 m to every follower (the margin must be below "
        "every follower's min(sensing_radius - outer_radius, inner_radius - min_radius))",
    ),
    "negative margin": (
        _leader_margin(-1.0),
        "leader.margin: input should be greater than or equal to 0 (got -1.0)",
    ),
    "margin as text": (
        _leader_margin("0.1"),
        "leader.margin: input should be a valid number (got '0.1')",
    ),
}


@pytest.mark.parametrize("case", list(LEADER))
def test_leader_margin_rules(case, tmp_path, monkeypatch, capsys):
    data, message = LEADER[case]
    path = tmp_path / "leader.toml"
    path.write_text(to_toml(data))
    assert _refused(monkeypatch, capsys, path, tmp_path / "out") == (
        f"swarmnav: error: {path}: {message}"
    )


FOLLOWER_OVERRIDES = {
    "negative sensing_noise": (
        ("sensing_noise", -1.0),
        "follower 2: sensing_noise: input should be greater than or equal to 0 (got -1.0)",
    ),
    "sensing_delay as text": (
        ("sensing_delay", "x"),
        "follower 2: sensing_delay: input should be a valid number (got 'x')",
    ),
    "time_constant of zero": (
        ("time_constant", 0.0),
        "follower 2: time_constant: must be > 0 (got 0)",
    ),
    "own time_constant faster than 2 dt": (
        ("time_constant", 0.01),
        "follower 2: time_constant: must be at least 2 dt = 0.02 s for the second-order model",
    ),
}


@pytest.mark.parametrize("case", list(FOLLOWER_OVERRIDES))
def test_followers_own_values_are_checked(case, tmp_path, monkeypatch, capsys):
    (key, value), message = FOLLOWER_OVERRIDES[case]
    data = changed(small_scenario(), ("followers", 1, key), value)
    model = "second_order" if "2 dt" in case else "first_order"
    data["actuation"] = {"model": model, "time_constant": 0.1}
    path = tmp_path / "own.toml"
    path.write_text(to_toml(data))
    line = _refused(monkeypatch, capsys, path, tmp_path / "out")
    assert line.startswith(f"swarmnav: error: {path}: {message}")


def _swarm_file(tmp_path: Path, column: str, cells: list[Any]) -> Path:
    """The small scenario's followers as ``swarm.csv`` with one more column, and a scenario
    ``scenario.toml`` that reads it."""
    data = small_scenario()
    rows = [{k: v for k, v in f.items() if k != "position"} for f in data["followers"]]
    table = pd.DataFrame(rows)
    for axis, name in enumerate("xyz"):
        table[name] = [f["position"][axis] for f in data["followers"]]
    table[column] = cells
    table.to_csv(tmp_path / "swarm.csv", index=False)
    data["followers"] = {"file": "swarm.csv"}
    data["actuation"] = {"model": "second_order", "time_constant": 0.1}
    path = tmp_path / "scenario.toml"
    path.write_text(to_toml(data))
    return path


SWARM_CELLS = {
    "negative sensing_noise": (
        ("sensing_noise", [0.0, -0.5, 0.1]),
        "row 2, column sensing_noise: must be >= 0 (got -0.5)",
    ),
    "negative sensing_delay": (
        ("sensing_delay", [-0.1, 0.0, 0.1]),
        "row 1, column sensing_delay: must be >= 0 (got -0.1)",
    ),
    "time_constant of zero": (
        ("time_constant", [0.1, 0.1, 0.0]),
        "row 3, column time_constant: must be > 0 (got 0)",
    ),
    "text": (
        ("sensing_noise", [0.0, "loud", 0.1]),
        "row 2, column sensing_noise: must be a finite number (got 'loud')",
    ),
    "infinite": (
        ("sensing_delay", [0.0, float("inf"), 0.1]),
        "row 2, column sensing_delay: must be a finite number (got inf)",
    ),
    "a boolean": (
        ("time_constant", [True, False, True]),
        "row 1, column time_constant: must be a finite number (got true)",
    ),
}


@pytest.mark.parametrize("case", list(SWARM_CELLS))
def test_swarm_table_override_columns_are_checked(case, tmp_path, monkeypatch, capsys):
    (column, cells), message = SWARM_CELLS[case]
    path = _swarm_file(tmp_path, column, cells)
    line = _refused(monkeypatch, capsys, path, tmp_path / "out")
    assert line == f"swarmnav: error: {tmp_path / 'swarm.csv'}: {message}"


def test_own_time_constant_of_a_swarm_table_faster_than_2_dt_names_the_row(
    tmp_path, monkeypatch, capsys
):
    path = _swarm_file(tmp_path, "time_constant", [0.1, 0.01, None])
    line = _refused(monkeypatch, capsys, path, tmp_path / "out")
    swarm = tmp_path / "swarm.csv"
    assert line.startswith(f"swarmnav: error: {swarm}: row 2, column time_constant: must be at")


def test_a_swarm_table_delay_beyond_the_history_names_the_row(tmp_path, monkeypatch, capsys):
    path = _swarm_file(tmp_path, "sensing_delay", [None, None, 5000.0])
    line = _refused(monkeypatch, capsys, path, tmp_path / "out")
    assert line == (
        f"swarmnav: error: {tmp_path / 'swarm.csv'}: row 3, column sensing_delay: at most "
        "100000 steps of dt are allowed (got 500000)"
    )


def test_swarm_table_overrides_reach_the_scenario(tmp_path):
    """Empty cells keep the scenario's value (NaN); the others are the follower's own."""
    path = _swarm_file(tmp_path, "sensing_delay", [0.05, None, 0.2])
    followers, positions, overrides = read_swarm(tmp_path / "swarm.csv")
    assert len(followers) == 3 and positions.shape == (3, 3)
    np.testing.assert_array_equal(overrides["sensing_delay"], [0.05, np.nan, 0.2])
    sc = load_scenario(path)
    np.testing.assert_array_equal(
        sc.imperfections.follower_values("sensing_delay", 0.01, 3), [0.05, 0.01, 0.2]
    )
    assert not sc.imperfections.ideal


def test_an_unknown_swarm_column_is_still_refused(tmp_path):
    path = _swarm_file(tmp_path, "sensing_nosie", [0.0, 0.0, 0.0])
    with pytest.raises(ScenarioError, match="column sensing_nosie: unknown column"):
        load_scenario(path)


def test_generated_swarms_have_no_override_columns(tmp_path, monkeypatch, capsys):
    code, _, err = run_main(
        monkeypatch, capsys, "generate", "--n", "5", "--out", tmp_path / "g.csv"
    )
    assert code == 0, err
    followers, positions, overrides = read_swarm(tmp_path / "g.csv")
    assert len(followers) == 5 and positions is not None and overrides == {}


def _report(out: Path) -> dict[str, Any]:
    report = json.loads((out / "report.json").read_text())
    del report["wall_time_s"], report["scenario"]  # the time taken, and the file's name
    return report


@pytest.mark.parametrize(
    "tables",
    [
        {"sensing": {}, "control": {}, "actuation": {}, "faults": []},
        {
            "sensing": {"noise": 0.0, "delay": 0.0, "dropout": 0.0},
            "control": {"on_lost_target": "stop", "lost_timeout": 1.0},
            "actuation": {"model": "ideal", "time_constant": 0.1},
        },
    ],
    ids=["empty tables", "defaults written out"],
)
def test_default_tables_give_the_papers_run_exactly(tables, tmp_path):
    data, _ = scenario_dict("paper")
    (tmp_path / "paper_tables.toml").write_text(to_toml({**data, **tables}))
    ours = run_cli("run", tmp_path / "paper_tables.toml", "--out", tmp_path / "ours", "--quiet")
    paper = run_cli("run", "paper", "--out", tmp_path / "paper", "--quiet")
    assert (ours.returncode, paper.returncode) == (0, 0), ours.stderr + paper.stderr
    assert _report(tmp_path / "ours") == _report(tmp_path / "paper")
    assert _report(tmp_path / "ours")["guarantees_apply"] is True
    with (
        np.load(tmp_path / "ours" / "trajectory.npz") as ours_data,
        np.load(tmp_path / "paper" / "trajectory.npz") as paper_data,
    ):
        for name in ("positions", "velocities", "accel_peak_ratio", "t_select"):
            np.testing.assert_array_equal(ours_data[name], paper_data[name], err_msg=name)
