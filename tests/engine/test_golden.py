"""The paper run pinned: the engine must reproduce ``golden/paper.json`` to about 1e-6.

The pinned figures were computed by ``golden/make_paper_golden.py``, which runs the paper
scenario (Table 1, 200 s at dt = 1 ms) with the compiled engine and with the independent NumPy
reference engine and writes them only when both agree to 1e-9. Regenerate them only on a
deliberate change of the method or of the paper scenario, and say so in the commit.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import swarmnav as sn

GOLDEN = json.loads((Path(__file__).parent / "golden" / "paper.json").read_text())
REL = 1e-6


@pytest.fixture(scope="module")
def report():
    return sn.simulate(sn.load_scenario("paper")).report


def test_selection_order_and_targets(report):
    followers = report["followers"]
    order = sorted(range(1, len(followers) + 1), key=lambda i: followers[i - 1]["t_select"])
    assert order == GOLDEN["selection_order"]
    assert [f["target"] for f in followers] == [g["target"] for g in GOLDEN["followers"]]


@pytest.mark.parametrize("number", range(1, 11))
def test_each_followers_selection_time_maxima_and_minimum(report, number):
    got, pinned = report["followers"][number - 1], GOLDEN["followers"][number - 1]
    for key in ("t_select", "max_distance_ratio", "min_distance", "max_speed_ratio"):
        assert got[key] == pytest.approx(pinned[key], rel=REL), key
    assert got["max_accel_ratio"] == pytest.approx(pinned["max_accel_ratio"], rel=REL)


def test_guarantees_and_their_extremes(report):
    for name, pinned in GOLDEN["guarantees"].items():
        entry = report["guarantees"][name]
        assert entry["held"] is pinned["held"] is True, name
        for key in ("max_ratio", "min_distance"):
            if key in pinned:
                assert entry[key] == pytest.approx(pinned[key], rel=REL), (name, key)
    assert report["connected_always"] and report["all_followers_selected"]


def test_tree_depth_and_closest_pair(report):
    metrics = report["metrics"]
    assert metrics["max_tree_depth"] == GOLDEN["max_tree_depth"]
    assert metrics["min_pair_distance"] == pytest.approx(GOLDEN["min_pair_distance"], rel=REL)
    assert metrics["min_pair_distance_time"] == pytest.approx(GOLDEN["min_pair_distance_time"])
