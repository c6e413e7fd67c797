"""Assumption 1 (docs/method.md): each follower has an agent in its own band
rho''_i < r < rho'_i and none within rho''_i, some follower has the leader in its band, and the
initial sensing graph is leader semi-connected; checked with neighbours just inside and just
outside each sphere, and with followers of different radii."""

from __future__ import annotations

import numpy as np
import pytest

import swarmnav as sn
from swarmnav.method.placement import (
    assumption1_problems,
    check_placement,
    describe_unreachable,
    generate_placement,
    placement_tree,
)

EPS = 1e-6


def follower(rho: float, outer: float, inner: float, low: float) -> sn.Follower:
    return sn.Follower(rho, outer, inner, low, 0.6, 2.0, 0.5, 1.0)


WIDE = follower(9.0, 7.0, 4.0, 2.0)
NARROW = follower(4.0, 3.0, 2.0, 1.0)


def problems(followers, positions) -> list[str]:
    return assumption1_problems(np.array(positions, dtype=float), followers)


def starts(found: list[str], *prefixes: str) -> None:
    assert len(found) == len(prefixes), found
    for text, prefix in zip(found, prefixes, strict=True):
        assert text.startswith(prefix), (text, prefix)


@pytest.mark.parametrize("d", [4.0 + EPS, 5.5, 7.0 - EPS])
def test_leader_just_inside_the_band_is_valid(d):
    assert problems([WIDE], [(0, 0, 0), (d, 0, 0)]) == []


@pytest.mark.parametrize("d", [4.0 - EPS, 4.0])
def test_leader_on_or_just_inside_the_inner_sphere(d):
    starts(
        problems([WIDE], [(0, 0, 0), (0, d, 0)]),
        "follower 1: the leader is within its inner_radius",
        "follower 1: no agent in its band",
        "no follower has the leader in its band",
    )


@pytest.mark.parametrize("d", [7.0, 7.0 + EPS, 9.0])
def test_leader_on_or_just_outside_the_outer_sphere(d):
    starts(
        problems([WIDE], [(0, 0, 0), (0, 0, d)]),
        "follower 1: no agent in its band",
        "no follower has the leader in its band",
    )


@pytest.mark.parametrize("d", [9.0 + EPS, 12.0])
def test_leader_out_of_sensing_range_is_unreachable(d):
    starts(
        problems([WIDE], [(0, 0, 0), (d, 0, 0)]),
        "follower 1: no agent in its band",
        "no follower has the leader in its band",
        "follower 1: not reachable from the leader",
    )


def test_check_placement_raises_only_for_a_broken_placement():
    check_placement(np.array([(0, 0, 0), (5.5, 0, 0)], dtype=float), [WIDE])
    with pytest.raises(sn.PlacementError, match="follower 1: no agent in its band"):
        check_placement(np.array([(0, 0, 0), (7.5, 0, 0)], dtype=float), [WIDE])


def test_beyond_one_followers_band_but_inside_anothers_radii():
    # Follower 2 (rho' = 8) makes the neighbour search reach 8 m; follower 1 (rho' = 7) has
    # the leader at 7.5 m: sensed (rho = 9) but outside its band.
    big = follower(10.0, 8.0, 5.0, 2.0)
    starts(
        problems([WIDE, big], [(0, 0, 0), (7.5, 0, 0), (-6.0, 0, 0)]),
        "follower 1: no agent in its band 4 m < r < 7 m (nearest is the leader at 7.5 m)",
    )
    assert problems([WIDE, big], [(0, 0, 0), (7.0 - EPS, 0, 0), (-6.0, 0, 0)]) == []


def test_no_follower_has_the_leader_in_its_band():
    # Followers 1 and 2 are in each other's band (5.5 m); the leader, at 8 m and 9.7 m, is in
    # neither band, though follower 1 senses it.
    found = problems([WIDE, WIDE], [(0, 0, 0), (8.0, 0, 0), (8.0, 5.5, 0)])
    assert found == ["no follower has the leader in its band (inner_radius < r < outer_radius)"]
    assert problems([WIDE, WIDE], [(0, 0, 0), (7.0 - EPS, 0, 0), (7.0 - EPS, 5.5, 0)]) == []


@pytest.mark.parametrize("gap", [4.0 - EPS, 4.0, 4.0 + EPS])
def test_mixed_radii_each_follower_judged_by_its_own_inner_sphere(gap):
    # The narrow follower 2 has the leader in its band (2.5 m); the wide follower 1, `gap`
    # beyond it, has the leader in its band too (6.5 m) and follower 2 within its own
    # rho''_1 = 4 when gap <= 4, though follower 2's spheres are far smaller.
    found = problems([WIDE, NARROW], [(0, 0, 0), (0, 2.5 + gap, 0), (0, 2.5, 0)])
    if gap <= 4.0:
        starts(found, "follower 1: follower 2 is within its inner_radius")
    else:
        assert found == []


@pytest.mark.parametrize("gap", [2.0 - EPS, 2.0, 2.0 + EPS])
def test_narrow_follower_with_a_neighbour_at_its_inner_sphere(gap):
    # Follower 2 (rho'' = 2) has follower 1 at `gap` and the leader in its band, at
    # 4.5 - gap; follower 1 has follower 2 within its rho''_1 = 4 throughout.
    found = problems([WIDE, NARROW], [(0, 0, 0), (4.5, 0, 0), (4.5 - gap, 0, 0)])
    mine = [p for p in found if p.startswith("follower 2")]
    if gap <= 2.0:
        starts(mine, "follower 2: follower 1 is within its inner_radius")
    else:
        assert mine == [], found
    starts(found[:1], "follower 1: follower 2 is within its inner_radius")


def test_generated_placements_keep_assumption_1_with_mixed_radii():
    followers = [WIDE, NARROW, follower(6.0, 5.0, 3.0, 1.5)] * 4
    inner = np.array([f.inner_radius for f in followers])
    outer = np.array([f.outer_radius for f in followers])
    margin = 0.05 * (outer - inner)
    for seed in range(3):
        positions, parents = placement_tree(followers, seed=seed)
        assert problems(followers, positions) == []
        # each follower sits in the middle 90 % of its own band around its parent
        d = np.linalg.norm(positions[1:] - positions[parents[1:]], axis=1)
        assert np.all(d >= inner + margin - 1e-9) and np.all(d <= outer - margin + 1e-9)
        assert parents[0] == -1 and np.all(parents[1:] < np.arange(1, len(positions)))
        np.testing.assert_array_equal(positions, generate_placement(followers, seed=seed))


# The generator's output for one seed, pinned: these numbers come from running
# placement_tree([WIDE, NARROW, WIDE, NARROW], ...) below (Numba and plain NumPy draw the same
# MT19937 stream); regenerate them only on a deliberate change of the generator.
PINNED_3D = [
    [1.0, -2.0, 0.5],
    [7.36515371672, -0.446601774128, 0.843403466218],
    [-1.609456771283, -2.50144199455, 0.188965774754],
    [12.427267433632, -1.911729819136, 3.131900095479],
    [-0.008233485323, -1.003490908913, -1.343754222113],
]
PINNED_PLANAR = [
    [0.0, 0.0, 0.0],
    [4.794723177701, 1.170138980026, 0.0],
    [-1.389455971802, 1.530155861174, 0.0],
    [3.159954408704, -3.465575154306, 0.0],
    [-1.220267335298, -2.495682917031, 0.0],
]


def test_generated_placement_is_pinned_for_a_seed():
    swarm = [WIDE, NARROW, WIDE, NARROW]
    positions, parents = placement_tree(swarm, leader_position=(1.0, -2.0, 0.5), seed=3)
    np.testing.assert_allclose(positions, PINNED_3D, rtol=0, atol=1e-11)
    assert parents.tolist() == [-1, 0, 0, 1, 0]
    planar, parents = placement_tree(swarm, seed=3, planar=True)
    np.testing.assert_allclose(planar, PINNED_PLANAR, rtol=0, atol=1e-11)
    assert parents.tolist() == [-1, 0, 0, 1, 0]
    np.testing.assert_array_equal(generate_placement(swarm), generate_placement(swarm, seed=0))


def test_no_room_left_is_reported():
    with pytest.raises(sn.PlacementError, match="follower 1: no room left for it"):
        placement_tree([WIDE, WIDE], tries=0)


def test_many_unreachable_followers_are_listed_up_to_twenty():
    positions = [(0, 0, 0)] + [(100.0 + 10.0 * i, 0, 0) for i in range(25)]
    found = problems([WIDE] * 25, positions)
    listed = ", ".join(str(i) for i in range(1, 21))
    assert found[-1] == (
        f"followers {listed} and 5 more: not reachable from the leader in the initial sensing graph"
    )


def test_a_link_at_exactly_the_tolerated_reach_counts():
    # The edge j -> i exists while |x_j - x_i| <= rho_i (1 + 1e-9), equality included.
    from swarmnav.method.connectivity import leader_semi_connected_grid
    from swarmnav.method.guarantees import LIMIT
    from swarmnav.method.parameters import parameter_table

    table = parameter_table([WIDE, WIDE])
    reach = 9.0 * LIMIT
    for x, connected in ((reach, True), (np.nextafter(reach, 20.0), False)):
        pos = np.array([[0.0, 0.0, 0.0], [-x, 0.0, 0.0], [-x, 0.0, -x]])
        visited, queue = np.zeros(3, dtype=bool), np.zeros(3, dtype=np.int64)
        assert leader_semi_connected_grid(table, pos, visited, queue) == connected
        assert visited.tolist() == [True, connected, connected]


def test_exactly_twenty_unreachable_followers_are_all_listed():
    positions = [(0, 0, 0)] + [(100.0 + 10.0 * i, 0, 0) for i in range(20)]
    listed = ", ".join(str(i) for i in range(1, 21))
    assert problems([WIDE] * 20, positions)[-1] == (
        f"followers {listed}: not reachable from the leader in the initial sensing graph"
    )


@pytest.mark.parametrize(
    ("count", "named"),
    [(1, "follower 1"), (20, "followers 1, ..., 20"), (21, "followers 1, ..., 20 and 1 more")],
)
def test_band_unreachable_followers_are_described_up_to_twenty(count, named):
    listed = named.replace("1, ..., 20", ", ".join(str(i) for i in range(1, 21)))
    assert describe_unreachable(list(range(1, count + 1))) == (
        f"{listed}: cannot be reached from the leader through 'is in the band of' links, so may "
        "never select a target (the connectivity theorem does not apply)"
    )


def test_a_placement_far_from_the_origin_is_judged_as_near_it():
    # 2^-23 m beyond rho'' = 4 m is one rounding step of a coordinate near 1e9 m: judged
    # relative to the leader the follower is in its band, as it is at the origin
    for leader in (0.0, 1e9):
        positions = [(leader, 0.0, 0.0), (leader + 4.0 + 2.0**-23, 0.0, 0.0)]
        assert positions[1][0] - positions[0][0] > 4.0
        assert problems([WIDE], positions) == []


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_the_nearest_agent_is_named_and_the_lowest_number_on_ties(side):
    # followers 2 and 3 both 3 m from follower 1 (inside rho'' = 4 m), the leader 5 m from it;
    # either way round, so that the grid meets either of them first
    positions = [(0, 0, 0), (5, 0, 0), (5, 3 * side, 0), (5, -3 * side, 0)]
    found = problems([WIDE] * 3, positions)
    assert found[0] == "follower 1: follower 2 is within its inner_radius (3 m <= 4 m)"
    assert found[1] == "follower 2: follower 1 is within its inner_radius (3 m <= 4 m)"
    assert found[2] == "follower 3: follower 1 is within its inner_radius (3 m <= 4 m)"


def test_a_tie_between_the_leader_and_a_follower_names_the_leader():
    # follower 3 is 3 m from both the leader and follower 1 (every coordinate an integer, so
    # the distances are exact): the lower number, the leader, is named
    positions = [(0, 0, 0), (1, -1, 2), (-2, -2, -3), (-2, -1, 2), (-1, 2, 2)]
    found = problems([WIDE] * 4, positions)
    assert "follower 3: the leader is within its inner_radius (3 m <= 4 m)" in found


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_generated_placements_around_a_leader_away_from_the_origin_keep_assumption_1(seed):
    followers = [WIDE, NARROW, follower(6.0, 5.0, 3.0, 1.5)] * 20
    positions = generate_placement(followers, leader_position=(31.0, -17.0, 4.5), seed=seed)
    assert problems(followers, positions) == []


def test_a_lone_follower_beyond_every_outer_radius_names_the_leader_as_nearest():
    # the only other agent, the leader, is 20 m away: beyond rho' = 7 m, found farther out
    assert problems([WIDE], [(0, 0, 0), (0, 20.0, 0)])[0] == (
        "follower 1: no agent in its band 4 m < r < 7 m (nearest is the leader at 20 m)"
    )


def test_twenty_one_unreachable_followers_are_listed_as_twenty_and_1_more():
    positions = [(0, 0, 0)] + [(100.0 + 10.0 * i, 0, 0) for i in range(21)]
    listed = ", ".join(str(i) for i in range(1, 21))
    assert problems([WIDE] * 21, positions)[-1] == (
        f"followers {listed} and 1 more: not reachable from the leader in the initial sensing graph"
    )


def test_a_follower_on_the_outer_sphere_is_judged_from_the_leader_among_others():
    # follower 1 at (2, 3, 6), exactly rho' = 7 m from the leader: on the sphere, not in the
    # band. Follower 2's coordinates are not representable: measured from it, follower 1 would
    # be 6.999999999999999 m from the leader and the leader in its band
    positions = [(0, 0, 0), (2.0, 3.0, 6.0), (5.04, -5.04, 5.04)]
    found = problems([WIDE, WIDE], positions)
    assert "follower 1: no agent in its band 4 m < r < 7 m (nearest is the leader at 7 m)" in found
    assert "no follower has the leader in its band (inner_radius < r < outer_radius)" in found
