"""Theorem 1's margins: hand values, the robust leader speed, and runs that keep them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import table_1_row

import swarmnav as sn
from swarmnav.method.margins import margins, robust_leader_speed

FOLLOWER_1 = sn.Follower(**table_1_row(1))  # rho 9, rho' 7, rho'' 4, rho''' 2, V = U = 0.6


def test_margins_of_follower_1_by_hand():
    # h = 2 on both sides; at U_L = 0.3 = V / 2 half of each band's width is left
    found = margins([FOLLOWER_1], 0.3)
    assert found["margin_outer"][0] == pytest.approx(2.0 * 0.5)
    assert found["margin_inner"][0] == pytest.approx(2.0 * 0.5)
    at_bound = margins([FOLLOWER_1], 0.6)
    assert at_bound["margin_outer"][0] == 0.0 and at_bound["margin_inner"][0] == 0.0


def test_margins_differ_on_the_two_sides():
    follower = sn.Follower(**table_1_row(2))  # rho - rho' = 2, rho'' - rho''' = 2, V = 0.6928
    v = follower.gains.V
    found = margins([follower], 0.5)
    assert found["margin_outer"][0] == pytest.approx((6.0 - 4.0) * (1 - 0.5 / v))
    assert found["margin_inner"][0] == pytest.approx((3.0 - 1.0) * (1 - 0.5 / v))


def test_robust_leader_speed_by_hand_and_its_edges():
    followers = [sn.Follower(**table_1_row(i)) for i in range(1, 11)]
    expected = min(f.gains.V * (1 - 0.25 / f.gains.h) for f in followers)
    assert robust_leader_speed(followers, 0.25) == pytest.approx(expected)
    assert robust_leader_speed(followers, 0.0) == pytest.approx(sn.leader_speed_bound(followers))
    smallest_h = min(f.gains.h for f in followers)
    assert robust_leader_speed(followers, smallest_h) is None
    assert robust_leader_speed(followers, smallest_h * (1 - 1e-6)) > 0.0
    with pytest.raises(ValueError):
        robust_leader_speed(followers, math.nan)


def test_at_the_robust_speed_every_follower_keeps_the_margin():
    paper = sn.load_scenario("paper").with_changes(duration=60.0)
    margin = 0.3
    speed = robust_leader_speed(paper.followers, margin)
    leader = sn.from_segments(
        paper.positions[0], speed, [(20.0, [1, 0, 0]), (40.0, [0, 0, 1]), (60.0, [-1, 0.5, 0])]
    )
    result = sn.simulate(paper.with_changes(leader=leader))
    rho = np.array([f.sensing_radius for f in paper.followers])
    low = np.array([f.min_radius for f in paper.followers])
    selected = result.targets[1:] >= 0
    assert selected.all()
    max_r = result.max_distance_ratio[1:] * rho
    # explicit Euler at dt = 1 ms adds at most U dt to the continuous-time bound
    assert np.all(max_r <= rho - margin + speed * paper.dt)
    assert np.all(result.min_distance[1:] >= low + margin - speed * paper.dt)


def test_a_follower_trailing_the_leader_settles_at_its_margin():
    # Theorem 1's bound is reached in steady state: trailing a leader that goes straight at
    # U_L, u_r = a (r - rho') = U_L, so r -> rho' + U_L / a = rho - margin_outer.
    follower = sn.Follower(**{**table_1_row(1), "sigma": 0.0})
    speed = robust_leader_speed([follower], 0.5)  # V (1 - 0.5 / h) = 0.6 * 0.75
    assert speed == pytest.approx(0.45)
    text = f"""
[simulation]
dt = 0.001
duration = 60.0
[leader]
position = [0.0, 0.0, 0.0]
speed = {speed!r}
segments = [{{ until = 60.0, direction = [1.0, 0.0, 0.0] }}]
[[followers]]
{chr(10).join(f"{k} = {v!r}" for k, v in follower.as_dict().items())}
position = [-5.5, 0.0, 0.0]
"""
    result = sn.simulate(sn.parse_scenario(text))
    kept = follower.sensing_radius - result.max_distance_ratio[1] * follower.sensing_radius
    assert kept == pytest.approx(margins([follower], speed)["margin_outer"][0], abs=1e-3)
    assert kept >= 0.5 - speed * 0.001
