"""Scenarios outside the guarantees (Theorem 4, reachability) are refused unless allow_unsafe;
the ``[method] gains`` option."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import changed, table_1_row

from swarmnav.method.parameters import Follower
from swarmnav.method.theorems import THRESHOLD_X
from swarmnav.scenario.scenario import load_scenario, scenario_dict, scenario_from_dict
from swarmnav.util.errors import ScenarioError

EXAMPLES = Path(__file__).parents[2] / "examples"
THEOREM4 = EXAMPLES / "theorem4_counterexample.toml"
UNREACHABLE = EXAMPLES / "unreachable_followers.toml"


def _without_unsafe(path: Path) -> dict:
    data, _ = scenario_dict(path)
    return changed(data, ("allow_unsafe",), False)


def test_theorem4_counterexample_refused_naming_the_follower():
    with pytest.raises(ScenarioError, match=r"follower 1: Theorem 4 .* 4\.763") as error:
        scenario_from_dict(_without_unsafe(THEOREM4), "t4.toml")
    assert error.value.field == "followers"
    assert "allow_unsafe" in str(error.value)


def test_unreachable_followers_refused_naming_them():
    with pytest.raises(ScenarioError, match="followers 2, 3: cannot be reached"):
        scenario_from_dict(_without_unsafe(UNREACHABLE), "un.toml")


@pytest.mark.parametrize("path", [THEOREM4, UNREACHABLE])
def test_allow_unsafe_runs_without_the_guarantees(path):
    sc = load_scenario(path)
    assert sc.allow_unsafe
    assert sc.unsafe
    assert sc.unsafe_reasons


def test_corrected_gains_make_the_counterexample_safe():
    data = changed(_without_unsafe(THEOREM4), ("method", "gains"), "corrected")
    sc = scenario_from_dict(data, "t4c.toml")
    assert not sc.unsafe
    assert sc.theorem4_sup[0] == pytest.approx(1.0)
    assert sc.leader_speed_bound == pytest.approx(0.458186, abs=1e-6)


def test_gains_default_to_the_papers_bit_for_bit():
    sc = load_scenario("paper")
    assert sc.gains == "paper"
    data, _ = scenario_dict("paper")
    corrected = scenario_from_dict(changed(data, ("method",), {"gains": "corrected"}), "p")
    np.testing.assert_array_equal(sc.table, corrected.table)  # Table 1 is below the threshold


def test_unknown_gains_is_bad_input():
    data = changed(_without_unsafe(THEOREM4), ("method", "gains"), "better")
    with pytest.raises(ScenarioError, match=r"method\.gains"):
        scenario_from_dict(data, "t4.toml")


def _one_follower(x: float) -> dict:
    """A one-follower scenario whose follower has V limited by A, h = rho'' - rho''' and
    x = (rho'' - rho''')/rho''' as given."""
    data, _ = scenario_dict(UNREACHABLE)
    inner = 4.0
    follower = {
        **table_1_row(1),
        "sensing_radius": 20.0,
        "outer_radius": 10.0,
        "inner_radius": inner,
        "min_radius": inner / (1 + x),
        "max_speed": 100.0,
        "max_accel": 1.0,
        "position": [6.0, 0.0, 0.0],
    }
    return changed(changed(data, ("followers",), [follower]), ("allow_unsafe",), False)


@pytest.mark.parametrize("factor", [0.99, 1.01])
def test_threshold_either_side(factor):
    data = _one_follower(THRESHOLD_X * factor)
    assert Follower(**{k: v for k, v in data["followers"][0].items() if k != "position"})
    if factor < 1:
        assert not scenario_from_dict(data, "x.toml").unsafe
    else:
        with pytest.raises(ScenarioError, match="follower 1: Theorem 4"):
            scenario_from_dict(data, "x.toml")
