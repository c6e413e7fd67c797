"""Scenario files: parsing, the strict schema, the method's rules and the built-in paper scenario.

Every bad input must raise :class:`ScenarioError` whose one-line message names the source, the
field (with the follower number) and the rule broken.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import DELETE, TABLE_1, changed, table_1_row

import swarmnav
from swarmnav.method.placement import assumption1_problems, generate_placement
from swarmnav.scenario.scenario import load_scenario, parse_scenario, scenario_from_dict
from swarmnav.util.errors import ScenarioError
from swarmnav.util.toml import dumps as to_toml

SOURCE = "swarm.toml"

# Followers 1-3 of the paper's Table 1: V = 0.6, 0.692..., 0.670..., so U_leader = 0.6 m/s.
FOLLOWER_PARAMETERS = [table_1_row(number) for number in (1, 2, 3)]
FOLLOWERS = [swarmnav.Follower(**p) for p in FOLLOWER_PARAMETERS]
BOUND = 0.6


def rounded_placement(seed: int = 0) -> list[list[float]]:
    """A generated placement rounded to 1 cm (rows 1..3: the followers)."""
    placement = np.round(generate_placement(FOLLOWERS, seed=seed), 2)
    assert assumption1_problems(placement, FOLLOWERS) == []
    return placement[1:].tolist()


def base_scenario(positions: bool = True) -> dict[str, Any]:
    """A small valid 3-follower scenario, as the dict its TOML parses to."""
    followers = [dict(p) for p in FOLLOWER_PARAMETERS]
    if positions:
        for follower, position in zip(followers, rounded_placement(), strict=True):
            follower["position"] = position
    return {
        "simulation": {"dt": 0.01, "duration": 2.0, "seed": 0},
        "leader": {
            "position": [0.0, 0.0, 0.0],
            "speed": 0.5,
            "segments": [
                {"until": 1.0, "direction": [1.0, 0.0, 0.0]},
                {"until": 2.0, "direction": [0.0, 2.0, 0.0]},
            ],
        },
        "followers": followers,
    }


_DELETE = DELETE


def mutated(path: tuple[Any, ...], value: Any, positions: bool = True) -> dict[str, Any]:
    """``base_scenario()`` with the item at ``path`` replaced (or deleted)."""
    return changed(base_scenario(positions), path, value)


# (id, path, value, field named, hint of the rule)
BAD_INPUTS = [
    ("dt zero", ("simulation", "dt"), 0.0, "simulation.dt", "greater than 0"),
    ("dt negative", ("simulation", "dt"), -0.01, "simulation.dt", "greater than 0"),
    ("duration zero", ("simulation", "duration"), 0.0, "simulation.duration", "greater than 0"),
    (
        "duration negative",
        ("simulation", "duration"),
        -5.0,
        "simulation.duration",
        "greater than 0",
    ),
    ("dt nan", ("simulation", "dt"), math.nan, "simulation.dt", "finite"),
    ("duration inf", ("simulation", "duration"), math.inf, "simulation.duration", "finite"),
    ("dt string", ("simulation", "dt"), "0.01", "simulation.dt", "valid number"),
    ("dt bool", ("simulation", "dt"), True, "simulation.dt", "valid number"),
    ("dt missing", ("simulation", "dt"), _DELETE, "simulation.dt", "missing"),
    ("seed float", ("simulation", "seed"), 1.5, "simulation.seed", "integer"),
    ("seed negative", ("simulation", "seed"), -1, "simulation.seed", "greater than or equal"),
    (
        "record_every zero",
        ("simulation", "record_every"),
        0,
        "simulation.record_every",
        "greater than 0",
    ),
    ("simulation missing", ("simulation",), _DELETE, "simulation", "missing"),
    ("unknown top key", ("colour",), "red", "colour", "unknown key"),
    ("unknown simulation key", ("simulation", "dtt"), 0.1, "simulation.dtt", "did you mean 'dt'"),
    ("unknown leader key", ("leader", "sped"), 0.1, "leader.sped", "unknown key"),
    ("unknown follower key", ("followers", 2, "kk"), 0.1, "follower 3: kk", "unknown key"),
    (
        "follower key missing",
        ("followers", 1, "max_accel"),
        _DELETE,
        "follower 2: max_accel",
        "missing",
    ),
    ("follower string", ("followers", 2, "max_speed"), "fast", "follower 3: max_speed", "number"),
    ("follower bool", ("followers", 0, "k"), True, "follower 1: k", "number"),
    ("follower nan", ("followers", 2, "sigma"), math.nan, "follower 3: sigma", "finite"),
    (
        "follower inf",
        ("followers", 0, "sensing_radius"),
        math.inf,
        "follower 1: sensing_radius",
        "finite",
    ),
    ("k above 1", ("followers", 2, "k"), 1.5, "follower 3: k", "|k| <= 1"),
    ("k below -1", ("followers", 0, "k"), -1.01, "follower 1: k", "|k| <= 1"),
    ("sigma above 1", ("followers", 1, "sigma"), 2.0, "follower 2: sigma", "|sigma| <= 1"),
    ("sigma below -1", ("followers", 2, "sigma"), -1.2, "follower 3: sigma", "|sigma| <= 1"),
    (
        "inner >= outer",
        ("followers", 2, "inner_radius"),
        6.0,
        "follower 3: inner_radius",
        "smaller than outer_radius",
    ),
    (
        "outer >= sensing",
        ("followers", 0, "outer_radius"),
        9.0,
        "follower 1: outer_radius",
        "smaller than sensing_radius",
    ),
    (
        "min >= inner",
        ("followers", 1, "min_radius"),
        3.0,
        "follower 2: min_radius",
        "smaller than inner_radius",
    ),
    ("min radius zero", ("followers", 2, "min_radius"), 0.0, "follower 3: min_radius", "> 0"),
    ("max_speed zero", ("followers", 2, "max_speed"), 0.0, "follower 3: max_speed", "> 0"),
    ("max_accel negative", ("followers", 1, "max_accel"), -1.0, "follower 2: max_accel", "> 0"),
    (
        "position 2 numbers",
        ("followers", 2, "position"),
        [1.0, 2.0],
        "follower 3: position",
        "3 items",
    ),
    (
        "position nan",
        ("followers", 1, "position"),
        [0.0, math.nan, 0.0],
        "follower 2: position",
        "finite",
    ),
    (
        "partial positions",
        ("followers", 2, "position"),
        _DELETE,
        "follower 3: position",
        "give every follower a position or none",
    ),
    ("no followers", ("followers",), [], "followers", "at least 1"),
    ("leader missing", ("leader",), _DELETE, "leader", "missing"),
    ("leader too fast", ("leader", "speed"), 0.7, "leader.speed", "exceeds the leader speed bound"),
    ("leader speed zero", ("leader", "speed"), 0.0, "leader.speed", "greater than 0"),
    ("leader speed nan", ("leader", "speed"), math.nan, "leader.speed", "finite"),
    (
        "leader position inf",
        ("leader", "position"),
        [math.inf, 0.0, 0.0],
        "leader.position",
        "finite",
    ),
    (
        "no motion",
        ("leader", "segments"),
        _DELETE,
        "leader",
        "exactly one of 'segments' or 'waypoints'",
    ),
    (
        "two motions",
        ("leader", "waypoints"),
        [[1.0, 0.0, 0.0]],
        "leader",
        "exactly one of 'segments' or 'waypoints'",
    ),
    (
        "until not increasing",
        ("leader", "segments", 1, "until"),
        0.5,
        "leader.segments[2].until",
        "later than the previous",
    ),
    (
        "until repeated",
        ("leader", "segments", 1, "until"),
        1.0,
        "leader.segments[2].until",
        "later than the previous",
    ),
    (
        "until negative",
        ("leader", "segments", 0, "until"),
        -1.0,
        "leader.segments[1].until",
        "greater than 0",
    ),
    (
        "direction 2 numbers",
        ("leader", "segments", 0, "direction"),
        [1.0, 0.0],
        "leader.segments[1].direction",
        "3 items",
    ),
    (
        "segment unknown key",
        ("leader", "segments", 0, "speed"),
        1.0,
        "leader.segments[1].speed",
        "unknown key",
    ),
    (
        "leader inside inner sphere",
        ("followers", 2, "position"),
        [0.5, 0.0, 0.0],
        "followers",
        "Assumption 1",
    ),
    (
        "follower far away",
        ("followers", 2, "position"),
        [50.0, 0.0, 0.0],
        "followers",
        "Assumption 1",
    ),
]


def assert_names(error: ScenarioError, source: str, field: str, rule: str) -> None:
    message = str(error)
    assert "\n" not in message
    assert source in message
    assert field in message
    assert field in error.field
    assert rule.lower() in message.lower()
    assert error.source == source


# --- a valid scenario ----------------------------------------------------------------------


def test_parse_valid_scenario_with_positions() -> None:
    data = base_scenario()
    sc = parse_scenario(to_toml(data), SOURCE)
    assert sc.n == 3
    assert sc.source == SOURCE
    assert sc.dt == 0.01 and sc.duration == 2.0 and sc.seed == 0
    assert sc.record_every == 100  # the default
    assert sc.steps == 200
    assert not sc.placement_generated
    assert sc.positions.shape == (4, 3)
    np.testing.assert_allclose(sc.positions[0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(sc.positions[1:], [f["position"] for f in data["followers"]])
    assert [f.as_dict() for f in sc.followers] == FOLLOWER_PARAMETERS
    assert sc.leader_speed_bound == pytest.approx(BOUND)
    assert sc.leader_speed == pytest.approx(0.5)
    assert not sc.unsafe
    np.testing.assert_allclose(sc.leader.until, [1.0, 2.0])
    # directions are normalised: the speed is the leader's, whatever the direction's length
    np.testing.assert_allclose(sc.leader.velocity, [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0]])
    assert assumption1_problems(sc.positions, sc.followers) == []


def test_scenario_from_dict_matches_parse() -> None:
    data = base_scenario()
    from_text = parse_scenario(to_toml(data), SOURCE)
    from_dict = scenario_from_dict(copy.deepcopy(data), SOURCE)
    np.testing.assert_array_equal(from_text.positions, from_dict.positions)
    assert from_text.followers == from_dict.followers
    np.testing.assert_array_equal(from_text.leader.velocity, from_dict.leader.velocity)


def test_load_scenario_from_file(tmp_path: Path) -> None:
    path = tmp_path / "three.toml"
    path.write_text(to_toml(base_scenario()))
    sc = load_scenario(path)
    assert sc.source == str(path)
    assert sc.n == 3
    assert load_scenario(str(path)).n == 3


def test_integer_numbers_accepted_for_floats() -> None:
    data = mutated(("simulation", "duration"), 2)
    data["followers"][0]["sigma"] = 1
    sc = scenario_from_dict(data, SOURCE)
    assert sc.duration == 2.0
    assert sc.followers[0].sigma == 1.0


def test_optional_settings() -> None:
    data = base_scenario()
    data["simulation"]["record_every"] = 7
    data["name"] = "three"
    data["description"] = "three followers"
    sc = scenario_from_dict(data, SOURCE)
    assert sc.record_every == 7
    assert sc.description == "three followers"


# --- bad input -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("path", "value", "field", "rule"),
    [case[1:] for case in BAD_INPUTS],
    ids=[case[0] for case in BAD_INPUTS],
)
def test_bad_input_names_source_field_and_rule(
    path: tuple[Any, ...], value: Any, field: str, rule: str
) -> None:
    data = mutated(path, value)
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, SOURCE)
    assert_names(caught.value, SOURCE, field, rule)
    # the same through the TOML text
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(to_toml(data), SOURCE)
    assert_names(caught.value, SOURCE, field, rule)


@pytest.mark.parametrize(
    ("text", "field", "rule"),
    [
        ("this is [not toml", "", "not valid TOML"),
        ("[simulation]\ndt = 0.01\ndt = 0.02\n", "", "not valid TOML"),
        ("", "simulation", "missing"),
        ("[simulation]\ndt = 0.01\n", "simulation.duration", "missing"),
    ],
    ids=["garbage", "duplicate key", "empty", "incomplete"],
)
def test_bad_text(text: str, field: str, rule: str) -> None:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(text, SOURCE)
    assert_names(caught.value, SOURCE, field, rule)


def test_errors_are_value_errors_and_swarmnav_errors() -> None:
    with pytest.raises(ValueError):
        scenario_from_dict(mutated(("followers", 0, "k"), 3.0), SOURCE)
    with pytest.raises(swarmnav.SwarmnavError):
        scenario_from_dict(mutated(("followers", 0, "k"), 3.0), SOURCE)


def test_first_bad_follower_is_named() -> None:
    data = base_scenario()
    data["followers"][1]["k"] = 5.0
    data["followers"][2]["k"] = 5.0
    with pytest.raises(ScenarioError, match="follower 2: k"):
        scenario_from_dict(data, SOURCE)


def test_unknown_key_reported_before_other_problems() -> None:
    data = mutated(("simulation", "dt"), -1.0)
    data["simulation"]["durration"] = 3.0
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, SOURCE)
    assert_names(caught.value, SOURCE, "simulation.durration", "did you mean 'duration'")


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nowhere.toml"
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(path) in str(caught.value)
    assert "no such file" in str(caught.value)


def test_unknown_builtin_name_lists_builtins() -> None:
    with pytest.raises(ScenarioError) as caught:
        load_scenario("no-such-scenario")
    message = str(caught.value)
    assert "no-such-scenario" in message and "paper" in message


def test_file_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00[simulation")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(path) in str(caught.value)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("key", ["waypoints", "segments"])
def test_an_empty_leader_path_is_refused(key: str) -> None:
    """``waypoints = []`` or ``segments = []`` would leave the leader standing still."""
    data = mutated(("leader", "segments"), _DELETE)
    data["leader"][key] = []
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, SOURCE)
    assert caught.value.field == f"leader.{key}"
    assert caught.value.rule == "must have at least 1 item (got [])"


# --- the leader ----------------------------------------------------------------------------


def test_default_leader_speed_is_the_bound() -> None:
    sc = scenario_from_dict(mutated(("leader", "speed"), _DELETE), SOURCE)
    assert sc.leader_speed == pytest.approx(sc.leader_speed_bound)
    assert sc.leader_speed_bound == pytest.approx(BOUND)
    assert min(f.gains.V for f in sc.followers) == sc.leader_speed_bound
    np.testing.assert_allclose(np.linalg.norm(sc.leader.velocity, axis=1), BOUND)
    assert not sc.unsafe


def test_leader_at_exactly_the_bound_is_allowed() -> None:
    sc = scenario_from_dict(mutated(("leader", "speed"), BOUND), SOURCE)
    assert not sc.unsafe


@pytest.mark.parametrize("where", ["top", "simulation", "leader"])
def test_allow_unsafe_lets_a_fast_leader_run(where: str) -> None:
    data = mutated(("leader", "speed"), 3 * BOUND)
    {"top": data, "simulation": data["simulation"], "leader": data["leader"]}[where][
        "allow_unsafe"
    ] = True
    sc = scenario_from_dict(data, SOURCE)
    assert sc.unsafe
    assert sc.allow_unsafe
    assert sc.leader_speed == pytest.approx(3 * BOUND)


def test_too_fast_leader_message_mentions_allow_unsafe() -> None:
    with pytest.raises(ScenarioError, match="allow_unsafe"):
        scenario_from_dict(mutated(("leader", "speed"), 0.61), SOURCE)


def test_allow_unsafe_must_be_a_boolean() -> None:
    data = mutated(("allow_unsafe",), "yes")
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, SOURCE)
    assert_names(caught.value, SOURCE, "allow_unsafe", "boolean")


def test_waypoints_visited_in_order_at_the_speed() -> None:
    data = mutated(("leader", "segments"), _DELETE, positions=False)
    start = [1.0, 2.0, 3.0]
    waypoints = [[4.0, 2.0, 3.0], [4.0, 2.0, 3.0], [4.0, 6.0, 3.0], [4.0, 6.0, -1.0]]
    data["leader"].update(position=start, speed=0.5, waypoints=waypoints)
    sc = scenario_from_dict(data, SOURCE)
    leader = sc.leader
    np.testing.assert_allclose(leader.position, start)
    # legs of 3, 0 (a repeated point), 4 and 4 m at 0.5 m/s: 6 s, 8 s, 8 s
    np.testing.assert_allclose(leader.until, [6.0, 14.0, 22.0])
    np.testing.assert_allclose(
        leader.velocity, [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, -0.5]], atol=1e-12
    )
    assert sc.leader_speed == pytest.approx(0.5)
    # integrating the piecewise-constant velocity reaches every distinct waypoint
    durations = np.diff(np.concatenate([[0.0], leader.until]))
    reached = start + np.cumsum(durations[:, None] * leader.velocity, axis=0)
    np.testing.assert_allclose(reached, [waypoints[0], waypoints[2], waypoints[3]], atol=1e-12)
    np.testing.assert_allclose(leader.velocity_at(3.0), [0.5, 0.0, 0.0])
    np.testing.assert_allclose(leader.velocity_at(10.0), [0.0, 0.5, 0.0])
    np.testing.assert_allclose(leader.velocity_at(21.9), [0.0, 0.0, -0.5])
    np.testing.assert_allclose(leader.velocity_at(30.0), [0.0, 0.0, 0.0])
    # the generated placement is built around the leader's start
    np.testing.assert_allclose(sc.positions[0], start)


def test_waypoints_default_speed_is_the_bound() -> None:
    data = mutated(("leader", "segments"), _DELETE)
    del data["leader"]["speed"]
    data["leader"]["waypoints"] = [[3.0, 4.0, 0.0]]
    sc = scenario_from_dict(data, SOURCE)
    np.testing.assert_allclose(sc.leader.until, [5.0 / BOUND])
    np.testing.assert_allclose(sc.leader.velocity, [[0.6 * BOUND, 0.8 * BOUND, 0.0]])


def test_segments_until_must_increase() -> None:
    data = base_scenario()
    data["leader"]["segments"] = [
        {"until": 1.0, "direction": [1.0, 0.0, 0.0]},
        {"until": 3.0, "direction": [0.0, 1.0, 0.0]},
        {"until": 2.0, "direction": [0.0, 0.0, 1.0]},
    ]
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, SOURCE)
    assert_names(caught.value, SOURCE, "leader.segments[3].until", "later than the previous")


def test_zero_direction_holds_the_leader_still() -> None:
    data = base_scenario()
    data["leader"]["segments"] = [
        {"until": 1.0, "direction": [0.0, 0.0, 0.0]},
        {"until": 2.0, "direction": [0.0, 0.0, 3.0]},
    ]
    sc = scenario_from_dict(data, SOURCE)
    np.testing.assert_allclose(sc.leader.velocity, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]])
    np.testing.assert_allclose(sc.leader.velocity_at(0.5), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(sc.leader.velocity_at(1.5), [0.0, 0.0, 0.5])
    np.testing.assert_allclose(sc.leader.velocity_at(2.0), [0.0, 0.0, 0.0])


# --- placement -----------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_placement_generated_when_no_positions(seed: int) -> None:
    data = mutated(("simulation", "seed"), seed, positions=False)
    data["leader"]["position"] = [10.0, -5.0, 2.0]
    sc = scenario_from_dict(data, SOURCE)
    assert sc.placement_generated
    assert sc.positions.shape == (4, 3)
    np.testing.assert_allclose(sc.positions[0], [10.0, -5.0, 2.0])
    assert assumption1_problems(sc.positions, sc.followers) == []
    np.testing.assert_array_equal(
        sc.positions, generate_placement(FOLLOWERS, [10.0, -5.0, 2.0], seed=seed)
    )
    again = scenario_from_dict(copy.deepcopy(data), SOURCE)
    np.testing.assert_array_equal(sc.positions, again.positions)


def test_generated_placement_depends_on_the_seed() -> None:
    first = scenario_from_dict(mutated(("simulation", "seed"), 1, positions=False), SOURCE)
    second = scenario_from_dict(mutated(("simulation", "seed"), 2, positions=False), SOURCE)
    assert not np.allclose(first.positions, second.positions)


def test_bad_placement_accepted_without_the_check() -> None:
    data = mutated(("followers", 2, "position"), [0.5, 0.0, 0.0])
    sc = scenario_from_dict(data, SOURCE, check_placement=False)
    problems = assumption1_problems(sc.positions, sc.followers)
    assert any("follower 3" in p for p in problems)
    with pytest.raises(ScenarioError, match="follower 3"):
        scenario_from_dict(data, SOURCE)


# --- the built-in paper scenario -----------------------------------------------------------


def test_paper_is_a_builtin() -> None:
    assert "paper" in swarmnav.builtin_names()


def test_paper_has_table_1_and_a_valid_placement() -> None:
    sc = load_scenario("paper")
    assert sc.source == "paper"
    assert sc.n == 10
    for name, column in TABLE_1.items():
        assert [getattr(f, name) for f in sc.followers] == pytest.approx(column), name
    assert sc.leader_speed_bound == pytest.approx(0.6, abs=5e-5)  # the paper: 0.6000 m/s
    assert sc.leader_speed == pytest.approx(sc.leader_speed_bound)
    assert not sc.unsafe
    assert sc.dt == 0.001
    assert sc.duration == 200.0
    assert sc.steps == 200_000
    np.testing.assert_allclose(sc.leader.position, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(sc.leader.until, [20.0, 50.0, 120.0, 160.0, 190.0])
    np.testing.assert_allclose(np.linalg.norm(sc.leader.velocity, axis=1), 0.6)
    assert sc.positions.shape == (11, 3)
    assert assumption1_problems(sc.positions, sc.followers) == []
    assert sc.description
