"""A uniform spatial hash grid for neighbour queries in the compiled kernels.

Agents are hashed by their cell ``floor(x / cell)``; a query visits the 27 cells around a point,
so it sees every agent within ``cell`` of it (and some farther ones, which callers filter by
distance; and, where cells share a bucket, some twice). Building is O(m) for m agents; storage
is compressed rows (``starts``, ``items``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_P1, _P2, _P3 = 73856093, 19349663, 83492791


@njit(cache=True)
def bucket(ix, iy, iz, mask):
    """Hash bucket of integer cell ``(ix, iy, iz)``; ``mask + 1`` is the (power of 2) size."""
    return ((ix * _P1) ^ (iy * _P2) ^ (iz * _P3)) & mask


@njit(cache=True)
def cell_index(x, inv_cell):
    """Integer cell coordinate of ``x`` (m) for cells of size ``1 / inv_cell``."""
    return np.int64(math.floor(x * inv_cell))


@njit(cache=True)
def build(pos, members, inv_cell):
    """Grid of the agents ``members`` (indices into ``pos``, shape (m, 3) in m).

    Returns ``(starts, items, mask)``: the agents of bucket ``b`` are
    ``items[starts[b]:starts[b + 1]]``.
    """
    size = 16
    while size < 2 * len(members):
        size *= 2
    mask = size - 1
    starts = np.zeros(size + 1, dtype=np.int64)
    keys = np.empty(len(members), dtype=np.int64)
    for k in range(len(members)):
        m = members[k]
        b = bucket(
            cell_index(pos[m, 0], inv_cell),
            cell_index(pos[m, 1], inv_cell),
            cell_index(pos[m, 2], inv_cell),
            mask,
        )
        keys[k] = b
        starts[b + 1] += 1
    for b in range(size):
        starts[b + 1] += starts[b]
    fill = starts[:-1].copy()
    items = np.empty(len(members), dtype=np.int64)
    for k in range(len(members)):
        items[fill[keys[k]]] = members[k]
        fill[keys[k]] += 1
    return starts, items, mask


@njit(cache=True)
def build_keyed(pos, members, inv_cell):
    """:func:`build`, with each item's cell: returns ``(starts, items, mask, item_cells)``,
    ``item_cells[k]`` the integer cell of ``items[k]`` at ``pos``. A query that visits a cell
    takes only the items of that cell (:func:`neighbour_cell`), so it meets each agent once
    even where cells share a bucket, and meets it from the cell it was hashed in even after
    it has moved."""
    starts, items, mask = build(pos, members, inv_cell)
    item_cells = np.empty((len(items), 3), dtype=np.int64)
    for k in range(len(items)):
        m = items[k]
        for c in range(3):
            item_cells[k, c] = cell_index(pos[m, c], inv_cell)
    return starts, items, mask, item_cells


@njit(cache=True, inline="always")
def neighbour_cell(cx, cy, cz, q):
    """The ``q``-th (0..26) of the 27 cells around cell ``(cx, cy, cz)``."""
    return cx + q // 9 - 1, cy + (q // 3) % 3 - 1, cz + q % 3 - 1


@njit(cache=True)
def gather(pos, items):
    """``pos[items]`` (shape (m, 3)): the agents' positions in bucket order, so that a sweep
    of a bucket reads memory in order."""
    out = np.empty((len(items), 3))
    for k in range(len(items)):
        for c in range(3):
            out[k, c] = pos[items[k], c]
    return out


@njit(cache=True, inline="always")
def cell_of(x, y, z, inv_cell):
    """Integer cell ``(cx, cy, cz)`` of the point ``(x, y, z)`` (m)."""
    return cell_index(x, inv_cell), cell_index(y, inv_cell), cell_index(z, inv_cell)


@njit(cache=True, inline="always")
def neighbour_bucket(cx, cy, cz, q, mask):
    """Bucket of the ``q``-th (0..26) of the 27 cells around cell ``(cx, cy, cz)``. Two
    cells may share a bucket, so a query can meet an agent twice; callers allow for it."""
    return bucket(cx + q // 9 - 1, cy + (q // 3) % 3 - 1, cz + q % 3 - 1, mask)


@njit(cache=True)
def distinct_neighbour_buckets(cx, cy, cz, mask, out):
    """The distinct buckets of the 27 cells around cell ``(cx, cy, cz)``, written to
    ``out[:count]`` (an int64 array of 27); returns ``count``. Cells share a bucket when the
    table has fewer buckets than there are cells around, and a bucket visited twice would list
    its agents twice."""
    count = 0
    for q in range(27):
        b = neighbour_bucket(cx, cy, cz, q, mask)
        repeat = False
        for v in range(count):
            repeat = repeat or out[v] == b
        if not repeat:
            out[count] = b
            count += 1
    return count
