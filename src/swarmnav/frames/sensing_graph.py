"""The mutual sensing graph of one frame, its components and its closest pair, in one pass.

Agents are hashed into the grid of :mod:`swarmnav.util.grid` with cells as large as the largest
sensing radius, so every link (at most that long) is between agents of neighbouring cells: a
frame costs O(n) for a swarm of bounded density, never O(n^2). The pass gives the graph as
compressed rows with sorted columns (so the same graph always gives the same arrays), its
connected components (union-find) and the smallest distance between two agents found within
one cell size; the caller looks farther only when none is that close.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..util import grid


def mutual_graph(
    positions: np.ndarray, sensing_radius: np.ndarray, links: bool = True
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """``(indptr, indices, components, closest)`` of the mutual sensing graph.

    ``positions`` (m, (N, 3)), ``sensing_radius`` (``rho``, m, (N,); row 0, the leader's, is
    ignored: the leader is linked to every follower that senses it). ``indptr``/``indices``
    are the symmetric adjacency's compressed rows (columns sorted), ``components`` the number
    of connected components, ``closest`` the smallest distance (m) between two agents, or
    ``inf`` when no two are within the largest sensing radius of each other. With
    ``links=False`` the graph itself is not kept (``indptr`` and ``indices`` come back empty).
    """
    pos = np.ascontiguousarray(positions, dtype=float)
    rho = np.array(sensing_radius, dtype=float)
    rho[0] = math.inf
    reach = float(np.max(rho[1:])) if len(rho) > 1 else 1.0
    if not (math.isfinite(reach) and reach > 0.0):
        raise ValueError("sensing radii must be positive and finite")
    return _mutual_graph(pos, rho, 1.0 / reach, links)


@njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def _mutual_graph(pos, rho, inv_cell, keep):
    count = len(pos)
    members = np.arange(count)
    starts, items, mask = grid.build(pos, members, inv_cell)
    reach2 = (1.0 / inv_cell) ** 2
    first = np.empty(count * 8 if keep else 0, dtype=np.int64)
    second = np.empty(count * 8 if keep else 0, dtype=np.int64)
    links = 0
    parent = np.arange(count)
    closest2 = np.inf
    seen = np.empty(27, dtype=np.int64)
    for i in range(count):
        cx, cy, cz = grid.cell_of(pos[i, 0], pos[i, 1], pos[i, 2], inv_cell)
        for v in range(grid.distinct_neighbour_buckets(cx, cy, cz, mask, seen)):
            b = seen[v]
            for k in range(starts[b], starts[b + 1]):
                j = items[k]
                if j <= i:
                    continue
                dx = pos[j, 0] - pos[i, 0]
                dy = pos[j, 1] - pos[i, 1]
                dz = pos[j, 2] - pos[i, 2]
                d2 = dx * dx + dy * dy + dz * dz
                if d2 > reach2:
                    continue
                closest2 = min(closest2, d2)
                d = math.sqrt(d2)
                if d > rho[i] or d > rho[j]:
                    continue
                if keep:
                    if links == len(first):
                        first = np.concatenate((first, np.empty(len(first), dtype=np.int64)))
                        second = np.concatenate((second, np.empty(len(second), dtype=np.int64)))
                    first[links] = i
                    second[links] = j
                    links += 1
                a, c = _find(parent, i), _find(parent, j)
                if a != c:
                    parent[max(a, c)] = min(a, c)
    components = 0
    for i in range(count):
        if _find(parent, i) == i:
            components += 1
    if not keep:
        return np.zeros(0, dtype=np.int64), first, components, math.sqrt(closest2)
    indptr, indices = _compressed_rows(first[:links], second[:links], count)
    return indptr, indices, components, math.sqrt(closest2)


@njit(cache=True)
def _compressed_rows(first, second, count):
    """Symmetric compressed rows, columns sorted, of the undirected links ``first - second``."""
    indptr = np.zeros(count + 1, dtype=np.int64)
    for k in range(len(first)):
        indptr[first[k] + 1] += 1
        indptr[second[k] + 1] += 1
    for i in range(count):
        indptr[i + 1] += indptr[i]
    fill = indptr[:-1].copy()
    indices = np.empty(2 * len(first), dtype=np.int64)
    for k in range(len(first)):
        indices[fill[first[k]]] = second[k]
        fill[first[k]] += 1
        indices[fill[second[k]]] = first[k]
        fill[second[k]] += 1
    for i in range(count):
        indices[indptr[i] : indptr[i + 1]].sort()
    return indptr, indices
