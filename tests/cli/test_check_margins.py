"""``swarmnav check``: Theorem 1's margins per follower and ``--margin``'s robust leader speed,
against the theorem's formulas computed here from the parameters alone."""

from __future__ import annotations

import json
import math

import pytest
from helpers import TABLE_1, run_cli


def v_of(row: int) -> float:
    """V of eq. 9 for Table 1's follower ``row`` (0-based), from the parameters."""
    p = {name: values[row] for name, values in TABLE_1.items()}
    h = min(p["sensing_radius"] - p["outer_radius"], p["inner_radius"] - p["min_radius"])
    return min(p["max_speed"], math.sqrt(p["max_accel"] * h / (math.sqrt(5) * (2 + math.sqrt(3)))))


def test_margins_of_the_paper_swarm_at_its_leader_speed():
    done = run_cli("check", "paper", "--json")
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    speed = summary["leader_speed"]
    for k, entry in enumerate(summary["followers"]):
        share = 1 - speed / v_of(k)
        outer = TABLE_1["sensing_radius"][k] - TABLE_1["outer_radius"][k]
        inner = TABLE_1["inner_radius"][k] - TABLE_1["min_radius"][k]
        assert entry["margin_outer"] == pytest.approx(outer * share, abs=1e-12)
        assert entry["margin_inner"] == pytest.approx(inner * share, abs=1e-12)
    # the followers whose V is the bound keep no margin at all
    assert [e["number"] for e in summary["followers"] if e["margin_outer"] == 0] == [1, 4, 7, 10]
    assert "robust_leader_speed" not in summary


@pytest.mark.parametrize("margin", [0.0, 0.3, 1.2])
def test_robust_leader_speed(margin):
    done = run_cli("check", "paper", "--json", "--margin", str(margin))
    assert done.returncode == 0, done.stderr
    expected = min(
        v_of(k)
        * (
            1
            - margin
            / min(
                TABLE_1["sensing_radius"][k] - TABLE_1["outer_radius"][k],
                TABLE_1["inner_radius"][k] - TABLE_1["min_radius"][k],
            )
        )
        for k in range(10)
    )
    assert json.loads(done.stdout)["robust_leader_speed"] == pytest.approx(expected, rel=1e-12)


def test_a_margin_no_speed_leaves_is_refused_in_one_line():
    done = run_cli("check", "paper", "--margin", "1.5")  # the smallest h of Table 1 is 1.5 m
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("swarmnav: error: --margin 1.5:")
    assert "1.5 m" in lines[0]
    assert run_cli("check", "paper", "--margin", "-1").returncode == 2
