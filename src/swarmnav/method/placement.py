"""Initial placement: Assumption 1 checked, and valid placements generated from a seed.

Positions are ``(n + 1, 3)`` arrays in m: row 0 the leader, row ``i`` follower ``i``.
Assumption 1: for every follower ``i`` some other agent lies in its band
``rho''_i < |x_j - x_i| < rho'_i`` and none lies within ``rho''_i``; some follower has the
leader in its band. The initial sensing graph must also be leader semi-connected.

Assumption 1 does not ensure that every follower ever selects a target: a resting follower
selects only when a moving agent crosses its spheres, so a group of followers that have only
each other in their bands never moves (docs/method.md). :func:`band_unreachable` finds them:
the followers that cannot be reached from the leader along "is in the band of" links.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numba import njit

from ..util import grid
from ..util.errors import PlacementError
from .connectivity import leader_semi_connected_grid
from .parameters import INNER, OUTER, Follower, parameter_table


def agent_name(index: int) -> str:
    """``"the leader"`` for row 0, ``"follower i"`` otherwise."""
    return "the leader" if index == 0 else f"follower {index}"


def assumption1_problems(
    positions: np.ndarray, followers: Sequence[Follower], table: np.ndarray | None = None
) -> list[str]:
    """Every way the placement breaks Assumption 1 or initial leader semi-connectivity.

    An empty list means the placement is valid. Each entry names the follower and why.
    Neighbours come from a hash grid, so this is O(n) for a swarm of bounded density.
    ``table`` is the followers' :func:`parameter_table` when the caller has it already.
    """
    positions = _relative(positions)
    table = parameter_table(followers) if table is None else table
    inner, outer = table[:, INNER], table[:, OUTER]
    reach = float(outer[1:].max())
    in_band, leader_in_a_band, nearest_d, nearest = _bands(
        np.ascontiguousarray(positions), inner, outer, 1.0 / reach
    )
    problems = []
    far = np.flatnonzero(nearest < 0)
    if len(far) and len(positions) > 1:  # nobody within the largest outer radius: look farther
        nearest_d[far], nearest[far] = _nearest_beyond(positions, far)
    for i in range(1, len(positions)):
        j = int(nearest[i])
        if nearest_d[i] <= inner[i]:
            problems.append(
                f"follower {i}: {agent_name(j)} is within its inner_radius "
                f"({nearest_d[i]:.4g} m <= {inner[i]:g} m)"
            )
        if not in_band[i]:
            problems.append(
                f"follower {i}: no agent in its band {inner[i]:g} m < r < {outer[i]:g} m "
                f"(nearest is {agent_name(j)} at {nearest_d[i]:.4g} m)"
            )
    if not leader_in_a_band:
        problems.append("no follower has the leader in its band (inner_radius < r < outer_radius)")
    unreachable = _unreachable_from_leader(positions, table)
    if unreachable:
        listed = ", ".join(str(i) for i in unreachable[:20])
        more = f" and {len(unreachable) - 20} more" if len(unreachable) > 20 else ""
        who = "follower" if len(unreachable) == 1 else "followers"
        problems.append(
            f"{who} {listed}{more}: not reachable from the leader in the initial sensing graph"
        )
    return problems


def band_unreachable(
    positions: np.ndarray, followers: Sequence[Follower], table: np.ndarray | None = None
) -> list[int]:
    """The followers (numbers, ascending) that cannot be reached from the leader along
    "is in the band of" links: ``j -> i`` when ``rho''_i < |x_j - x_i| < rho'_i``.

    Only an agent in a follower's band can start it (by leaving the band as it moves), so a
    follower not reached this way may never select a target. O(n): a breadth-first search
    on a hash grid with cells of the largest ``rho'``.
    """
    positions = _relative(positions)
    table = parameter_table(followers) if table is None else table
    reached = _band_reached(
        np.ascontiguousarray(positions), table[:, INNER], table[:, OUTER], table[1:, OUTER].max()
    )
    return [int(i) for i in np.flatnonzero(~reached)]


def describe_unreachable(unreachable: Sequence[int], limit: int = 20) -> str:
    """One line naming the followers :func:`band_unreachable` found and why it matters."""
    listed = ", ".join(str(i) for i in unreachable[:limit])
    more = f" and {len(unreachable) - limit} more" if len(unreachable) > limit else ""
    who = "follower" if len(unreachable) == 1 else "followers"
    return (
        f"{who} {listed}{more}: cannot be reached from the leader through 'is in the band of' "
        "links, so may never select a target (the connectivity theorem does not apply)"
    )


def _relative(positions: np.ndarray) -> np.ndarray:
    """Positions relative to the leader (row 0), so that a translated placement is judged
    as the original is (absolute coordinates far from the origin round distances)."""
    positions = np.asarray(positions, dtype=float)
    return positions - positions[0]


@njit(cache=True)
def _bands(pos, inner, outer, inv_cell):
    """One sweep of a hash grid with cells of the largest ``rho'``: per agent, whether some
    other agent lies in its band ``rho'' < r < rho'``; whether the leader lies in a follower's
    band; and the nearest other agent within one cell size (distance, m, and index, the lowest
    on ties; ``inf`` and -1 when there is none). Agents are swept in bucket order, reading
    positions gathered in that order."""
    count = len(pos)
    starts, items, mask = grid.build(pos, np.arange(count), inv_cell)
    near = grid.gather(pos, items)
    reach2 = (1.0 / inv_cell) ** 2
    in_band = np.zeros(count, dtype=np.bool_)
    nearest_d = np.full(count, np.inf)
    nearest = np.full(count, -1, dtype=np.int64)
    leader_in_a_band = False
    seen = np.empty(27, dtype=np.int64)
    for a in range(count):
        i = items[a]
        xi, yi, zi = near[a, 0], near[a, 1], near[a, 2]
        cx, cy, cz = grid.cell_of(xi, yi, zi, inv_cell)
        for v in range(grid.distinct_neighbour_buckets(cx, cy, cz, mask, seen)):
            b = seen[v]
            for k in range(starts[b], starts[b + 1]):
                j = items[k]
                if j == i:
                    continue
                d2 = (near[k, 0] - xi) ** 2 + (near[k, 1] - yi) ** 2 + (near[k, 2] - zi) ** 2
                if d2 > reach2:
                    continue
                d = math.sqrt(d2)
                if d < nearest_d[i] or (d == nearest_d[i] and j < nearest[i]):
                    nearest_d[i], nearest[i] = d, j
                if i > 0 and inner[i] < d < outer[i]:
                    in_band[i] = True
                    leader_in_a_band = leader_in_a_band or j == 0
    return in_band, leader_in_a_band, nearest_d, nearest


@njit(cache=True)
def _band_reached(pos, inner, outer, reach):
    """Per agent, whether the leader reaches it along "is in the band of" links (a
    breadth-first search over a hash grid with cells of ``reach`` = the largest ``rho'``)."""
    count = len(pos)
    inv_cell = 1.0 / reach
    starts, items, mask = grid.build(pos, np.arange(count), inv_cell)
    near = grid.gather(pos, items)
    reached = np.zeros(count, dtype=np.bool_)
    reached[0] = True
    queue = np.empty(count, dtype=np.int64)
    queue[0] = 0
    head, tail = 0, 1
    seen = np.empty(27, dtype=np.int64)
    while head < tail:
        j = queue[head]
        head += 1
        cx, cy, cz = grid.cell_of(pos[j, 0], pos[j, 1], pos[j, 2], inv_cell)
        for v in range(grid.distinct_neighbour_buckets(cx, cy, cz, mask, seen)):
            b = seen[v]
            for k in range(starts[b], starts[b + 1]):
                i = items[k]
                if reached[i]:
                    continue
                d = math.sqrt(
                    (pos[j, 0] - near[k, 0]) ** 2
                    + (pos[j, 1] - near[k, 1]) ** 2
                    + (pos[j, 2] - near[k, 2]) ** 2
                )
                if inner[i] < d < outer[i]:
                    reached[i] = True
                    queue[tail] = i
                    tail += 1
    return reached


def _nearest_beyond(positions: np.ndarray, agents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) to, and index of, the nearest other agent of each of ``agents``."""
    from scipy.spatial import cKDTree  # only for agents with nobody within any outer radius

    d, idx = cKDTree(positions).query(positions[agents], k=2)
    self_first = idx[:, 0] == agents
    rows = np.arange(len(agents))
    column = np.where(self_first, 1, 0)
    return d[rows, column], idx[rows, column]


def check_placement(positions: np.ndarray, followers: Sequence[Follower]) -> None:
    """Raise :class:`PlacementError` listing every problem, if there is any."""
    problems = assumption1_problems(positions, followers)
    if problems:
        raise PlacementError(problems)


def generate_placement(
    followers: Sequence[Follower],
    leader_position: Sequence[float] = (0.0, 0.0, 0.0),
    seed: int = 0,
    tries: int = 30,
    planar: bool = False,
    table: np.ndarray | None = None,
) -> np.ndarray:
    """A random placement satisfying Assumption 1, reproducible from ``seed``; O(n).

    The swarm grows outward from the leader like Poisson-disk sampling: each follower in
    turn is put in its own band (a distance uniform in the middle 90 % of ``inner_radius`` ..
    ``outer_radius``, a uniformly random direction) around a random *active* agent, the
    leader for follower 1; a position is kept when no agent lies within the new follower's
    inner sphere and the new follower lies within no other follower's inner sphere (a hash
    grid finds the neighbours). An agent around which ``tries`` positions failed stops being
    active. Each follower senses the agent it was placed by, so the sensing graph is leader
    semi-connected by construction. With ``planar`` every follower lies in the leader's
    horizontal plane. ``table`` is the followers' :func:`parameter_table` when the caller
    has it already. Returns shape ``(n + 1, 3)``.
    """
    return placement_tree(followers, leader_position, seed, tries, planar, table)[0]


def placement_tree(
    followers: Sequence[Follower],
    leader_position: Sequence[float] = (0.0, 0.0, 0.0),
    seed: int = 0,
    tries: int = 30,
    planar: bool = False,
    table: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`generate_placement` and, per agent, the agent it was placed next to (its
    parent, in its band; -1 for the leader): a target tree the swarm could start from."""
    table = parameter_table(followers) if table is None else table
    leader = np.asarray(leader_position, dtype=float)
    positions, parents, failed = _grow(table, leader, seed, tries, planar)
    if failed >= 0:
        raise PlacementError([f"follower {failed}: no room left for it next to any agent"])
    return positions, parents


@njit(cache=True)
def _grow(table, leader, seed, tries, planar):
    np.random.seed(seed)
    n_agents = table.shape[0]
    pos = np.zeros((n_agents, 3))
    pos[0] = leader
    exclusion = np.zeros(n_agents)
    for i in range(1, n_agents):
        exclusion[i] = table[i, INNER] + 0.05 * (table[i, OUTER] - table[i, INNER])
    inv_cell = 1.0 / max(exclusion.max(), 1e-9)
    size = 16
    while size < 2 * n_agents:
        size *= 2
    heads = np.full(size, -1, dtype=np.int64)
    after = np.full(n_agents, -1, dtype=np.int64)
    parents = np.full(n_agents, -1, dtype=np.int64)
    _insert(pos, 0, inv_cell, size - 1, heads, after)
    active = np.zeros(n_agents, dtype=np.int64)
    n_active = 1
    for i in range(1, n_agents):
        margin = 0.05 * (table[i, OUTER] - table[i, INNER])
        placed = False
        while n_active > 0 and not placed:
            slot = np.random.randint(0, n_active)
            parent = active[slot]
            for _ in range(tries):
                gx, gy = np.random.standard_normal(), np.random.standard_normal()
                gz = 0.0 if planar else np.random.standard_normal()
                norm = math.sqrt(gx * gx + gy * gy + gz * gz)
                if norm == 0.0:
                    continue
                radius = np.random.uniform(table[i, INNER] + margin, table[i, OUTER] - margin)
                pos[i, 0] = pos[parent, 0] + radius * gx / norm
                pos[i, 1] = pos[parent, 1] + radius * gy / norm
                pos[i, 2] = pos[parent, 2] + radius * gz / norm
                if _fits(pos, i, exclusion, inv_cell, size - 1, heads, after):
                    placed = True
                    break
            if not placed:
                n_active -= 1
                active[slot] = active[n_active]
        if not placed:
            return pos, parents, i
        parents[i] = parent
        _insert(pos, i, inv_cell, size - 1, heads, after)
        active[n_active] = i
        n_active += 1
    return pos, parents, -1


@njit(cache=True)
def _insert(pos, i, inv_cell, mask, heads, after):
    b = grid.bucket(
        grid.cell_index(pos[i, 0], inv_cell),
        grid.cell_index(pos[i, 1], inv_cell),
        grid.cell_index(pos[i, 2], inv_cell),
        mask,
    )
    after[i] = heads[b]
    heads[b] = i


NEAR_FIRST = np.array(
    sorted(itertools.product((-1, 0, 1), repeat=3), key=lambda o: sum(map(abs, o))),
    dtype=np.int64,
)
"""The 27 cell offsets around a cell, its own first, then faces, edges and corners: a
placement that fails mostly fails on a near neighbour, found first this way."""


@njit(cache=True)
def _fits(pos, i, exclusion, inv_cell, mask, heads, after):
    """Whether follower ``i`` at ``pos[i]`` has no agent in its inner sphere and sits in
    no placed follower's (both widened by the margin). A conflict lies within the cell size
    (the largest such sphere), so cells farther than that from ``pos[i]`` are skipped."""
    cx, cy, cz = grid.cell_of(pos[i, 0], pos[i, 1], pos[i, 2], inv_cell)
    fx = pos[i, 0] * inv_cell - cx
    fy = pos[i, 1] * inv_cell - cy
    fz = pos[i, 2] * inv_cell - cz
    for q in range(27):
        ox, oy, oz = NEAR_FIRST[q, 0], NEAR_FIRST[q, 1], NEAR_FIRST[q, 2]
        if _cell_gap(fx, ox) + _cell_gap(fy, oy) + _cell_gap(fz, oz) > 1.0 + 1e-6:
            continue
        j = heads[grid.bucket(cx + ox, cy + oy, cz + oz, mask)]
        while j >= 0:
            dx = pos[i, 0] - pos[j, 0]
            dy = pos[i, 1] - pos[j, 1]
            dz = pos[i, 2] - pos[j, 2]
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            if d <= exclusion[i] or (j > 0 and d <= exclusion[j]):
                return False
            j = after[j]
    return True


@njit(cache=True, inline="always")
def _cell_gap(fraction, offset):
    """Squared distance, in cell sizes, from a point at ``fraction`` (0..1) across its cell
    to the neighbouring cell at ``offset`` (-1, 0 or 1) along one axis."""
    if offset == 0:
        return 0.0
    gap = fraction if offset < 0 else 1.0 - fraction
    return gap * gap


def _unreachable_from_leader(positions: np.ndarray, table: np.ndarray) -> list[int]:
    visited = np.zeros(len(positions), dtype=np.bool_)
    queue = np.zeros(len(positions), dtype=np.int64)
    leader_semi_connected_grid(table, positions, visited, queue)
    return [int(i) for i in np.flatnonzero(~visited)]
