"""The avoidance distance D as a study axis: ``avoidance.distance = 0`` runs without
``[avoidance]``, the envelope runs the axis only when named, and each value's guarantees and
separation are counted over its finished runs."""

from __future__ import annotations

import math

import pandas as pd
import pytest
from helpers import small_scenario

from swarmnav.studies.envelope import AXES, plan_envelope
from swarmnav.studies.envelope_result import guarantee_counts, separation
from swarmnav.studies.rows import separation_row
from swarmnav.studies.sweep import Sweep
from swarmnav.studies.sweep_file import sweep_from_dict
from swarmnav.util.errors import ParameterError, ScenarioError
from swarmnav.util.toml import dumps

PILLAR = {"shape": "sphere", "center": [20.0, 20.0, 20.0], "radius": 1.0}


def sweep_of(base: dict, values: list[float]) -> Sweep:
    spec = sweep_from_dict({"base": "small", "axes": {"avoidance.distance": values}}, "s.toml")
    return Sweep(spec, base, "small.toml")


def test_a_distance_of_zero_is_the_scenario_without_avoidance():
    base = {**small_scenario(), "avoidance": {"distance": 0.2, "horizon": 0.5}}
    sweep = sweep_of(base, [0.0, 0.3])
    off, on = (sweep.scenario(run) for run in sweep.runs())
    assert off.avoidance is None and off.guarantees_apply
    assert (on.avoidance.distance, on.avoidance.horizon) == (0.3, 0.5)  # the base's horizon
    bare = sweep_of(small_scenario(), [0.0, 0.1])
    off, on = (bare.scenario(run) for run in bare.runs())
    assert off.avoidance is None and "avoidance" not in bare.scenario_dict(bare.runs()[0])
    assert (on.avoidance.distance, on.avoidance.horizon) == (0.1, 0.25)  # the default


def test_with_obstacles_no_distance_is_refused_by_the_scenario():
    base = {**small_scenario(), "avoidance": {"distance": 0.2}, "obstacles": [PILLAR]}
    sweep = sweep_of(base, [0.1, 0.0])
    with pytest.raises(ScenarioError, match=r'axes\."avoidance.distance": value 0.0: obstacles'):
        sweep.check_values()


def test_the_envelope_runs_the_axis_only_when_named(tmp_path):
    assert not AXES["avoidance.distance"].default
    assert AXES["avoidance.distance"].values == (0.0, 0.1, 0.2, 0.3, 0.5)
    assert "avoidance.distance" not in plan_envelope("paper", runs=1).names
    named = plan_envelope("paper", runs=1, only=["avoidance.distance"])
    assert named.names == ["avoidance.distance"]
    assert named.values["avoidance.distance"] == [0.0, 0.1, 0.2, 0.3, 0.5]
    assert named.fixed("avoidance.distance") == {"simulation.duration": 200.0}
    given = plan_envelope("paper", runs=1, values={"avoidance.distance": [0.4, 0.0]})
    assert given.values["avoidance.distance"] == [0.0, 0.4]
    assert "sensing.noise" in given.values  # the default axes still run


def test_a_distance_beyond_a_sensing_radius_is_dropped_or_refused(tmp_path):
    path = tmp_path / "small.toml"
    path.write_text(dumps(small_scenario()))
    wide = {"avoidance.distance": [0.3, 6.0]}  # follower 2 senses 6 m
    with pytest.raises(ParameterError, match=r"value 6: avoidance.distance: must be below"):
        plan_envelope(path, runs=1, values=wide)
    base = {**small_scenario(), "avoidance": {"distance": 0.2}, "obstacles": [PILLAR]}
    path.write_text(dumps(base))
    plan = plan_envelope(path, runs=1, only=["avoidance.distance"])
    assert plan.dropped == {"avoidance.distance": [0.0]}
    assert plan.values["avoidance.distance"] == [0.1, 0.2, 0.3, 0.5]


def test_a_flight_may_sweep_the_avoidance_distance():
    """``fly`` filters and monitors separation, so a flown envelope takes the axis."""
    plan = plan_envelope("paper", runs=1, only=["avoidance.distance"], backend="crazyflow")
    assert plan.names == ["avoidance.distance"] and plan.backend == "crazyflow"


def rows(records: list[tuple]) -> pd.DataFrame:
    columns = ["avoidance.distance", "status", "distance_held", "distance_max_ratio"]
    columns += ["speed_held", "speed_max_ratio", "acceleration_held", "acceleration_max_ratio"]
    columns += ["connected_always", "collision_free", "min_pair_distance"]
    columns += ["min_obstacle_distance", "contacts"]
    frame = pd.DataFrame(records, columns=columns)
    for name in ("distance_held", "speed_held", "acceleration_held", "connected_always"):
        frame[name] = frame[name].astype("boolean")
    frame["collision_free"] = frame["collision_free"].astype("boolean")
    frame["contacts"] = frame["contacts"].astype("Int64")
    return frame


def test_each_guarantee_and_the_separation_are_counted_per_value():
    nan = math.nan
    frame = rows(
        [
            (0.0, "done", True, 0.9, True, 0.8, True, 0.3, True, None, 0.02, nan, None),
            (0.0, "done", True, 0.95, True, 0.7, True, 0.2, False, None, 0.05, nan, None),
            (0.3, "done", False, 1.4, True, 1.0, False, 9.0, True, True, 0.30, 0.31, 0),
            (0.3, "done", True, 0.9, True, 0.6, True, 0.3, True, False, 0.29, 0.35, 2),
            (0.3, "failed", None, nan, None, nan, None, nan, None, None, nan, nan, None),
        ]
    )
    counted = guarantee_counts(frame, "avoidance.distance", [0.0, 0.3])
    assert counted["distance"] == {"held": [2, 1], "max_ratio": [0.95, 1.4]}
    assert counted["speed"] == {"held": [2, 2], "max_ratio": [0.8, 1.0]}
    assert counted["acceleration"] == {"held": [2, 1], "max_ratio": [0.3, 9.0]}
    assert counted["connectivity"] == {"held": [1, 2]}
    assert counted["collision_free"] == {"held": [None, 1]}  # no D: not measured
    seen = separation(frame, "avoidance.distance", [0.0, 0.3])
    assert seen == {
        "min_pair_distance": [0.02, 0.29],
        "min_obstacle_distance": [None, 0.31],
        "contacts": [None, 2],
    }


def test_a_row_takes_the_monitors_least_pair_distance_with_avoidance():
    report = {
        "guarantees": {"collision_free": {"held": False}},
        "avoidance": {
            "min_pair_distance": 0.25,
            "agent_contacts": 1,
            "obstacle_contacts": 2,
            "min_obstacle_distance": [
                {"obstacle": 1, "distance": 0.4},
                {"obstacle": 2, "distance": None},  # never seen
                {"obstacle": 3, "distance": 0.35},
            ],
        },
    }
    assert separation_row(report, 0.26) == {
        "collision_free": False,
        "min_pair_distance": 0.25,
        "min_obstacle_distance": 0.35,
        "contacts": 3,
    }
    plain = separation_row({"guarantees": {}, "avoidance": None}, 0.26)
    assert plain["min_pair_distance"] == 0.26 and plain["collision_free"] is None
    assert math.isnan(plain["min_obstacle_distance"]) and plain["contacts"] is None
