"""Leader semi-connectivity on hand-made swarms: the grid search along long chains (each
link 5 m, sensing radius 6 m) on every axis and the diagonal, the children of a spanning
tree, and the two certificates that spare a new search while every follower still senses its
parent."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmnav.method.connectivity import (
    certificate_holds,
    certificate_holds_moving,
    leader_semi_connected_grid,
    leader_semi_connected_tree,
    tree_children,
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


def test_the_children_of_a_tree_in_compressed_rows():
    #   0 -> 1, 2;  1 -> 3, 4;  3 -> 5
    parent = np.array([-1, 0, 0, 1, 1, 3])
    child_start = np.full(7, 99, dtype=np.int64)
    child_items = np.full(5, 99, dtype=np.int64)
    tree_children(parent, child_start, child_items)
    np.testing.assert_array_equal(child_start, [0, 2, 4, 4, 5, 5, 5])
    np.testing.assert_array_equal(child_items, [1, 2, 3, 4, 5])


def test_the_children_of_a_forest_leave_out_the_followers_without_a_parent():
    #   0 -> 3;  3 -> 2;  1 has no parent (not reached)
    parent = np.array([-1, -1, 3, 0])
    child_start = np.full(5, 99, dtype=np.int64)
    child_items = np.full(4, 99, dtype=np.int64)
    tree_children(parent, child_start, child_items)
    np.testing.assert_array_equal(child_start, [0, 1, 1, 1, 2])
    np.testing.assert_array_equal(child_items[:2], [3, 2])


def _certificate(pos):
    """A chain's spanning tree from a search and its children."""
    table, whole, _, parent = _search(pos)
    assert whole
    child_start = np.zeros(len(pos) + 1, dtype=np.int64)
    child_items = np.zeros(len(pos), dtype=np.int64)
    tree_children(parent, child_start, child_items)
    return table, parent, child_start, child_items


def test_the_moving_certificate_holds_while_every_link_with_a_mover_holds():
    pos = _chain(10, DIRECTIONS["y"])
    table, parent, child_start, child_items = _certificate(pos)
    everyone = np.arange(11)
    for movers in (np.array([0]), everyone):
        assert certificate_holds_moving(
            table, pos, parent, child_start, child_items, movers, len(movers), 10
        )
    # the tree must span every follower in the graph
    assert not certificate_holds_moving(
        table, pos, parent, child_start, child_items, everyone, 11, 11
    )


def test_the_moving_certificate_fails_when_a_mover_leaves_its_parent_or_child():
    pos = _chain(10, DIRECTIONS["y"])
    table, parent, child_start, child_items = _certificate(pos)
    last = pos.copy()
    last[10, 0] += 4.0  # the end of the chain (a leaf) 6.4 m from follower 9
    movers = np.array([0, 10])
    assert not certificate_holds_moving(
        table, last, parent, child_start, child_items, movers, 2, 10
    )
    middle = pos.copy()
    middle[5:, 0] += 4.0  # 5 and everything after it, moved together: only 4 -> 5 breaks
    for movers in (np.array([0, 4]), np.array([0, 5])):
        assert not certificate_holds_moving(
            table, middle, parent, child_start, child_items, movers, 2, 10
        )
    # a break between two agents neither of which moved is not looked at
    assert certificate_holds_moving(
        table, middle, parent, child_start, child_items, np.array([0, 8]), 2, 10
    )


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
    table, parent, child_start, child_items = _certificate(BRANCH)
    np.testing.assert_array_equal(child_start, [0, 1, 2, 2, 3])
    everyone = np.arange(4)
    for movers in (np.array([0]), np.array([0, 3]), everyone):
        assert certificate_holds_moving(
            table, BRANCH, parent, child_start, child_items, movers, len(movers), 3
        )


def test_the_moving_certificate_checks_follower_1_against_a_parent_that_rested():
    # 0 -> 2 -> 1: follower 1 (a mover) leaves follower 2 (at rest), 6.5 m away
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 5.0, 0.0]])
    table, parent, child_start, child_items = _certificate(pos)
    np.testing.assert_array_equal(parent, [-1, 2, 0])
    moved = pos.copy()
    moved[1, 1] = 11.5
    movers = np.array([0, 1])
    assert not certificate_holds_moving(
        table, moved, parent, child_start, child_items, movers, 2, 2
    )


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
