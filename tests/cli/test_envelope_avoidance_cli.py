"""``swarmnav envelope --only avoidance.distance`` end to end: the avoidance distance D as an
axis, each value's least pair distance, contacts and guarantees against runs made by hand
with ``swarmnav run``, the table and the figure; and on the obstacle field, where D = 0 is
refused by the scenario (obstacles need a distance), left out and said.

The scenario is the paper's, at dt = 0.01 s and cut to 130 s: without avoidance two followers
come within 0.023 m of each other at the reversal (120 s), so every D bites."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli, run_main

from swarmnav.scenario.scenario import scenario_dict
from swarmnav.util.toml import dumps

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
VALUES = [0.0, 0.1, 0.2, 0.3, 0.5]  # the axis's defaults
RUNS = 2
DURATION = 130.0


def coarse_paper() -> dict:
    data, _ = scenario_dict("paper")
    data["simulation"].update(dt=0.01, record_every=10)
    return data


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("envelope-avoidance")
    scenario = folder / "coarse.toml"
    scenario.write_text(dumps(coarse_paper()))
    out = folder / "env"
    done = run_cli(
        "envelope",
        scenario,
        "--out",
        out,
        "--runs",
        RUNS,
        "--duration",
        DURATION,
        "--only",
        "avoidance.distance",
        "--workers",
        "2",
        cwd=folder,
    )
    assert done.returncode == 0, done.stderr
    result = json.loads((out / "envelope.json").read_text())
    return {"folder": folder, "out": out, "done": done, "result": result}


def axis(made: dict) -> dict:
    return made["result"]["axes"]["avoidance.distance"]


def test_the_axis_runs_its_default_values_alone(made):
    result = made["result"]
    assert list(result["axes"]) == ["avoidance.distance"] and "grid" not in result
    data = axis(made)
    assert data["values"] == VALUES and data["unit"] == "m"
    assert data["runs"] == [RUNS] * len(VALUES) and data["failed"] == [0] * len(VALUES)
    assert result["dropped"] == {}


def test_no_two_agents_come_within_each_distance(made):
    data = axis(made)
    for value, closest, free, contacts in zip(
        VALUES[1:4],
        data["min_pair_distance"][1:4],
        data["guarantees"]["collision_free"]["held"][1:4],
        data["contacts"][1:4],
        strict=True,
    ):
        assert closest >= value * (1 - 1e-9)
        assert closest < value + 1e-3  # the filter held a pair at D: it acted
        assert (free, contacts) == (RUNS, 0)
    assert data["held"][:4] == [RUNS] * 4


def test_without_avoidance_the_closest_pair_is_that_of_the_paper_law(made):
    data = axis(made)
    assert data["min_pair_distance"][0] < 0.03  # 0.023 m at 120.2 s
    assert data["guarantees"]["collision_free"]["held"][0] is None  # no D, no such guarantee
    assert data["contacts"][0] is None and data["min_obstacle_distance"] == [None] * 5


def test_at_half_a_metre_the_filter_holds_a_follower_out_of_its_band(made):
    data = axis(made)
    assert data["held"][4] == 0
    assert data["guarantees"]["distance"]["max_ratio"][4] > 1.0
    assert data["guarantees"]["distance"]["held"][4] == 0
    ideal = data["guarantees"]["distance"]["max_ratio"][0]
    assert data["guarantees"]["distance"]["max_ratio"][1:4] == [ideal] * 3  # r/rho unchanged


def hand_run(folder: Path, monkeypatch, capsys, distance: float, seed: int) -> dict:
    data = coarse_paper()
    data["simulation"].update(seed=seed, duration=DURATION)
    if distance > 0.0:
        data["avoidance"] = {"distance": distance}
    path = folder / f"hand-{distance:g}-{seed}.toml"
    path.write_text(dumps(data))
    code, _, err = run_main(monkeypatch, capsys, "run", path, "--out", path.with_suffix(""), "-q")
    assert code in (0, 1), err
    report = json.loads((path.with_suffix("") / "report.json").read_text())
    return {"code": code, "report": report, "folder": path.with_suffix("")}


def test_each_value_is_the_run_made_by_hand(made, tmp_path, monkeypatch, capsys):
    """D = 0 is the scenario without [avoidance]; D = 0.3 the scenario with it."""
    import swarmnav as sn

    data, seed = axis(made), made["result"]["seeds"][0]
    plain = hand_run(tmp_path, monkeypatch, capsys, 0.0, seed)
    assert "collision_free" not in plain["report"]["guarantees"]
    assert plain["report"]["avoidance"] is None
    closest = float(np.nanmin(sn.load_run(plain["folder"]).min_pair_distance))
    assert data["min_pair_distance"][0] == closest
    avoided = hand_run(tmp_path, monkeypatch, capsys, 0.3, seed)
    assert data["min_pair_distance"][3] == avoided["report"]["avoidance"]["min_pair_distance"]
    assert data["held"][3] == RUNS and avoided["code"] == 0
    broken = hand_run(tmp_path, monkeypatch, capsys, 0.5, seed)
    assert broken["code"] == 1 and data["held"][4] == 0


def test_the_table_and_the_figure(made):
    out = made["done"].stdout
    assert "avoidance.distance [m]" in out and "avoidance.distance D (m)" in out
    separation = out[out.index("avoidance.distance D (m)") :]
    lines = [line.split() for line in separation.splitlines()]
    row = next(words for words in lines if words[:1] == ["0.3"])
    assert row[1] == f"{RUNS}/{RUNS}"  # runs without a contact
    assert float(row[2]) == pytest.approx(axis(made)["min_pair_distance"][3], abs=1e-4)
    assert "obstacle" not in separation  # no obstacles: no such column
    assert (made["out"] / "avoidance_distance.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_axis_is_not_run_unless_named(tmp_path, monkeypatch, capsys):
    from swarmnav.studies.envelope import plan_envelope

    assert "avoidance.distance" not in plan_envelope("paper", runs=1).values
    given = plan_envelope("paper", runs=1, values={"avoidance.distance": [0.0, 0.2]})
    assert given.values["avoidance.distance"] == [0.0, 0.2]


def test_on_the_obstacle_field_no_distance_is_refused_and_said(tmp_path, monkeypatch, capsys):
    out = tmp_path / "env"
    args = ["envelope", EXAMPLES / "obstacle_field.toml", "--out", out, "--runs", "1"]
    args += ["--only", "avoidance.distance", "--axis", "avoidance.distance=0.2,0.3"]
    code, stdout, err = run_main(monkeypatch, capsys, *args, "--workers", "1")
    assert code == 0, err
    data = json.loads((out / "envelope.json").read_text())["axes"]["avoidance.distance"]
    for value, closest, near in zip(
        [0.2, 0.3], data["min_pair_distance"], data["min_obstacle_distance"], strict=True
    ):
        assert closest >= value * (1 - 1e-9) and near >= value * (1 - 1e-9)
    assert data["guarantees"]["collision_free"]["held"] == [1, 1]
    header = next(line.split() for line in stdout.splitlines() if line.startswith("D "))
    assert header[:4] == ["D", "free", "pair", "obstacle"]  # the least obstacle distance
    code, _, err = run_main(
        monkeypatch, capsys, *args[:-1], "avoidance.distance=0,0.3", "--force", "--workers", "1"
    )
    assert code == 2
    assert "--axis avoidance.distance: value 0: obstacles: need an [avoidance] table" in err
    default_out = tmp_path / "default"
    args = ["envelope", EXAMPLES / "obstacle_field.toml", "--out", default_out, "--runs", "1"]
    code, stdout, err = run_main(
        monkeypatch, capsys, *args, "--only", "avoidance.distance", "--workers", "1"
    )
    assert code == 0, err
    assert "avoidance.distance: left out 0 (the scenario refuses them)." in stdout
    result = json.loads((default_out / "envelope.json").read_text())
    assert result["dropped"] == {"avoidance.distance": [0.0]}
    assert result["axes"]["avoidance.distance"]["values"] == [0.1, 0.2, 0.3, 0.5]
