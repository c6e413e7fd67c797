"""Leader semi-connectivity of the sensing graph (section "Connectivity" of docs/method.md).

The sensing graph has an edge ``j -> i`` when follower ``i`` senses agent ``j``
(``|x_j - x_i| <= rho_i``); the swarm is leader semi-connected when every follower can be
reached from the leader (agent 0) along such edges. Like every guarantee, an edge is judged
with the relative tolerance of :mod:`.guarantees`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..util import grid
from .guarantees import LIMIT
from .parameters import RHO


@njit(cache=True)
def leader_semi_connected_grid(table, pos, visited, queue):
    """Whether every follower is reachable from the leader in the sensing graph, by
    breadth-first search on a grid: O(n). The edge ``j -> i`` exists when
    ``|x_j - x_i| <= rho_i`` within the tolerance of every other bound (``LIMIT``), so a
    follower kept at ``r = rho`` up to rounding is not reported cut off. ``visited`` (bool)
    and ``queue`` (int64), one entry per agent, are work arrays; ``visited`` ends up marking
    the agents reached."""
    parent = np.empty(pos.shape[0], dtype=np.int64)
    exists = np.ones(pos.shape[0], dtype=np.bool_)
    return leader_semi_connected_tree(table, pos, visited, queue, parent, exists)


@njit(cache=True, inline="always")
def _senses(table, pos, j, i):
    """Whether follower ``i`` senses agent ``j`` (within the tolerance ``LIMIT``)."""
    return _senses_from(table, pos, j, i, pos[i, 0], pos[i, 1], pos[i, 2])


@njit(cache=True, inline="always")
def _senses_from(table, pos, j, i, x, y, z):
    """:func:`_senses` with follower ``i`` at ``(x, y, z)`` (m), its position read elsewhere."""
    dx = pos[j, 0] - x
    dy = pos[j, 1] - y
    dz = pos[j, 2] - z
    reach = table[i, RHO] * LIMIT
    return dx * dx + dy * dy + dz * dz <= reach * reach


@njit(cache=True)
def tree_children(parent, child_start, child_items):
    """The children of every agent in the tree ``parent``, as ``child_items[child_start[j]:
    child_start[j + 1]]`` (int64 arrays of n + 1 and n entries), filled in here."""
    n = len(parent)
    child_start[:] = 0
    for i in range(1, n):
        if parent[i] >= 0:
            child_start[parent[i] + 1] += 1
    for j in range(n):
        child_start[j + 1] += child_start[j]
    fill = child_start[:-1].copy()
    for i in range(1, n):
        j = parent[i]
        if j >= 0:
            child_items[fill[j]] = i
            fill[j] += 1


@njit(cache=True)
def certificate_holds_moving(
    table, pos, parent, child_start, child_items, movers, n_movers, followers
):  # fmt: skip
    """Whether the spanning tree ``parent`` (agent -> the agent it senses, from
    :func:`leader_semi_connected_tree`) still proves leader semi-connectivity: every follower
    still senses its parent. When it does not, a new search must decide. Only the edges with
    a moving end are checked: ``movers[:n_movers]`` are the agents that may have moved since
    the search that built ``parent`` (and its :func:`tree_children`); every other agent has
    not moved since t = 0, so an edge between two of them still holds. False when ``parent``
    does not span all ``followers`` (the followers in the graph; ``child_start[-1]`` counts
    the tree's edges). O(movers and their children)."""
    if child_start[-1] != followers:
        return False
    for k in range(n_movers):
        m = movers[k]
        if m > 0 and not _senses(table, pos, parent[m], m):
            return False
        for c in range(child_start[m], child_start[m + 1]):
            if not _senses(table, pos, m, child_items[c]):
                return False
    return True


@njit(cache=True)
def certificate_holds(table, pos, parent, exists):
    """Whether the spanning tree ``parent`` of the agents that ``exists`` (bool per agent)
    still proves leader semi-connectivity: every existing follower still senses its parent.
    O(n); for swarms in which any agent may have moved (robots flown in a simulator)."""
    for i in range(1, pos.shape[0]):
        if exists[i] and (parent[i] < 0 or not _senses(table, pos, parent[i], i)):
            return False
    return True


@njit(cache=True)
def leader_semi_connected_tree(table, pos, visited, queue, parent, exists):
    """:func:`leader_semi_connected_grid` among the agents that ``exists`` (bool per agent;
    the others are not in the graph), also writing the search tree to ``parent`` (int64 per
    agent: the agent each reached follower was reached from; -1 otherwise), a certificate for
    :func:`certificate_holds_moving` and :func:`certificate_holds`."""
    parent[:] = -1
    reach_max = 0.0
    count = 0
    for i in range(1, pos.shape[0]):
        reach_max = max(reach_max, table[i, RHO] * LIMIT)
        count += exists[i]
    inv_cell = 1.0 / reach_max
    members = np.empty(count + 1, dtype=np.int64)
    members[0] = 0
    k = 1
    for i in range(1, pos.shape[0]):
        if exists[i]:
            members[k] = i
            k += 1
    starts, items, mask = grid.build(pos, members, inv_cell)
    near = grid.gather(pos, items)  # read in bucket order: the same search, fewer cache misses
    visited[:] = False
    visited[0] = True
    queue[0] = 0
    head, tail = 0, 1
    while head < tail:
        j = queue[head]
        head += 1
        cx, cy, cz = grid.cell_of(pos[j, 0], pos[j, 1], pos[j, 2], inv_cell)
        for q in range(27):
            b = grid.neighbour_bucket(cx, cy, cz, q, mask)
            for k in range(starts[b], starts[b + 1]):
                i = items[k]
                if visited[i] or i == 0:
                    continue
                if _senses_from(table, pos, j, i, near[k, 0], near[k, 1], near[k, 2]):
                    visited[i] = True
                    parent[i] = j
                    queue[tail] = i
                    tail += 1
    return tail == count + 1
