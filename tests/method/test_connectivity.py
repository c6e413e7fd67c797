"""Leader semi-connectivity on hand-made swarms: the grid search along long chains (each
link 5 m, sensing radius 6 m) on every axis and the diagonal, the child lists of a spanning
tree, and the two certificates that spare a new search while every follower still senses its
parent (or, for the moving one, can be given another outside its own subtree)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from swarmnav.method.connectivity import (
    certificate_holds,
    certificate_repaired,
    leader_semi_connected_grid,
    leader_semi_connected_tree,
    link_tree,
)
from swarmnav.method.guarantees import LIMIT
from swarmnav.method.parameters import Follower, parameter_table

FOLLOWER = Follower(6.0, 5.0, 4.0, 2.0, 0.6, 2.0, 0.5, 1.0)
DIRECTIONS = {
    "x": (1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "z": (0.0, 0.0, 1.0),
    "diagonal": tuple([1.0 / math.sqrt(3.0)] * 3),
}


def _chain(n: int, direction, link: float = 5.0) -> np.ndarray:
    """The leader at the origin and follower ``k`` at ``k link direction``: each senses only
    its neighbours in the chain (the next but one is 10 m away)."""
    return np.arange(n + 1)[:, None] * link * np.array(direction)


def _search(pos, exists=None):
    n_agents = len(pos)
    table = parameter_table([FOLLOWER] * (n_agents - 1))
    visited = np.zeros(n_agents, dtype=np.bool_)
    queue = np.full(n_agents, n_agents - 1, dtype=np.int64)  # work space left dirty
    parent = np.zeros(n_agents, dtype=np.int64)
    exists = np.ones(n_agents, dtype=np.bool_) if exists is None else exists
    whole = leader_semi_connected_tree(table, pos, visited, queue, parent, exists)
    return table, whole, visited, parent


@pytest.mark.parametrize("direction", list(DIRECTIONS.values()), ids=list(DIRECTIONS))
def test_a_long_chain_is_found_link_by_link(direction):
    # 300 followers: a hash table of 1024 buckets, so a neighbouring cell not searched is
    # almost never met through a shared bucket
    pos = _chain(300, direction)
    _, whole, visited, parent = _search(pos)
    assert whole and visited.all()
    np.testing.assert_array_equal(parent, np.arange(-1, 300))


@pytest.mark.parametrize("direction", list(DIRECTIONS.values()), ids=list(DIRECTIONS))
def test_a_chain_with_one_long_link_is_cut_there(direction):
    pos = _chain(300, direction)
    pos[150:] += 1.5 * np.array(direction)  # 6.5 m from follower 149 to follower 150
    table, whole, visited, _ = _search(pos)
    assert not whole
    np.testing.assert_array_equal(np.flatnonzero(~visited), np.arange(150, 301))
    assert not leader_semi_connected_grid(table, pos, visited, np.zeros(301, dtype=np.int64))


@pytest.mark.parametrize("gone", [1, 4, 10])
def test_a_follower_that_does_not_exist_cuts_the_chain_through_it(gone):
    exists = np.ones(11, dtype=np.bool_)
    exists[gone] = False
    _, whole, visited, parent = _search(_chain(10, DIRECTIONS["y"]), exists)
    assert whole == (gone == 10)
    np.testing.assert_array_equal(visited, [True] * gone + [False] * (11 - gone))
    assert parent[gone] == -1


def _children(links, j):
    """Agent ``j``'s children, in the order of its child list."""
    found, c = [], links[0, j]
    while c >= 0:
        found.append(int(c))
        c = links[1, c]
    return found


def _assert_linked(parent, links):
    """Every agent's child list holds exactly the agents whose parent it is, and each
    previous-sibling entry points back."""
    for j in range(len(parent)):
        assert sorted(_children(links, j)) == np.flatnonzero(parent == j).tolist()
        for c in _children(links, j):
            after = links[1, c]
            assert after < 0 or links[2, after] == c


def test_the_child_lists_of_a_tree():
    #   0 -> 1, 2;  1 -> 3, 4;  3 -> 5
    parent = np.array([-1, 0, 0, 1, 1, 3])
    links = np.full((3, 6), 99, dtype=np.int64)
    assert link_tree(parent, links) == 5
    assert [_children(links, j) for j in range(6)] == [[1, 2], [3, 4], [], [5], [], []]
    np.testing.assert_array_equal(links[2], [-1, -1, 1, -1, 3, -1])


def test_the_child_lists_of_a_forest_leave_out_the_followers_without_a_parent():
    #   0 -> 3;  3 -> 2;  1 has no parent (not reached)
    parent = np.array([-1, -1, 3, 0])
    links = np.full((3, 4), 99, dtype=np.int64)
    assert link_tree(parent, links) == 2
    assert [_children(links, j) for j in range(4)] == [[3], [], [], [2]]


def _certificate(pos):
    """A chain's spanning tree from a search and its child lists."""
    table, whole, _, parent = _search(pos)
    assert whole
    links = np.zeros((3, len(pos)), dtype=np.int64)
    link_tree(parent, links)
    return table, parent, links


def _repaired(table, pos, parent, links, movers, target=None):
    target = np.zeros(len(pos), dtype=np.int64) if target is None else target
    exists = np.ones(len(pos), dtype=np.bool_)
    return certificate_repaired(table, pos, parent, links, movers, len(movers), target, exists)


def test_the_moving_certificate_holds_while_every_link_with_a_mover_holds():
    pos = _chain(10, DIRECTIONS["y"])
    table, parent, links = _certificate(pos)
    before = parent.copy()
    for movers in (np.array([0]), np.arange(11)):
        assert _repaired(table, pos, parent, links, movers)
    np.testing.assert_array_equal(parent, before)


def test_the_moving_certificate_fails_when_a_mover_leaves_the_chain():
    pos = _chain(10, DIRECTIONS["y"])
    table, parent, links = _certificate(pos)
    last = pos.copy()
    last[10, 0] += 4.0  # the end of the chain (a leaf) 6.4 m from follower 9, the only link
    assert not _repaired(table, last, parent, links, np.array([0, 10]))
    table, parent, links = _certificate(pos)
    middle = pos.copy()
    middle[5:, 0] += 4.0  # 5 and everything after it, moved together: only 4 -> 5 breaks,
    for movers in (np.array([0, 4]), np.array([0, 5])):  # and 5's subtree cannot help it
        table, parent, links = _certificate(pos)
        assert not _repaired(table, middle, parent, links, movers)
    # a break between two agents neither of which moved is not looked at
    table, parent, links = _certificate(pos)
    assert _repaired(table, middle, parent, links, np.array([0, 8]))


def _fan():
    """0 -> 1, 2;  1 -> 3;  2 -> 4 (sensing radius 6 m). Follower 3 is 4.47 m from 1, 5.10 m
    from 2 and 2.83 m from 4."""
    pos = np.array([[0, 0, 0], [0, 5, 0], [3, 4, 0], [2, 9, 0], [4, 7, 0]], dtype=float)
    parent = np.array([-1, 0, 0, 1, 2])
    links = np.zeros((3, 5), dtype=np.int64)
    link_tree(parent, links)
    moved = pos.copy()
    moved[1] = [-3.0, 5.0, 0.0]  # 5.83 m from the leader, 6.40 m from its child 3
    return parameter_table([FOLLOWER] * 4), moved, parent, links


def test_a_broken_link_is_repaired_to_the_agent_with_the_most_room():
    table, moved, parent, links = _fan()
    assert _repaired(table, moved, parent, links, np.array([0, 1]))
    np.testing.assert_array_equal(parent, [-1, 0, 0, 4, 2])  # 4: 36 - 8 m^2 of room
    _assert_linked(parent, links)


def _leaving():
    """Follower 1 (a mover) leaves its parent 5 (at rest, 2 m behind the leader) for
    (0, 9, 0), 11 m from 5, where it senses 2 (4 m along y), 3 (4 m along z) and 4 (3 m
    along x). Only 1's own link shows the break."""
    pos = np.array(
        [[0, 0, 0], [0, -1, 0], [0, 5, 0], [0, 9, 4], [3, 9, 0], [0, -2, 0]], dtype=float
    )
    parent = np.array([-1, 5, 0, 2, 2, 0])
    links = np.zeros((3, 6), dtype=np.int64)
    link_tree(parent, links)
    pos[1] = [0.0, 9.0, 0.0]
    return parameter_table([FOLLOWER] * 5), pos, parent, links


def test_room_is_judged_in_three_dimensions_and_a_first_follower_is_repaired_too():
    table, moved, parent, links = _leaving()  # 4 has the most room, 36 - 9 m^2
    assert _repaired(table, moved, parent, links, np.array([0, 1]))
    np.testing.assert_array_equal(parent, [-1, 4, 0, 2, 2, 0])
    assert certificate_holds(table, moved, parent, np.ones(6, dtype=np.bool_))
    _assert_linked(parent, links)


def test_a_follower_that_is_gone_is_no_ones_new_parent():
    # With follower 4 (the most room) gone, 3 and 2 are left, 20 m^2 of room each, and the
    # lower number wins.
    table, moved, parent, links = _leaving()
    exists = np.array([True, True, True, True, False, True])
    target = np.zeros(6, dtype=np.int64)
    assert certificate_repaired(table, moved, parent, links, np.array([0, 1]), 2, target, exists)
    assert parent[1] == 2


def test_a_follower_at_rest_is_given_a_parent_at_rest_first():
    table, moved, parent, links = _fan()
    target = np.array([-1, 0, -1, -1, 2])  # 2 and 3 at rest; 4 follows 2
    assert _repaired(table, moved, parent, links, np.array([0, 1, 4]), target)
    np.testing.assert_array_equal(parent, [-1, 0, 0, 2, 2])
    _assert_linked(parent, links)


def test_a_broken_link_is_not_repaired_into_the_followers_own_subtree():
    table, moved, parent, links = _fan()
    parent = np.array([-1, 0, 0, 1, 3])  # 4 now hangs off 3, and 2 is 7.1 m from 3
    link_tree(parent, links)
    moved[2] = [3.0, 2.0, 0.0]
    assert not _repaired(table, moved, parent, links, np.array([0, 1, 2]))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_movers=st.integers(1, 30), step=st.floats(0.1, 3.0))
def test_a_repaired_certificate_is_a_spanning_tree_of_sensed_links(seed, n_movers, step):
    rng = np.random.default_rng(seed)
    pos = np.vstack([[0.0, 0.0, 0.0], rng.uniform(-6.0, 6.0, size=(30, 3))])
    table = parameter_table([FOLLOWER] * 30)
    exists = np.ones(31, dtype=np.bool_)
    visited, queue, parent = np.zeros(31, np.bool_), np.zeros(31, np.int64), np.zeros(31, np.int64)
    assume(leader_semi_connected_tree(table, pos, visited, queue, parent, exists))
    links = np.zeros((3, 31), dtype=np.int64)
    link_tree(parent, links)
    movers = np.unique(np.concatenate([[0], rng.choice(31, n_movers)]))
    moved = pos.copy()
    moved[movers] += rng.normal(0.0, step, size=(len(movers), 3))
    target = np.where(np.isin(np.arange(31), movers), 0, -1)
    held = certificate_repaired(table, moved, parent, links, movers, len(movers), target, exists)
    if held:
        assert certificate_holds(table, moved, parent, exists)
        for i in range(1, 31):  # every follower's path up the tree ends at the leader
            k, hops = i, 0
            while k > 0 and hops <= 31:
                k, hops = parent[k], hops + 1
            assert k == 0
        _assert_linked(parent, links)
    assert held <= leader_semi_connected_grid(table, moved, visited, queue)


def test_the_certificate_of_a_flight_checks_every_existing_follower():
    # 0 -> 1 -> 2 and 1 -> 3, with follower 3 2 m from follower 2 (the last agent senses 2)
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 10.0, 0.0], [0.0, 8.0, 0.0]])
    table = parameter_table([FOLLOWER] * 3)
    parent = np.array([-1, 0, 1, 1])
    exists = np.ones(4, dtype=np.bool_)
    assert certificate_holds(table, pos, parent, exists)
    for broken in (1, 2, 3):
        orphan = parent.copy()
        orphan[broken] = -1
        assert not certificate_holds(table, pos, orphan, exists)
        gone = exists.copy()
        gone[broken] = False  # a follower that is not there needs no parent
        assert certificate_holds(table, pos, orphan, gone)
    far = pos.copy()
    far[3] = [0.0, 5.0, 6.5]  # 6.5 m from its parent
    assert not certificate_holds(table, far, parent, exists)


# 0 -> 1 -> 3 -> 2 along y, 5 m apart: the last agent (3) has a child, and 2 reaches the
# leader only through it
BRANCH = np.array([[0.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 15.0, 0.0], [0.0, 10.0, 0.0]])


def test_the_search_tree_names_the_last_agent_as_a_parent():
    _, whole, visited, parent = _search(BRANCH)
    assert whole and visited.all()
    np.testing.assert_array_equal(parent, [-1, 0, 3, 1])


def test_the_moving_certificate_holds_when_the_last_agent_has_children():
    table, parent, links = _certificate(BRANCH)
    assert [_children(links, j) for j in range(4)] == [[1], [3], [], [2]]
    for movers in (np.array([0]), np.array([0, 3]), np.arange(4)):
        assert _repaired(table, BRANCH, parent, links, movers)
    np.testing.assert_array_equal(parent, [-1, 0, 3, 1])


@pytest.mark.parametrize("movers", [[0, 1], [1]], ids=["with the leader", "leader at rest"])
def test_the_moving_certificate_checks_follower_1_against_a_parent_that_rested(movers):
    # 0 -> 2 -> 1: follower 1 (a mover) leaves follower 2 (at rest), 6.5 m away, and senses
    # nobody else
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 5.0, 0.0]])
    table, parent, links = _certificate(pos)
    np.testing.assert_array_equal(parent, [-1, 2, 0])
    moved = pos.copy()
    moved[1, 1] = 11.5
    assert not _repaired(table, moved, parent, links, np.array(movers))


@pytest.mark.parametrize("axis", [0, 1, 2], ids=["x", "y", "z"])
def test_a_link_at_exactly_the_tolerated_reach_is_found_in_a_large_grid(axis):
    # Follower 1 at exactly rho (1 + 1e-9) = the cell size from the leader, on the negative
    # side: in the next cell (-1), which the search visits. 300 followers far away make a hash
    # table of 1024 buckets, where a cell two over, (-2, 0, 0) and the like, shares no bucket
    # with the leader's 27 (a smaller cell would put follower 1 there and miss it)
    far = [(1000.0 + 20.0 * i, 20.0 * j, 1000.0) for i in range(15) for j in range(20)]
    pos = np.vstack([np.zeros((2, 3)), far])
    pos[1, axis] = -FOLLOWER.sensing_radius * LIMIT
    _, whole, visited, parent = _search(pos)
    assert not whole
    np.testing.assert_array_equal(np.flatnonzero(visited), [0, 1])
    assert parent[1] == 0


def _oracle_parent(table, pos, parent, x, target):
    """The documented choice, by brute force: of the agents ``x`` senses whose path up the
    tree reaches the leader without meeting ``x``, the one with the most room
    ``(rho_x LIMIT)^2 - r^2`` (infinite for two followers at rest), the lowest number on a
    tie; -1 when there is none."""
    reach = table[x, 0] * LIMIT
    best, best_room = -1, -math.inf
    for k in range(len(pos)):
        d = pos[k] - pos[x]
        if k == x or math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) > reach:
            continue
        up = k
        while up > 0 and up != x:
            up = parent[up]
        if up != 0:
            continue
        room = reach * reach - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if target[x] == -1 and k > 0 and target[k] == -1:
            room = math.inf
        if room > best_room:
            best, best_room = k, room
    return best


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_a_broken_link_is_given_the_documented_parent(seed):
    rng = np.random.default_rng(seed)
    n = 40
    pos = np.vstack([[0.0, 0.0, 0.0], rng.uniform(-8.0, 8.0, size=(n, 3))])
    table = parameter_table([FOLLOWER] * n)
    exists = np.ones(n + 1, dtype=np.bool_)
    visited, queue, parent = (
        np.zeros(n + 1, np.bool_),
        np.zeros(n + 1, np.int64),
        np.zeros(n + 1, np.int64),
    )
    leader_semi_connected_tree(table, pos, visited, queue, parent, exists)
    reached = np.flatnonzero(parent[1:] >= 0) + 1
    assume(len(reached) > 0)
    links = np.zeros((3, n + 1), dtype=np.int64)
    link_tree(parent, links)
    x = int(rng.choice(reached))
    away = rng.normal(size=3)
    moved = pos.copy()  # x leaves its parent: 1.01 to 1.6 sensing radii from it
    moved[x] = pos[parent[x]] + away / np.linalg.norm(away) * 6.0 * rng.uniform(1.01, 1.6)
    target = np.where(rng.random(n + 1) < 0.5, -1, 0)
    target[0] = -1
    expected = _oracle_parent(table, moved, parent.copy(), x, target)
    movers = np.array([0, x])
    held = certificate_repaired(table, moved, parent, links, movers, 2, target, exists)
    if expected < 0:
        assert not held
    else:
        assert parent[x] == expected
