"""Reachability of every follower from the leader through "is in the band of" links."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import table_1_row

from swarmnav.method.parameters import Follower
from swarmnav.method.placement import (
    assumption1_problems,
    band_unreachable,
    describe_unreachable,
    generate_placement,
    placement_tree,
)
from swarmnav.scenario.random_swarm import random_followers

ROW_1 = Follower(**table_1_row(1))  # band 4 < r < 7, sensing 9


def _line(*xs: float) -> np.ndarray:
    return np.array([[0.0, 0.0, 0.0]] + [[x, 0.0, 0.0] for x in xs])


def test_issue_placement_holds_assumption_1_but_two_followers_are_unreachable():
    positions = _line(5.0, -8.0, -13.0)
    followers = [ROW_1] * 3
    assert assumption1_problems(positions, followers) == []
    assert band_unreachable(positions, followers) == [2, 3]
    assert "followers 2, 3" in describe_unreachable([2, 3])


def test_a_chain_of_bands_reaches_everyone():
    # leader in 1's band (5 m), 1 in 2's band (5 m), 2 in 3's band (5 m)
    positions = _line(5.0, 10.0, 15.0)
    assert band_unreachable(positions, [ROW_1] * 3) == []


def test_links_are_directed_and_the_band_is_open():
    # Follower 2 is in follower 1's band, but 1 is not in 2's: only j in B_i links j -> i.
    small = Follower(**{**table_1_row(1), "outer_radius": 5.0, "sensing_radius": 5.5})
    positions = _line(5.0, 11.0)  # 1 at 5 m from the leader; 2 at 6 m from 1
    assert band_unreachable(positions, [ROW_1, small]) == [2]
    # at exactly rho'' or rho' the agent is on the sphere, not in the band
    assert band_unreachable(_line(4.0), [ROW_1]) == [1]
    assert band_unreachable(_line(7.0), [ROW_1]) == [1]
    assert band_unreachable(_line(6.999), [ROW_1]) == []


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_generated_placements_are_reachable(seed):
    followers = random_followers(300, seed=seed)
    positions, parents = placement_tree(followers, (3.0, -2.0, 1.0), seed=seed)
    assert band_unreachable(positions, followers) == []
    # each follower sits in its own band around its parent
    d = np.linalg.norm(positions[1:] - positions[parents[1:]], axis=1)
    inner = np.array([f.inner_radius for f in followers])
    outer = np.array([f.outer_radius for f in followers])
    assert np.all((d > inner) & (d < outer))
    planar = generate_placement(followers, seed=seed, planar=True)
    assert band_unreachable(planar, followers) == []
