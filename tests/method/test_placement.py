"""Reachability of every follower from the leader through "is in the band of" links."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import table_1_row

from swarmnav.method.parameters import Follower
from swarmnav.method.placement import (
    _fits,
    _insert,
    assumption1_problems,
    band_unreachable,
    describe_unreachable,
    generate_placement,
    placement_tree,
)
from swarmnav.scenario.random_swarm import random_followers
from swarmnav.util.errors import ParameterError

ROW_1 = Follower(**table_1_row(1))  # band 4 < r < 7, sensing 9


def _line(*xs: float) -> np.ndarray:
    return np.array([[0.0, 0.0, 0.0]] + [[x, 0.0, 0.0] for x in xs])


def test_issue_placement_holds_assumption_1_but_two_followers_are_unreachable():
    positions = _line(5.0, -8.0, -13.0)
    followers = [ROW_1] * 3
    assert assumption1_problems(positions, followers) == []
    assert band_unreachable(positions, followers) == [2, 3]
    assert "followers 2, 3" in describe_unreachable([2, 3])


FAR = np.array([(-1000.0 - 20.0 * i, 20.0 * j, -1000.0) for i in range(25) for j in range(40)])
"""1000 followers far from everything: a hash grid of 2048 buckets, so that cells two apart
almost never share a bucket."""


def test_the_nearest_agent_beyond_the_largest_outer_radius_is_named():
    # Cells of rho' = 7 m: follower 1 at x = 70.1 (cell 10) has nobody within 7 m; follower 2
    # is 13.8 m away in the next cell, follower 3 only 10.6 m away two cells over (x = 59.5,
    # cell 8): the nearest, though outside the grid's neighbourhood
    near = [(70.1, 3.5, 3.5), (83.9, 3.5, 3.5), (59.5, 3.5, 3.5)]
    positions = np.vstack([np.zeros(3), near, FAR])
    problems = assumption1_problems(positions, [ROW_1] * (len(positions) - 1))
    assert "follower 1: no agent in its band 4 m < r < 7 m (nearest is follower 3 at 10.6 m)" in (
        problems
    )


def test_a_placed_agent_just_within_the_exclusion_across_a_cell_face_is_seen():
    # cells of 1 m (the largest exclusion radius); follower 1 at x = 1 lies on the face of
    # the cell next to the candidate's, 0.9999999 m from the candidate at x = 1e-7 (within
    # its 1 m); a candidate at x = -1e-7 is 1.0000001 m away and fits
    pos = np.array([[5.0, 5.0, 5.0], [1.0, 0.5, 0.5], [1e-7, 0.5, 0.5]])
    heads, after = np.full(16, -1, dtype=np.int64), np.full(3, -1, dtype=np.int64)
    _insert(pos, 0, 1.0, 15, heads, after)
    _insert(pos, 1, 1.0, 15, heads, after)
    exclusion = np.array([0.0, 1.0, 1.0])
    assert not _fits(pos, 2, exclusion, 1.0, 15, heads, after)
    pos[2, 0] = -1e-7
    assert _fits(pos, 2, exclusion, 1.0, 15, heads, after)


@pytest.mark.xfail(
    strict=True,
    reason="assumption1_problems without followers fails on NumPy's max of an empty array "
    "(a raw ValueError) instead of a ParameterError, as leader_speed_bound gives",
)
def test_a_placement_without_followers_is_refused_by_a_rule():
    with pytest.raises(ParameterError, match="at least one follower"):
        assumption1_problems(np.zeros((1, 3)), [])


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


@pytest.mark.parametrize("placed, candidate", [(3.0, 1.0), (1.0, 3.0)])
def test_a_candidate_exactly_on_a_widened_inner_sphere_does_not_fit(placed, candidate):
    # follower 1 (widened inner radius `placed`) at x = 0.5, the candidate (`candidate`) 3 m
    # from it at x = 3.5, in the next cell of 3 m (the largest radius): on the larger of the
    # two spheres, which is closed; the next float beyond it fits
    pos = np.array([[5.0, 5.0, 5.0], [0.5, 0.5, 0.5], [3.5, 0.5, 0.5]])
    heads, after = np.full(16, -1, dtype=np.int64), np.full(3, -1, dtype=np.int64)
    _insert(pos, 0, 1.0 / 3.0, 15, heads, after)
    _insert(pos, 1, 1.0 / 3.0, 15, heads, after)
    exclusion = np.array([0.0, placed, candidate])
    assert not _fits(pos, 2, exclusion, 1.0 / 3.0, 15, heads, after)
    pos[2, 0] = math.nextafter(3.5, 4.0)
    assert _fits(pos, 2, exclusion, 1.0 / 3.0, 15, heads, after)


def test_the_placement_tree_draws_the_default_placement():
    # 100 followers of one kind crowd the agents placed first, which run out of their tries:
    # with one try fewer or more the same seed gives another placement
    followers = [ROW_1] * 100
    default = generate_placement(followers)
    np.testing.assert_array_equal(placement_tree(followers)[0], default)
    for tries in (29, 31):
        assert not np.array_equal(generate_placement(followers, tries=tries), default)
