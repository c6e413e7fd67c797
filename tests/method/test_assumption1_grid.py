"""Assumption 1's check on a hash grid against every pair spelled out."""

from __future__ import annotations

import math

import numpy as np
import pytest

import swarmnav as sn
from swarmnav.method import placement


def brute_band_problems(positions, followers):
    """The per-follower problems and the leader-in-a-band flag, from every pair."""
    problems, leader_in_a_band = [], False
    for i in range(1, len(positions)):
        inner, outer = followers[i - 1].inner_radius, followers[i - 1].outer_radius
        gaps = [(math.dist(positions[i], positions[j]), j) for j in range(len(positions))]
        gaps = sorted((d, j) for d, j in gaps if j != i)
        nearest_d, nearest = gaps[0]
        if nearest_d <= inner:
            problems.append(
                f"follower {i}: {placement.agent_name(nearest)} is within its inner_radius"
            )
        band = [j for d, j in gaps if inner < d < outer]
        if not band:
            problems.append(f"follower {i}: no agent in its band {inner:g} m < r < {outer:g} m")
        leader_in_a_band |= 0 in band
    return problems, leader_in_a_band


@pytest.mark.parametrize("seed", range(6))
def test_grid_check_matches_every_pair(seed):
    rng = np.random.default_rng(seed)
    followers = sn.random_followers(30, seed=seed)
    positions = rng.uniform(-12, 12, size=(31, 3))
    positions[0] = 0.0
    if seed % 2:  # one follower far from everybody: its nearest agent is beyond every radius
        positions[5] = [500.0, 0.0, 0.0]
    found = placement.assumption1_problems(positions, followers)
    expected, leader_in_a_band = brute_band_problems(positions, followers)
    per_follower = [p.split(" (")[0] for p in found if p.split()[1].endswith(":")]
    assert per_follower == expected
    assert (
        "no follower has the leader in its band (inner_radius < r < outer_radius)" in found
    ) == (not leader_in_a_band)
    if seed % 2:
        assert "follower 5: no agent in its band" in " ".join(found)
        far = min(math.dist(positions[5], positions[j]) for j in range(31) if j != 5)
        assert f"at {far:.4g} m)" in " ".join(found)


def test_generated_placements_pass_the_grid_check():
    followers = sn.random_followers(400, seed=2)
    positions = sn.generate_placement(followers, seed=2)
    assert placement.assumption1_problems(positions, followers) == []
    nudged = positions.copy()
    nudged[7] = nudged[3] + [followers[2].inner_radius * 0.5, 0.0, 0.0]  # inside 3's inner sphere
    problems = placement.assumption1_problems(nudged, followers)
    assert any(p.startswith("follower 3: ") and "within its inner_radius" in p for p in problems)
