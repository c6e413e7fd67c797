"""``[avoidance]`` and ``[[obstacles]]`` through the command line: every broken rule is exit 2
with one line naming the file, the field and the rule, and nothing written."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from helpers import changed, run_main, small_scenario

from swarmnav.scenario.scenario import scenario_from_dict
from swarmnav.util.toml import dumps as to_toml

pytestmark = pytest.mark.filterwarnings("error")

PLANE = {"shape": "plane", "point": [0.0, 0.0, -5.0], "normal": [0.0, 0.0, 1.0]}


def _with(avoidance: Any = None, obstacles: Any = None) -> dict[str, Any]:
    data = small_scenario()
    if avoidance is not None:
        data = changed(data, ("avoidance",), avoidance)
    if obstacles is not None:
        data = changed(data, ("obstacles",), obstacles)
    return data


BAD = {
    "distance of zero": (
        _with({"distance": 0.0}),
        "avoidance.distance: input should be greater than 0 (got 0.0)",
    ),
    "no distance": (_with({"horizon": 1.0}), "avoidance.distance: required key is missing"),
    "distance as text": (
        _with({"distance": "0.3"}),
        "avoidance.distance: input should be a valid number (got '0.3')",
    ),
    "distance beyond a sensing radius": (
        _with({"distance": 6.0}),
        "avoidance.distance: must be below every follower's sensing_radius (follower 2: 6 m <= "
        "6 m)",
    ),
    "negative horizon": (
        _with({"distance": 0.3, "horizon": -1.0}),
        "avoidance.horizon: input should be greater than 0 (got -1.0)",
    ),
    "horizon below the control period": (
        _with({"distance": 0.3, "horizon": 0.001}),
        "avoidance.horizon: must be at least the control period 0.01 s (got 0.001 s)",
    ),
    "misspelt key": (
        _with({"distance": 0.3, "horizn": 1.0}),
        "avoidance.horizn: unknown key (did you mean 'horizon'?)",
    ),
    "obstacles without avoidance": (
        _with(None, [PLANE]),
        "obstacles: need an [avoidance] table with a distance to be avoided",
    ),
    "unknown shape": (
        _with({"distance": 0.3}, [{"shape": "cone", "point": [0.0, 0.0, 0.0]}]),
        "obstacles[1].shape: input should be 'plane', 'sphere', 'box' or 'cylinder' (got 'cone')",
    ),
    "a sphere without a radius": (
        _with({"distance": 0.3}, [{"shape": "sphere", "center": [0.0, 0.0, 0.0]}]),
        "obstacles[1]: a sphere needs 'center' and 'radius' (missing 'radius')",
    ),
    "a plane with a radius": (
        _with({"distance": 0.3}, [{**PLANE, "radius": 1.0}]),
        "obstacles[1]: a plane takes 'point' and 'normal', not 'radius'",
    ),
    "a zero normal": (
        _with({"distance": 0.3}, [{**PLANE, "normal": [0.0, 0.0, 0.0]}]),
        "obstacles[1].normal: must not be zero",
    ),
    "a zero axis": (
        _with(
            {"distance": 0.3},
            [
                PLANE,
                {
                    "shape": "cylinder",
                    "base": [9.0, 9.0, 9.0],
                    "axis": [0.0, 0.0, 0.0],
                    "radius": 1.0,
                    "height": 2.0,
                },
            ],
        ),
        "obstacles[2].axis: must not be zero",
    ),
    "an empty box": (
        _with({"distance": 0.3}, [{"shape": "box", "min": [0, 0, 0], "max": [1, 0, 1]}]),
        "obstacles[1]: min must be below max in every coordinate (y: 0 >= 0)",
    ),
    "a negative radius": (
        _with({"distance": 0.3}, [{"shape": "sphere", "center": [9, 9, 9], "radius": -1.0}]),
        "obstacles[1].radius: input should be greater than 0 (got -1.0)",
    ),
    "a point of two coordinates": (
        _with({"distance": 0.3}, [{**PLANE, "point": [0.0, 0.0]}]),
        "obstacles[1].point: must have at least 3 items (got [0.0, 0.0])",
    ),
    "obstacles not a list": (
        _with({"distance": 0.3}, PLANE),
        "obstacles: must be a list (got {",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_every_broken_rule_is_exit_2_in_one_line(case, tmp_path: Path, monkeypatch, capsys):
    data, message = BAD[case]
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(data))
    out = tmp_path / "out"
    code, stdout, stderr = run_main(monkeypatch, capsys, "run", path, "--out", out, "--quiet")
    assert code == 2, stderr
    assert stdout == "" and len(stderr.splitlines()) == 1 and not out.exists()
    assert stderr.strip().startswith(f"swarmnav: error: {path}: {message}")


def test_without_avoidance_nothing_is_set():
    assert scenario_from_dict(small_scenario()).avoidance is None


def test_every_shape_is_read_with_its_default_horizon():
    shapes = [
        PLANE,
        {"shape": "sphere", "center": [9.0, 9.0, 9.0], "radius": 1.0},
        {"shape": "box", "min": [10.0, 10.0, 10.0], "max": [11.0, 12.0, 13.0]},
        {"shape": "cylinder", "base": [-9.0, 0.0, 0.0], "axis": [0.0, 0.0, 2.0],
         "radius": 1.0, "height": 2.0},
    ]  # fmt: skip
    spec = scenario_from_dict(_with({"distance": 0.3}, shapes)).avoidance
    assert spec.distance == 0.3 and spec.horizon == 0.25
    assert [o.shape for o in spec.obstacles] == ["plane", "sphere", "box", "cylinder"]
    assert spec.rows()[3, 4:7].tolist() == [0.0, 0.0, 1.0]  # the axis made a unit vector
