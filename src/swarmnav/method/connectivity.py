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
                dx = pos[j, 0] - pos[i, 0]
                dy = pos[j, 1] - pos[i, 1]
                dz = pos[j, 2] - pos[i, 2]
                reach = table[i, RHO] * LIMIT
                if dx * dx + dy * dy + dz * dz <= reach * reach:
                    visited[i] = True
                    queue[tail] = i
                    tail += 1
    return tail == pos.shape[0]
