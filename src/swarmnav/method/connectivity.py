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
    return leader_semi_connected_tree(table, pos, visited, queue, parent)


@njit(cache=True, inline="always")
def _senses(table, pos, j, i):
    """Whether follower ``i`` senses agent ``j`` (within the tolerance ``LIMIT``)."""
    dx = pos[j, 0] - pos[i, 0]
    dy = pos[j, 1] - pos[i, 1]
    dz = pos[j, 2] - pos[i, 2]
    reach = table[i, RHO] * LIMIT
    return dx * dx + dy * dy + dz * dz <= reach * reach


@njit(cache=True)
def certificate_holds(table, pos, parent):
    """Whether the spanning tree ``parent`` (agent -> the agent it senses, from
    :func:`leader_semi_connected_tree`; -1 for none) still proves leader semi-connectivity:
    every follower still senses its parent. O(n), with no grid; when it holds the graph is
    leader semi-connected, and when it does not, a search must decide."""
    for i in range(1, pos.shape[0]):
        j = parent[i]
        if j < 0 or not _senses(table, pos, j, i):
            return False
    return True


@njit(cache=True)
def leader_semi_connected_tree(table, pos, visited, queue, parent):
    """:func:`leader_semi_connected_grid`, also writing the search tree to ``parent``
    (int64 per agent: the agent each reached follower was reached from; -1 otherwise), a
    certificate for :func:`certificate_holds`."""
    parent[:] = -1
    reach_max = 0.0
    for i in range(1, pos.shape[0]):
        reach_max = max(reach_max, table[i, RHO] * LIMIT)
    inv_cell = 1.0 / reach_max
    members = np.arange(pos.shape[0])
    starts, items, mask = grid.build(pos, members, inv_cell)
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
                if _senses(table, pos, j, i):
                    visited[i] = True
                    parent[i] = j
                    queue[tail] = i
                    tail += 1
    return tail == pos.shape[0]
