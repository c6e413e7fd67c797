"""Leader semi-connectivity of the sensing graph (section "Connectivity" of docs/method.md).

The sensing graph has an edge ``j -> i`` when follower ``i`` senses agent ``j``
(``|x_j - x_i| <= rho_i``); the swarm is leader semi-connected when every follower can be
reached from the leader (agent 0) along such edges. Like every guarantee, an edge is judged
with the relative tolerance of :mod:`.guarantees`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..util import grid
from .guarantees import LIMIT
from .parameters import RHO
from .selection_compiled import NO_TARGET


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
    return math.sqrt(dx * dx + dy * dy + dz * dz) <= table[i, RHO] * LIMIT


@njit(cache=True)
def link_tree(parent, links):
    """Write the child lists of the tree ``parent`` (int64 per agent, -1 for none) to
    ``links`` (int64, shape (3, n)): per agent its first child, its next sibling and its
    previous sibling, -1 for none. Returns how many followers the tree holds."""
    links[:] = -1
    count = 0
    for i in range(len(parent) - 1, 0, -1):
        if parent[i] >= 0:
            _attach(i, parent[i], parent, links)
            count += 1
    return count


@njit(cache=True, inline="always")
def _attach(x, p, parent, links):
    """Make agent ``p`` the parent of ``x`` (not in any child list)."""
    parent[x] = p
    links[1, x] = links[0, p]
    links[2, x] = -1
    if links[0, p] >= 0:
        links[2, links[0, p]] = x
    links[0, p] = x


@njit(cache=True, inline="always")
def _detach(x, parent, links):
    """Take ``x`` out of its parent's child list."""
    after, before = links[1, x], links[2, x]
    if before >= 0:
        links[1, before] = after
    else:
        links[0, parent[x]] = after
    if after >= 0:
        links[2, after] = before


@njit(cache=True)
def _reaches_leader_avoiding(parent, k, x):
    """Whether the path from agent ``k`` up the tree ``parent`` reaches the leader without
    meeting ``x``: then ``k`` may become ``x``'s parent and the tree stays one tree."""
    while k > 0:
        if k == x:
            return False
        k = parent[k]
    return k == 0


@njit(cache=True)
def _new_parent(table, pos, parent, x, cells, target, exists):
    """The agent that follower ``x`` senses, outside its own subtree, with the most room
    (``reach^2 - r^2``, m^2), or -1. An agent at rest is preferred for a follower at rest:
    neither moves until it selects a target, so that link cannot break before."""
    starts, items, mask, inv_cell = cells
    still = target[x] == NO_TARGET
    best, best_room = -1, -math.inf
    reach = table[x, RHO] * LIMIT
    cx, cy, cz = grid.cell_of(pos[x, 0], pos[x, 1], pos[x, 2], inv_cell)
    for q in range(27):
        b = grid.neighbour_bucket(cx, cy, cz, q, mask)
        for c in range(starts[b], starts[b + 1]):
            k = items[c]
            if k == x or not exists[k]:
                continue
            if not _senses(table, pos, k, x):
                continue
            dx = pos[k, 0] - pos[x, 0]
            dy = pos[k, 1] - pos[x, 1]
            dz = pos[k, 2] - pos[x, 2]
            room = reach * reach - (dx * dx + dy * dy + dz * dz)
            if still and k > 0 and target[k] == NO_TARGET:
                room = math.inf
            if (room > best_room or (room == best_room and k < best)) and (
                _reaches_leader_avoiding(parent, k, x)
            ):
                best, best_room = k, room
    return best


@njit(cache=True)
def certificate_repaired(table, pos, parent, links, movers, n_movers, target, exists):
    """Whether the spanning tree ``parent`` (each follower -> an agent it senses, from
    :func:`leader_semi_connected_tree`, with its :func:`link_tree` in ``links``) still proves
    leader semi-connectivity, after repairing it: a follower that no longer senses its
    parent is given the agent it senses with the most room outside its own subtree
    (:func:`_new_parent`), so the tree stays one tree rooted at the leader. Only the links
    with a moving end are checked: ``movers[:n_movers]`` are the agents that may have moved
    since the tree was checked last; every other agent has not moved since t = 0, so a link
    between two of them still holds. ``target`` (per agent; ``NO_TARGET`` for a follower at
    rest) only guides the choice of a new parent; ``exists`` marks the agents in the graph.
    False when a follower finds no new parent: then a new search must decide (its subtree
    may still be reached another way). The tree must span the graph's followers.
    O(movers and their children), and O(n) more at a step with a broken link."""
    first = _first_broken(table, pos, parent, links, movers, n_movers)
    if first == n_movers:
        return True
    cells = _all_agents(table, pos, exists)
    for k in range(first, n_movers):
        m = movers[k]
        broken = m > 0 and not _senses(table, pos, parent[m], m)
        if broken and not _repair(table, pos, parent, links, m, cells, target, exists):
            return False
        c = links[0, m]
        while c >= 0:
            following = links[1, c]
            if not _senses(table, pos, m, c) and not _repair(
                table, pos, parent, links, c, cells, target, exists
            ):
                return False
            c = following
    return True


@njit(cache=True)
def _first_broken(table, pos, parent, links, movers, n_movers):
    """The first ``k`` whose mover ``movers[k]`` no longer senses its parent or is no longer
    sensed by a child; ``n_movers`` when every link holds."""
    for k in range(n_movers):
        m = movers[k]
        if m > 0 and not _senses(table, pos, parent[m], m):
            return k
        c = links[0, m]
        while c >= 0:
            if not _senses(table, pos, m, c):
                return k
            c = links[1, c]
    return n_movers


@njit(cache=True)
def _all_agents(table, pos, exists):
    """A grid of every agent in the graph where it is now, with cells of the largest
    reach."""
    reach_max = 0.0
    for i in range(1, pos.shape[0]):
        reach_max = max(reach_max, table[i, RHO] * LIMIT)
    members = np.flatnonzero(exists)
    inv_cell = 1.0 / reach_max
    starts, items, mask = grid.build(pos, members, inv_cell)
    return starts, items, mask, inv_cell


@njit(cache=True)
def _repair(table, pos, parent, links, x, cells, target, exists):
    """Give follower ``x`` a new parent (:func:`_new_parent`); False when there is none."""
    p = _new_parent(table, pos, parent, x, cells, target, exists)
    if p < 0:
        return False
    _detach(x, parent, links)
    _attach(x, p, parent, links)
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
    :func:`certificate_repaired` and :func:`certificate_holds`."""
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
