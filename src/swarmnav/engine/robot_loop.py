"""The compiled time loop of imperfect robots (:mod:`swarmnav.method.imperfections`).

Used instead of :mod:`.loop` when a scenario models any imperfection. Per step ``s`` (time
``s * dt``):

1. the true positions are kept in a ring of past steps (the sensing delay reads from it);
   faults due at ``s`` take effect;
2. at a control tick (every ``tick_steps`` steps, tick ``k = s / tick_steps``) every follower
   senses, from the positions ``delay`` steps old, the agents within its sensing radius that it
   does not miss (each displacement with its Gaussian noise; draws from
   :mod:`swarmnav.method.sensing_noise`). A resting follower selects the first agent whose
   sensed displacement crossed its sphere ``rho'`` or ``rho''`` between ticks ``k - 1`` and
   ``k`` (ties ranked as in :mod:`.loop`); a follower with a target evaluates the law on its
   sensed displacement, or, when it does not sense its target, stops or holds (steers on the
   last sensed displacement moved by its own motion since) for ``lost_timeout``. The command
   is held until the next tick;
3. every follower's actual velocity follows its command through the actuation model, its
   acceleration limited to ``max_accel``, and it moves by explicit Euler on that velocity;
4. the monitors: distance on the true positions, speed and acceleration on the actual velocity
   and on the command, and leader semi-connectivity among the agents that exist.

Everything per follower is data-parallel over followers (``prange``) and every random draw is
a function of (seed, tick, follower, agent), so a run gives bitwise the same result whatever
the number of threads. With no imperfection it computes what :mod:`.loop` computes (a test
holds them together).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..method.avoidance_compiled import safe_command
from ..method.connectivity import certificate_repaired, leader_semi_connected_tree, link_tree
from ..method.guarantees import ACCEL, DISTANCE, LIMIT, SPEED, VIOLATION_TOLERANCE
from ..method.imperfections import (
    ACTUATION_IDEAL,
    ACTUATION_SECOND_ORDER,
    FAULT_STOP,
    FAULT_VANISH,
    LOST_HOLD,
)
from ..method.law_compiled import law_row
from ..method.leader import leader_velocity
from ..method.parameters import INNER, MIN, OUTER, RHO, A
from ..method.selection_compiled import NO_TARGET, TIE_TOLERANCE, crossing_fraction, tie_key
from ..method.sensing_noise import is_quiet, missed, noisy, quiet_threshold
from ..util import grid
from . import avoidance
from .avoidance import (
    ACTIVE,
    ACTIVE_TIME,
    FIRST_ACTIVE,
    MAX_CHANGE,
    RADIUS,
    REACH,
    WAS_ACTIVE,
    clear_of,
    existing_agents,
    largest_step,
    moving_followers,
    separation_moved,
)
from .avoidance import DISTANCE as DISTANCE_AT
from .avoidance import SPEED as SPEED_BOUND
from .loop import GAP_SAFETY, compiled_variant, record_parallel, record_serial

LIMIT2 = LIMIT * LIMIT
SHORTCUTS = True
"""Whether pairs that cannot cross are skipped: a pair with a mover until the mover has
travelled its budget, and a pair whose noise is certainly too small. Without them (the
variant :data:`advance_exhaustive` that tests hold them to) every candidate pair is drawn
in full at every tick."""
PAIRS = 16
"""Resting followers kept per mover, with the travel after which each must be tested."""
NOISE_REACH = 14.0
"""Noise deviations beyond the sensing radius within which an agent may still be sensed
(8 per component, times sqrt(3))."""
AVOID_SHORTCUTS = True
"""Whether, with ``[avoidance]``, the agents' grid is kept while no agent has moved more than
its slack since it was built, and the separation monitors look only at what the last step's
movers changed (:func:`.avoidance.separation_moved`). Without them
(:data:`advance_exhaustive`) the grid is built and every agent monitored at every step."""
GRID_SLACK = 1.5
"""With ``[avoidance]``, the agents' grid is built with cells this many times what the
queries of the step need, and kept until the agents have moved the difference."""


@njit(cache=True, inline="always")
def _sensed(hist, s, delay, i, j):
    """True displacement ``x_j - x_i`` (m) as it was ``delay`` steps before step ``s``
    (before t = 0, the initial one)."""
    row = max(0, s - delay) % hist.shape[0]
    return (
        hist[row, j, 0] - hist[row, i, 0],
        hist[row, j, 1] - hist[row, i, 1],
        hist[row, j, 2] - hist[row, i, 2],
    )


@njit(cache=True, inline="always")
def _detects(table, sensing, hist, s, i, j, tick, exists):
    """Whether follower ``i`` senses agent ``j`` at tick ``tick`` (step ``s``), and the
    displacement it senses (delayed, noisy): ``j`` exists, is not missed, and its sensed
    displacement is within ``i``'s sensing radius (``LIMIT`` tolerance)."""
    noise, delay, dropout, seed = sensing[0][i], sensing[1][i], sensing[2], sensing[3]
    if not exists[j] or missed(seed, tick, i, j, dropout):
        return False, 0.0, 0.0, 0.0
    dx, dy, dz = _sensed(hist, s, delay, i, j)
    sx, sy, sz = noisy(seed, tick, i, j, dx, dy, dz, noise)
    reach = table[i, RHO] * LIMIT
    return sx * sx + sy * sy + sz * sz <= reach * reach, sx, sy, sz


@njit(cache=True, inline="always")
def _crossing_slack(table, i, d0x, d0y, d0z, d1x, d1y, d1z):
    """How far (m) the sensed displacements may lie from the true ones ``d0`` and ``d1``
    while no crossing of sphere ``rho'`` or ``rho''`` of follower ``i`` between them can be
    sensed (negative when the true ones may cross).

    The true segment's distance from ``i`` lies between ``low = min(|d0|, |d1|) - |d1 -
    d0|`` and ``high = max(|d0|, |d1|)``; a sensed segment whose ends are each within ``b``
    of the true ones lies between ``low - b`` and ``high + b``. It can cross a sphere of
    radius ``R`` only if ``R`` lies in that range, and it is sensed only if ``low - b <=
    rho``."""
    r0 = math.sqrt(d0x * d0x + d0y * d0y + d0z * d0z)
    r1 = math.sqrt(d1x * d1x + d1y * d1y + d1z * d1z)
    step = math.sqrt((d1x - d0x) ** 2 + (d1y - d0y) ** 2 + (d1z - d0z) ** 2)
    low, high = min(r0, r1) - step, max(r0, r1)
    outer, inner = table[i, OUTER], table[i, INNER]
    spheres = min(max(low - outer, outer - high), max(low - inner, inner - high))
    return max(low - table[i, RHO], spheres)


@njit(cache=True, inline="always")
def _crossing(table, sensing, hist, s, tick_steps, i, j, tick):
    """When (fraction of the tick interval) follower ``i`` sensed agent ``j`` cross its sphere
    ``rho'`` or ``rho''`` between ticks ``tick - 1`` and ``tick``; inf if it did not, or if
    ``j`` was not sensed at both ticks."""
    noise, delay, dropout, seed = sensing[0][i], sensing[1][i], sensing[2], sensing[3]
    rho = table[i, RHO]
    if missed(seed, tick, i, j, dropout) or missed(seed, tick - 1, i, j, dropout):
        return math.inf
    d1x, d1y, d1z = _sensed(hist, s, delay, i, j)
    d0x, d0y, d0z = _sensed(hist, s - tick_steps, delay, i, j)
    slack = _crossing_slack(table, i, d0x, d0y, d0z, d1x, d1y, d1z)
    if NOISE_REACH * noise < slack:
        return math.inf
    if SHORTCUTS and noise > 0.0 and slack > GAP_SAFETY:
        quiet = quiet_threshold(slack - GAP_SAFETY, noise)
        if is_quiet(seed, tick, i, j, quiet) and is_quiet(seed, tick - 1, i, j, quiet):
            return math.inf
    d1x, d1y, d1z = noisy(seed, tick, i, j, d1x, d1y, d1z, noise)
    if d1x * d1x + d1y * d1y + d1z * d1z > rho * rho:
        return math.inf
    d0x, d0y, d0z = noisy(seed, tick - 1, i, j, d0x, d0y, d0z, noise)
    return _sensed_crossing(table, i, d0x, d0y, d0z, d1x, d1y, d1z)


@njit(cache=True, inline="always")
def _sensed_crossing(table, i, d0x, d0y, d0z, d1x, d1y, d1z):
    """When (fraction of the tick interval) the sensed displacements ``d0`` (tick ``k - 1``)
    and ``d1`` (tick ``k``) cross sphere ``rho'`` or ``rho''`` of follower ``i``; inf if they
    do not, or if either lies beyond ``rho`` (not sensed)."""
    rho2 = table[i, RHO] * table[i, RHO]
    if d1x * d1x + d1y * d1y + d1z * d1z > rho2 or d0x * d0x + d0y * d0y + d0z * d0z > rho2:
        return math.inf
    return min(
        crossing_fraction(d0x, d0y, d0z, d1x, d1y, d1z, table[i, OUTER]),
        crossing_fraction(d0x, d0y, d0z, d1x, d1y, d1z, table[i, INNER]),
    )


@njit(cache=True, inline="always")
def _offer(seed, i, j, tau, chosen):
    """Offer agent ``j``, sensed crossing at ``tau``, to resting follower ``i``: the earliest
    crossing wins, crossings within :data:`TIE_TOLERANCE` of it are ranked by
    :func:`tie_key` (offering the same pair twice changes nothing). ``chosen`` is ``(agent,
    fraction, key, choosers, count)``: three arrays per follower, and the followers offered
    an agent since the choices were last forgotten (:func:`forget_choices`), the first
    ``count[0]`` of ``choosers``."""
    best, best_tau, best_key, choosers, count = chosen
    if tau == math.inf or tau > best_tau[i] + TIE_TOLERANCE:
        return
    key = tie_key(seed, i, j)
    if tau < best_tau[i] - TIE_TOLERANCE or best[i] == NO_TARGET or key < best_key[i]:
        if best[i] == NO_TARGET:
            choosers[count[0]] = i
            count[0] += 1
        best[i], best_tau[i], best_key[i] = j, min(tau, best_tau[i]), key


@njit(cache=True)
def forget_choices(chosen):
    """No follower has been offered an agent (``chosen`` as for :func:`_offer`)."""
    best, best_tau, _, choosers, count = chosen
    for k in range(count[0]):
        best[choosers[k]], best_tau[choosers[k]] = NO_TARGET, math.inf
    count[0] = 0


@njit(cache=True, inline="always")
def _consider(table, sensing, hist, s, tick_steps, tick, i, j, chosen):
    """Offer agent ``j`` to resting follower ``i`` (:func:`_offer`) if ``i`` sensed it cross
    a sphere between the last two ticks (:func:`_crossing`)."""
    tau = _crossing(table, sensing, hist, s, tick_steps, i, j, tick)
    _offer(sensing[3], i, j, tau, chosen)


@njit(cache=True, inline="always")
def _sphere_gap(table, sensing, hist, s, i, j):
    """How far (m) the displacement of agent ``j`` that follower ``i`` senses at step ``s``
    (delayed, before noise) lies from ``i``'s spheres ``rho'`` and ``rho''``, less the reach
    of its noise: ``j`` must travel at least this far before ``i`` can sense it cross one."""
    dx, dy, dz = _sensed(hist, s, sensing[1][i], i, j)
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    gap = min(abs(r - table[i, OUTER]), abs(r - table[i, INNER]))
    return gap - NOISE_REACH * sensing[0][i]


@njit(cache=True)
def select_all(
    table,
    sensing,
    hist,
    s,
    tick_steps,
    tick,
    pos,
    target,
    exists,
    halted,
    inv_cell,
    near,
    best,
    budget,
    movers,
):
    """What every resting follower selects at tick ``tick`` (step ``s``): ``best`` is
    ``(agent, crossing fraction of the tick interval, key, ...)`` (:func:`_offer`), agent
    ``NO_TARGET`` where nothing crossed.

    Candidates are the moving agents (``movers``: :func:`_movers`) near the follower, tested
    from the movers' side as in :mod:`.loop`, and the agents at rest whose distance lies
    within reach of the noise of one of its spheres (``near``: rows of
    :func:`near_spheres`); no other agent's sensed displacement can cross a sphere. No
    follower may have been offered an agent before (:func:`forget_choices`). ``near``
    also holds, per pair, ``quiet_tick`` (the last tick at which its noise was certainly too
    small to cross a sphere), ``sensed_tick`` and ``sensed`` (the last tick at which its
    displacement was drawn, and that displacement): a pair is drawn in full only when the
    noise at this tick or the one before may be large enough.

    A pair (resting follower ``i``, mover ``j``) is tested again only once ``j`` has
    travelled, in the delayed positions any follower senses, the distance (less the noise's
    reach) from its sensed displacement to ``i``'s nearest sphere: ``budget`` is ``(path,
    pairs, least delay, most delay, floor, scratch)``, with ``path`` the ring of each agent's
    path length (m) up to each step, ``floor`` the least distance (m) to a sphere of a
    follower beyond the grid's 27 cells and ``scratch`` an int64 array of one per agent.
    ``pairs`` is ``(partner, due, count, renew)``: for each
    mover, up to :data:`PAIRS` resting followers (those nearest a sphere) and the path length
    of the mover at which each pair is due, and the path length at which every follower in
    the 27 cells (1 / ``inv_cell``, see :func:`sensing_cell`) is tested and the pairs
    renewed."""
    seed = sensing[3]
    path, pairs, least_delay, most_delay, floor, due_movers = budget
    _, due, count, renew = pairs
    ring = path.shape[0]
    renewing = 0  # movers due for renewal, listed in due_movers
    for m in range(len(movers)):
        j = movers[m]
        now = path[max(0, s - least_delay) % ring, j]
        if SHORTCUTS and now < renew[j]:
            if _first_due(due, count[j], j, now) < count[j]:
                oldest = path[max(0, s - most_delay) % ring, j]
                _test_due_pairs(table, sensing, hist, s, tick_steps, tick, target, exists,
                                halted, j, now, oldest, pairs, best)  # fmt: skip
        else:
            due_movers[renewing] = j
            renewing += 1
    if renewing > 0:
        grid_arrays = grid.build(pos, _resting_members(target, exists, halted), inv_cell)
        for m in range(renewing):
            j = due_movers[m]
            oldest = path[max(0, s - most_delay) % ring, j]
            _renew_pairs(table, sensing, hist, s, tick_steps, tick, pos, j, oldest, floor,
                         grid_arrays, inv_cell, pairs, best)  # fmt: skip
    noise, dropout = sensing[0], sensing[2]
    near_starts, near_items, thresholds, quiet_tick, sensed_tick, sensed = near
    followers = pos.shape[0] if len(near_items) > 0 else 1  # else no pair lies near a sphere
    for i in range(1, followers):
        if near_starts[i] == near_starts[i + 1] or target[i] != NO_TARGET or halted[i]:
            continue
        if not exists[i]:
            continue
        for k in range(near_starts[i], near_starts[i + 1]):
            j = near_items[k]
            if target[j] != NO_TARGET or halted[j] or not exists[j]:
                continue  # a mover: tested from its side
            if not SHORTCUTS:
                _consider(table, sensing, hist, s, tick_steps, tick, i, j, best)
                continue
            # skipped while the noise is too small to cross at this tick and the one before
            if is_quiet(seed, tick, i, j, thresholds[k]):
                quiet_before = quiet_tick[k] == tick - 1 or (
                    quiet_tick[k] < tick - 1
                    and sensed_tick[k] < tick - 1
                    and is_quiet(seed, tick - 1, i, j, thresholds[k])
                )
                quiet_tick[k] = tick
                if quiet_before:
                    continue
            if missed(seed, tick, i, j, dropout) or missed(seed, tick - 1, i, j, dropout):
                continue
            # both rest: the true displacement is the same at every tick
            dx, dy, dz = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], pos[j, 2] - pos[i, 2]
            if sensed_tick[k] == tick - 1:
                d0x, d0y, d0z = sensed[k, 0], sensed[k, 1], sensed[k, 2]
            else:
                d0x, d0y, d0z = noisy(seed, tick - 1, i, j, dx, dy, dz, noise[i])
            d1x, d1y, d1z = noisy(seed, tick, i, j, dx, dy, dz, noise[i])
            sensed[k, 0], sensed[k, 1], sensed[k, 2] = d1x, d1y, d1z
            sensed_tick[k] = tick
            tau = _sensed_crossing(table, i, d0x, d0y, d0z, d1x, d1y, d1z)
            _offer(seed, i, j, tau, best)


@njit(cache=True, inline="always")
def _first_due(due, count, j, now):
    """The first of the ``count`` pairs of mover ``j`` that is due at its path length
    ``now`` (``count`` if none): the test of a pair costs the counting of references of
    every array it takes, most movers have none due, and this takes one."""
    for e in range(count):
        if now >= due[j, e]:
            return e
    return count


@njit(cache=True, inline="always")
def _test_due_pairs(
    table, sensing, hist, s, tick_steps, tick, target, exists, halted, j, now, oldest, pairs,
    best,
):  # fmt: skip
    """Test mover ``j`` against the resting followers of its pairs that are due (its path
    length ``now`` has reached theirs), and set when each is due next (from ``oldest``, its
    path length at the oldest delayed step sensed now); a follower no longer resting is never
    due again."""
    partner, due, count, _ = pairs
    for e in range(count[j]):
        if now < due[j, e]:
            continue
        i = partner[j, e]
        if target[i] != NO_TARGET or not exists[i] or halted[i]:
            due[j, e] = math.inf
            continue
        _consider(table, sensing, hist, s, tick_steps, tick, i, j, best)
        due[j, e] = oldest + _sphere_gap(table, sensing, hist, s, i, j) - GAP_SAFETY


@njit(cache=True, inline="always")
def _renew_pairs(
    table, sensing, hist, s, tick_steps, tick, pos, j, oldest, floor, grid_arrays, inv_cell,
    pairs, best,
):  # fmt: skip
    """Test mover ``j`` against every resting follower in the 27 cells around it, keep the
    :data:`PAIRS` nearest a sphere as its pairs, and set the path length at which the others
    (and those beyond the cells, ``floor`` m away at least) must be tested again."""
    starts, items, mask = grid_arrays
    partner, due, count, renew = pairs
    horizon = floor
    count[j] = 0
    cx, cy, cz = grid.cell_of(pos[j, 0], pos[j, 1], pos[j, 2], inv_cell)
    for q in range(27):
        b = grid.neighbour_bucket(cx, cy, cz, q, mask)
        for k in range(starts[b], starts[b + 1]):
            i = items[k]
            _consider(table, sensing, hist, s, tick_steps, tick, i, j, best)
            gap = _sphere_gap(table, sensing, hist, s, i, j)
            if gap >= horizon:
                continue
            if count[j] == PAIRS:  # drop the pair farthest from a sphere
                far = 0
                for e in range(1, PAIRS):
                    if due[j, e] > due[j, far]:
                        far = e
                far_gap = due[j, far] - oldest + GAP_SAFETY
                if gap >= far_gap:
                    horizon = min(horizon, gap)
                    continue
                horizon = min(horizon, far_gap)
                partner[j, far], due[j, far] = i, oldest + gap - GAP_SAFETY
            else:
                partner[j, count[j]], due[j, count[j]] = i, oldest + gap - GAP_SAFETY
                count[j] += 1
    renew[j] = oldest + horizon - GAP_SAFETY


@njit(cache=True, inline="always")
def path_step(hist, path, s, j):
    """Agent ``j``'s path length (m) up to step (or tick) ``s``, into the ring ``path``, from
    its positions at ``s - 1`` and ``s`` in the ring ``hist``; returns the step's length (m)."""
    ring, h_len = path.shape[0], hist.shape[0]
    if s == 0:
        path[0, j] = 0.0
        return 0.0
    now, before = s % h_len, (s - 1) % h_len
    step = math.sqrt(
        (hist[now, j, 0] - hist[before, j, 0]) ** 2
        + (hist[now, j, 1] - hist[before, j, 1]) ** 2
        + (hist[now, j, 2] - hist[before, j, 2]) ** 2
    )
    path[s % ring, j] = path[(s - 1) % ring, j] + step
    return step


@njit(cache=True)
def _add_paths(hist, path, s, movers):
    """The path length (m) up to step ``s`` of each agent in ``movers`` (:func:`path_step`);
    the other agents have not moved, and their path stays 0."""
    for m in range(len(movers)):
        path_step(hist, path, s, movers[m])


@njit(cache=True)
def near_spheres(table, pos, target, noise):
    """For every follower at rest, the other agents at rest whose distance to it is within
    :data:`NOISE_REACH` noise deviations of its sphere ``rho'`` or ``rho''``: the only agents
    at rest whose sensed displacement can cross them. Compressed rows ``(starts, items,
    thresholds)``, with each pair's :func:`swarmnav.method.sensing_noise.quiet_threshold`
    for the noise that cannot make it cross (while both rest); O(n) on a grid. With no noise
    there are none."""
    n_agents = pos.shape[0]
    reach = np.empty(n_agents)
    rho_max, widest = 0.0, 0.0
    for i in range(1, n_agents):
        reach[i] = NOISE_REACH * noise[i]
        rho_max = max(rho_max, table[i, RHO])
        widest = max(widest, reach[i])
    starts = np.zeros(n_agents + 1, dtype=np.int64)
    if widest == 0.0:
        return starts, np.empty(0, dtype=np.int64), np.empty(0)
    resting = np.empty(n_agents, dtype=np.int64)
    count = 0
    for i in range(1, n_agents):
        if target[i] == NO_TARGET:
            resting[count] = i
            count += 1
    inv_cell = 1.0 / (rho_max + widest)
    g_starts, g_items, mask = grid.build(pos, resting[:count], inv_cell)
    found = []
    buckets = np.empty(27, dtype=np.int64)
    for i in range(1, n_agents):
        starts[i + 1] = starts[i]
        if target[i] != NO_TARGET or reach[i] == 0.0:
            continue
        cx, cy, cz = grid.cell_of(pos[i, 0], pos[i, 1], pos[i, 2], inv_cell)
        for q in range(grid.distinct_neighbour_buckets(cx, cy, cz, mask, buckets)):
            for k in range(g_starts[buckets[q]], g_starts[buckets[q] + 1]):
                j = g_items[k]
                r = math.sqrt(
                    (pos[j, 0] - pos[i, 0]) ** 2
                    + (pos[j, 1] - pos[i, 1]) ** 2
                    + (pos[j, 2] - pos[i, 2]) ** 2
                )
                near = abs(r - table[i, OUTER]) < reach[i] or abs(r - table[i, INNER]) < reach[i]
                if j != i and near and r < table[i, RHO] + reach[i]:
                    found.append(j)
                    starts[i + 1] += 1
    items = np.empty(len(found), dtype=np.int64)
    thresholds = np.ones(len(found))  # a product of uniforms never exceeds 1: never quiet
    for i in range(1, n_agents):
        for k in range(starts[i], starts[i + 1]):
            j = items[k] = found[k]
            dx, dy, dz = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], pos[j, 2] - pos[i, 2]
            slack = _crossing_slack(table, i, dx, dy, dz, dx, dy, dz) - GAP_SAFETY
            if slack > 0.0:
                thresholds[k] = quiet_threshold(slack, noise[i])
    return starts, items, thresholds


@njit(cache=True)
def _resting_members(target, exists, halted):
    """The existing, working followers without a target."""
    members = np.empty(len(target), dtype=np.int64)
    count = 0
    for i in range(1, len(target)):
        if target[i] == NO_TARGET and exists[i] and not halted[i]:
            members[count] = i
            count += 1
    return members[:count]


@njit(cache=True)
def _with_selected(movers, chosen, target, moving):
    """``movers`` (in index order) and, merged in, the followers offered an agent in
    ``chosen`` (:func:`_offer`) that have a target now; they are marked in ``moving`` (when
    it has an entry per agent)."""
    choosers, count = chosen[3], chosen[4][0]
    selected = np.empty(count, dtype=np.int64)
    k = 0
    for c in range(count):
        i = choosers[c]
        if target[i] != NO_TARGET:
            selected[k] = i
            k += 1
            if i < len(moving):
                moving[i] = True
    selected = np.sort(selected[:k])
    merged = np.empty(len(movers) + k, dtype=np.int64)
    a = b = 0
    for o in range(len(merged)):
        if b == k or (a < len(movers) and movers[a] < selected[b]):
            merged[o], a = movers[a], a + 1
        else:
            merged[o], b = selected[b], b + 1
    return merged


@njit(cache=True)
def _movers(target, exists, halted):
    """The agents that may move: the leader, followers with a target, halted ones (their
    delayed positions still move for a while)."""
    count = 1
    for i in range(1, len(target)):
        count += exists[i] and (target[i] != NO_TARGET or halted[i])
    members = np.empty(count, dtype=np.int64)
    members[0] = 0
    k = 1
    for i in range(1, len(target)):
        if exists[i] and (target[i] != NO_TARGET or halted[i]):
            members[k] = i
            k += 1
    return members


def _tick(
    table,
    sensing,
    control,
    hist,
    s,
    t,
    target,
    t_select,
    u_prime,
    halted,
    exists,
    last_d,
    last_own,
    lost_since,
    lost_time,
    cmd,
    max_cmd_speed2,
    max_cmd_accel2,
    acting,
    avoid_on,
    moving,
    cells,
    avoid_params,
    obstacles,
    rows,
    follower_mon,
    flags,
    clearance,
):
    """Control tick at step ``s``: selection, the law or the lost-target behaviour, the
    safety filter when ``avoid_on`` (:func:`swarmnav.engine.avoidance.filter_follower`, its
    monitors into ``follower_mon`` and ``flags``; a follower whose ``clearance``,
    :func:`swarmnav.engine.avoidance.clear_of`, exceeds the grid's reach senses no agent),
    and the command monitors. ``acting`` is ``(chosen, chosen_tau, movers, choosers,
    n_choosers)``: what each follower at rest chose (:func:`select_all`), and the followers
    the tick looks at, those of ``movers`` (which may move) and the first ``n_choosers`` of
    ``choosers`` (at rest, offered an agent); every other follower is at rest and stays,
    its command 0. ``sensing`` is ``(noise per agent, delay per agent
    in steps, dropout, seed)``, ``control`` ``(tick_steps, dt, bound, lost_mode,
    lost_timeout)``. Arrays that are written come one by one, not in a tuple (see
    :func:`swarmnav.engine.loop._follower_step`). Returns how many selected a target."""
    tick_steps, dt, bound, lost_mode, lost_timeout = control
    h_len = hist.shape[0]
    tick = s // tick_steps
    period = tick_steps * dt
    inv_bound2 = 1.0 / (bound * bound)
    current = hist[s % h_len]
    selected = 0
    chosen, chosen_tau, movers, choosers, n_choosers = acting
    clear, clear_at, closing = clearance
    reach = cells[4] + GAP_SAFETY
    n_movers = len(movers)
    for m in prange(n_movers + n_choosers):
        i = movers[m] if m < n_movers else choosers[m - n_movers]
        if i == 0 or not exists[i] or halted[i]:
            continue
        if target[i] == NO_TARGET and (tick < 1 or chosen[i] == NO_TARGET):
            continue  # at rest, and stays: its command stays 0
        if target[i] == NO_TARGET and tick >= 1 and chosen[i] != NO_TARGET:
            target[i] = chosen[i]
            t_select[i] = (tick - 1) * period + chosen_tau[i] * period
            selected += 1
        j = target[i]
        vx = vy = vz = 0.0
        if j != NO_TARGET:
            seen, dx, dy, dz = _detects(table, sensing, hist, s, i, j, tick, exists)
            px, py, pz = hist[s % h_len, i, 0], hist[s % h_len, i, 1], hist[s % h_len, i, 2]
            if seen:
                lost_since[i] = math.inf
                last_d[i, 0], last_d[i, 1], last_d[i, 2] = dx, dy, dz
                last_own[i, 0], last_own[i, 1], last_own[i, 2] = px, py, pz
            else:
                lost_since[i] = min(lost_since[i], t)
                lost_time[i] += period
                if lost_mode == LOST_HOLD and t - lost_since[i] < lost_timeout:
                    seen = True
                    dx = last_d[i, 0] - (px - last_own[i, 0])
                    dy = last_d[i, 1] - (py - last_own[i, 1])
                    dz = last_d[i, 2] - (pz - last_own[i, 2])
            if seen:
                vx, vy, vz, new_u_prime, _, _ = law_row(table, i, dx, dy, dz, u_prime[i])
                u_prime[i] = new_u_prime
            if avoid_on:
                sense_agents = clear_of(clear[i], clear_at[i], closing[0]) <= reach
                if sense_agents or len(obstacles) > 0:
                    wx, wy, wz, on = filter_follower(
                        table, sensing, hist, s, tick, tick_steps, dt, i, vx, vy, vz, current,
                        exists, moving, cells, avoid_params, obstacles, rows[i], sense_agents,
                    )  # fmt: skip
                else:  # the filter with nothing sensed, without passing it a dozen arrays
                    wx, wy, wz, on = safe_command(vx, vy, vz, rows[i], 0, avoid_params[SPEED_BOUND])
                flags[i, WAS_ACTIVE] = flags[i, ACTIVE]
                flags[i, ACTIVE] = on
                if on:
                    change = math.sqrt((wx - vx) ** 2 + (wy - vy) ** 2 + (wz - vz) ** 2)
                    follower_mon[i, MAX_CHANGE] = max(follower_mon[i, MAX_CHANGE], change)
                    follower_mon[i, ACTIVE_TIME] += period
                    follower_mon[i, FIRST_ACTIVE] = min(follower_mon[i, FIRST_ACTIVE], t)
                    vx, vy, vz = wx, wy, wz
        ax, ay, az = vx - cmd[i, 0], vy - cmd[i, 1], vz - cmd[i, 2]
        cmd[i, 0], cmd[i, 1], cmd[i, 2] = vx, vy, vz
        max_cmd_speed2[i] = max(max_cmd_speed2[i], (vx * vx + vy * vy + vz * vz) * inv_bound2)
        if tick >= 1:
            scale = 1.0 / (period * table[i, A])
            max_cmd_accel2[i] = max(
                max_cmd_accel2[i], (ax * ax + ay * ay + az * az) * scale * scale
            )
    return selected


@njit(cache=True)
def lag_rate(model, time_constant, dt):
    """The constant of :func:`_actuate` for a velocity loop of ``time_constant`` (s): the
    natural frequency ``1 / time_constant`` (1/s) of the second-order loop, or for the
    first-order one the rate ``(1 - exp(-dt / time_constant)) / dt`` (1/s) that makes a step
    of ``dt`` exact."""
    if model == ACTUATION_SECOND_ORDER:
        return 1.0 / time_constant
    return -math.expm1(-dt / time_constant) / dt


@njit(cache=True, inline="always")
def _actuate(model, rate, dt, accel_max, ux, uy, uz, vx, vy, vz, ax, ay, az):
    """One step of the velocity loop: the robot's acceleration (m/s^2) towards command ``u``
    from velocity ``v`` (and, second order, acceleration ``a``), its size limited to
    ``accel_max``; ``rate`` (1/s) from :func:`lag_rate`. Returns the acceleration; the new
    velocity is ``v + dt * a``."""
    if model == ACTUATION_SECOND_ORDER:
        omega = rate
        bx = ax + dt * omega * (omega * (ux - vx) - 2.0 * ax)
        by = ay + dt * omega * (omega * (uy - vy) - 2.0 * ay)
        bz = az + dt * omega * (omega * (uz - vz) - 2.0 * az)
    else:  # first order, exact over the step: v -> u + (v - u) exp(-dt / tau)
        bx, by, bz = rate * (ux - vx), rate * (uy - vy), rate * (uz - vz)
    size = math.sqrt(bx * bx + by * by + bz * bz)
    if size > accel_max:
        cut = accel_max / size
        bx, by, bz = bx * cut, by * cut, bz * cut
    return bx, by, bz


def _move(
    table,
    model,
    lag,
    pos,
    new_pos,
    vel,
    acc,
    cmd,
    exists,
    halted,
    target,
    s,
    t,
    dt,
    tick_steps,
    bound,
    max_r_ratio,
    min_r,
    max_speed2,
    max_accel2,
    window_accel2,
    first_time,
    first_value,
    movers,
):
    """Step ``s`` for the followers of ``movers`` (the others are at rest, or gone, and stay):
    actuation (``model``, ``lag``: :func:`lag_rate` per agent), the monitors on the true
    state, Euler. Returns how many of them have no existing target within their sensing
    radius."""
    inv_bound2 = 1.0 / (bound * bound)
    # an ideal robot's velocity is its command, held between ticks: it changes once a tick,
    # and its acceleration is that change over the tick
    inv_dt2 = 1.0 / (dt * dt * (tick_steps * tick_steps if model == ACTUATION_IDEAL else 1))
    loose = 0
    for m in prange(len(movers)):
        i = movers[m]
        if i == 0 or not exists[i]:
            continue
        j = target[i]
        r = math.inf
        if j != NO_TARGET and exists[j]:
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            dz = pos[j, 2] - pos[i, 2]
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r > table[i, RHO] * LIMIT:
            loose += 1
        if halted[i]:
            for c in range(3):
                new_pos[i, c] = pos[i, c]
                vel[i, c] = 0.0
                acc[i, c] = 0.0
            continue
        v0x, v0y, v0z = vel[i, 0], vel[i, 1], vel[i, 2]
        if model == ACTUATION_IDEAL:
            vx, vy, vz = cmd[i, 0], cmd[i, 1], cmd[i, 2]
        else:
            ax, ay, az = _actuate(
                model, lag[i], dt, table[i, A], cmd[i, 0], cmd[i, 1], cmd[i, 2],
                v0x, v0y, v0z, acc[i, 0], acc[i, 1], acc[i, 2],
            )  # fmt: skip
            acc[i, 0], acc[i, 1], acc[i, 2] = ax, ay, az
            vx, vy, vz = v0x + dt * ax, v0y + dt * ay, v0z + dt * az
        vel[i, 0], vel[i, 1], vel[i, 2] = vx, vy, vz
        new_pos[i, 0] = pos[i, 0] + dt * vx
        new_pos[i, 1] = pos[i, 1] + dt * vy
        new_pos[i, 2] = pos[i, 2] + dt * vz
        if r != math.inf:
            ratio = r / table[i, RHO]
            max_r_ratio[i] = max(max_r_ratio[i], ratio)
            min_r[i] = min(min_r[i], r)
            if (ratio > LIMIT or r < table[i, MIN] * (1.0 - VIOLATION_TOLERANCE)) and first_time[
                DISTANCE, i
            ] == math.inf:
                first_time[DISTANCE, i] = t
                first_value[DISTANCE, i] = r
        speed2 = (vx * vx + vy * vy + vz * vz) * inv_bound2
        max_speed2[i] = max(max_speed2[i], speed2)
        if speed2 > LIMIT2 and first_time[SPEED, i] == math.inf:
            first_time[SPEED, i] = t
            first_value[SPEED, i] = math.sqrt(speed2)
        if s >= 1:
            ex, ey, ez = vx - v0x, vy - v0y, vz - v0z
            accel2 = (ex * ex + ey * ey + ez * ez) * inv_dt2 / (table[i, A] * table[i, A])
            max_accel2[i] = max(max_accel2[i], accel2)
            window_accel2[i] = max(window_accel2[i], accel2)
            if accel2 > LIMIT2 and first_time[ACCEL, i] == math.inf:
                first_time[ACCEL, i] = t
                first_value[ACCEL, i] = math.sqrt(accel2)
    return loose


@njit(cache=True)
def sensing_cell(rho_max, fastest, steps, dt, noise_max):
    """Grid cell (m) within which, now, lies every agent that any follower can sense from
    positions up to ``steps`` old: agents move at most ``fastest`` m/s, and sensed
    displacements are off by at most ``NOISE_REACH`` noise deviations (a Gaussian draw beyond
    8 deviations per component has odds below 1e-15)."""
    return rho_max + 2.0 * fastest * steps * dt + NOISE_REACH * noise_max


@njit(cache=True)
def _apply_faults(fault_step, fault_mode, s, exists, halted, vel):
    """Faults due at step ``s``; returns whether an agent vanished (it stays where it was,
    at rest)."""
    vanished = False
    for i in range(1, len(fault_step)):
        if fault_step[i] == s:
            if fault_mode[i] == FAULT_STOP:
                halted[i] = True
            elif fault_mode[i] == FAULT_VANISH:
                exists[i] = False
                vel[i, 0], vel[i, 1], vel[i, 2] = 0.0, 0.0, 0.0
                vanished = True
    return vanished


@njit(cache=True)
def _keep(into, pos, movers):
    """The positions ``pos`` of the agents of ``movers`` into ``into`` (every other agent is
    at rest, or gone, and has the same position in both)."""
    for m in range(len(movers)):
        i = movers[m]
        into[i, 0], into[i, 1], into[i, 2] = pos[i, 0], pos[i, 1], pos[i, 2]


@njit(cache=True)
def _fastest(vel, movers, fastest):
    """Raise ``fastest`` to the largest speed (m/s) of any agent in ``movers`` now (the others
    are at rest)."""
    for m in range(len(movers)):
        i = movers[m]
        fastest = max(fastest, math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2))
    return fastest


def _advance(table, robot, leader, settings, frames, monitors, first_time, first_value, avoid):
    """Run steps ``step_begin <= s < step_end``; returns ``(frames written, first time the
    swarm was found not leader semi-connected, or inf)``.

    ``avoid`` is ``(on, params, obstacles, rows, follower_mon, flags, run_mon, obstacle_mon,
    moving)`` (:mod:`.avoidance`): when on, the filter runs at every tick and the separation
    monitors at every step (on what the last step's movers changed,
    :func:`.avoidance.separation_moved`; on every agent at the first step and after a
    vanishing), on a grid of the agents rebuilt when they have moved more than its slack
    (:data:`GRID_SLACK`).

    ``robot`` holds the state and the imperfections (see
    :func:`swarmnav.engine.robots.robot_arrays`); ``settings`` is ``(bound, dt, seed,
    step_begin, step_end, total_steps, record_every, tick_steps, dropout, lost_mode,
    lost_timeout, actuation_model)``.
    """
    (pos, vel, acc, cmd, hist, target, t_select, u_prime, halted, exists, last_d, last_own,
     lost_since, lost_time, max_cmd, fastest, noise, delay, time_constant, fault_step,
     fault_mode, near, path, pairs) = robot  # fmt: skip
    until, leader_vel = leader
    (bound, dt, seed, step_begin, step_end, total_steps, record_every, tick_steps, dropout,
     lost_mode, lost_timeout, model) = settings  # fmt: skip
    max_cmd_speed2, max_cmd_accel2 = max_cmd
    (avoid_on, avoid_params, obstacles, rows, follower_mon, flags, run_mon, obstacle_mon,
     moving) = avoid  # fmt: skip
    max_r_ratio, min_r, max_speed2, max_accel2, window_accel2 = monitors
    rec_time, rec_pos, rec_vel, rec_r, rec_theta, rec_accel = frames
    n_agents = pos.shape[0]
    h_len = hist.shape[0]
    max_delay, least_delay = 0, delay[1] if n_agents > 1 else 0
    rho_max = 0.0
    outer_max = 0.0
    noise_max = 0.0
    for i in range(1, n_agents):
        max_delay = max(max_delay, delay[i])
        least_delay = min(least_delay, delay[i])
        outer_max = max(outer_max, table[i, OUTER])
        rho_max = max(rho_max, table[i, RHO])
        noise_max = max(noise_max, noise[i])
    lag = np.empty(n_agents)
    for i in range(n_agents):
        lag[i] = lag_rate(model, time_constant[i], dt)
    sensing = (noise, delay, dropout, seed)
    control = (tick_steps, dt, bound, lost_mode, lost_timeout)
    new_pos = pos.copy()
    visited = np.zeros(n_agents, dtype=np.bool_)
    queue = np.zeros(n_agents, dtype=np.int64)
    parent = np.full(n_agents, -1, dtype=np.int64)
    links = np.full((3, n_agents), -1, dtype=np.int64)
    due_movers = np.zeros(n_agents, dtype=np.int64)
    tree_valid = False
    movers = _movers(target, exists, halted)
    disconnected_at = math.inf
    written = 0
    has_faults = fault_step.max() >= step_begin
    resting = len(_resting_members(target, exists, halted))
    best = (
        np.full(n_agents, NO_TARGET, dtype=np.int64),
        np.full(n_agents, math.inf),
        np.zeros(n_agents, dtype=np.uint64),
        np.zeros(n_agents, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
    )
    members = existing_agents(exists)
    g_starts, g_items, g_mask = grid.build(pos, members[:0], 1.0)
    g_item_cells = np.zeros((0, 3), dtype=np.int64)
    cells = (g_starts, g_items, g_mask, 1.0, 0.0, g_item_cells)
    n_avoid = n_agents if avoid_on else 0
    monitor_scratch = (np.zeros(n_avoid, dtype=np.bool_), np.empty(n_avoid, dtype=np.int64))
    touch_count = np.zeros(n_avoid, dtype=np.int64)
    last_pos = pos[:n_avoid].copy()
    clearance = (np.full(n_agents, -math.inf), np.zeros(n_agents), np.zeros(1))
    built_cell, travel, step_move, monitor_all, moving_stale = 0.0, 0.0, 0.0, True, True
    for s in range(step_begin, step_end):
        t = s * dt
        moved = movers
        _keep(hist[s % h_len], pos, movers)
        if resting > 0:
            _add_paths(hist, path, s, movers)
        if has_faults:
            moving_stale = True
        if has_faults and _apply_faults(fault_step, fault_mode, s, exists, halted, vel):
            tree_valid = False
            resting = len(_resting_members(target, exists, halted))
            movers = _movers(target, exists, halted)
            members = existing_agents(exists)
            built_cell, monitor_all = 0.0, True
        if avoid_on:  # what any follower may sense within the filter's reach is this near
            sensed_reach = min(rho_max, avoid_params[REACH])
            avoid_cell = max(
                sensing_cell(sensed_reach, fastest[0], max_delay + tick_steps + 1, dt, noise_max),
                avoid_params[DISTANCE_AT],
            )
            need = max(avoid_cell, avoid_params[RADIUS] + 2.0 * step_move)
            if not AVOID_SHORTCUTS or need + travel > built_cell:
                built_cell, travel = need * (GRID_SLACK if AVOID_SHORTCUTS else 1.0), 0.0
                g_starts, g_items, g_mask, g_item_cells = grid.build_keyed(
                    pos, members, 1.0 / built_cell
                )
            cells = (g_starts, g_items, g_mask, 1.0 / built_cell, avoid_cell, g_item_cells)
        if s % tick_steps == 0:
            cell = sensing_cell(rho_max, fastest[0], max_delay + tick_steps + 1, dt, noise_max)
            inv_cell = 1.0 / cell
            if resting > 0 and s >= tick_steps:
                # a follower beyond the 27 cells is this far from any delayed position of j
                floor = cell - fastest[0] * max_delay * dt - outer_max - NOISE_REACH * noise_max
                budget = (path, pairs, least_delay, max_delay, max(0.0, floor), due_movers)
                select_all(
                    table, sensing, hist, s, tick_steps, s // tick_steps, pos, target, exists,
                    halted, inv_cell, near, best, budget, movers,
                )  # fmt: skip
            if avoid_on and moving_stale:
                moving_followers(target, exists, halted, moving)
                moving_stale = False
            selected = tick(
                table, sensing, control, hist, s, t, target, t_select, u_prime, halted,
                exists, last_d, last_own, lost_since, lost_time, cmd, max_cmd_speed2,
                max_cmd_accel2, (best[0], best[1], movers, best[3], best[4][0]), avoid_on,
                moving, cells, avoid_params, obstacles, rows, follower_mon, flags, clearance,
            )  # fmt: skip
            if selected > 0:
                resting -= selected
                movers = _with_selected(movers, best, target, moving)
            if best[4][0] > 0:
                forget_choices(best)
        lx, ly, lz = leader_velocity(until, leader_vel, t)
        vel[0, 0], vel[0, 1], vel[0, 2] = lx, ly, lz
        new_pos[0, 0] = pos[0, 0] + dt * lx
        new_pos[0, 1] = pos[0, 1] + dt * ly
        new_pos[0, 2] = pos[0, 2] + dt * lz
        if avoid_on and (monitor_all or not AVOID_SHORTCUTS):
            separation(
                table, pos, exists, target, t, cells, avoid_params, obstacles, follower_mon,
                flags, run_mon, obstacle_mon, touch_count, movers,
            )  # fmt: skip
            monitor_all = False
        elif avoid_on:
            separation_moved(
                table, pos, last_pos, exists, target, t, cells, avoid_params, obstacles,
                follower_mon, flags, run_mon, obstacle_mon, touch_count, moved, movers,
                avoid_params[DISTANCE_AT] + 2.0 * step_move, monitor_scratch, clearance,
                built_cell - travel,
            )  # fmt: skip
        loose = move(
            table, model, lag, pos, new_pos, vel, acc, cmd, exists, halted,
            target, s, t, dt, tick_steps, bound, max_r_ratio, min_r, max_speed2, max_accel2,
            window_accel2, first_time, first_value, movers,
        )  # fmt: skip
        loose += resting  # a follower at rest has no target
        if avoid_on:
            step_move = largest_step(pos, new_pos, movers, last_pos)
            travel += step_move
            clearance[2][0] += 2.0 * step_move
        if resting > 0 or avoid_on:  # selection and the filter's grid need it
            fastest[0] = _fastest(vel, movers, fastest[0])
        searched = loose > 0 and disconnected_at == math.inf
        if searched and not (
            tree_valid
            and certificate_repaired(table, pos, parent, links, movers, len(movers), target, exists)
        ):
            tree_valid = leader_semi_connected_tree(table, pos, visited, queue, parent, exists)
            if tree_valid:
                link_tree(parent, links)
            else:
                disconnected_at = t
        if s % record_every == 0 or s == total_steps:
            record(
                rec_time, rec_pos, rec_vel, rec_r, rec_theta, rec_accel, written, t, pos, vel,
                target, exists, window_accel2,
            )  # fmt: skip
            written += 1
        if s < total_steps:
            _keep(pos, new_pos, movers)
    return written, disconnected_at


filter_follower = compiled_variant(
    avoidance.filter_follower,
    parallel=False,
    inline="always",
    agent_rows=compiled_variant(
        avoidance._agent_rows, parallel=False, inline="always", detects=_detects
    ),
)
tick_serial = compiled_variant(_tick, parallel=False, inline="always")
tick_parallel = compiled_variant(_tick, parallel=True)
move_serial = compiled_variant(_move, parallel=False, inline="always")
move_parallel = compiled_variant(_move, parallel=True)

tick = tick_serial
move = move_serial
record = record_serial

separation = avoidance.separation_serial
advance_serial = compiled_variant(
    _advance,
    parallel=False,
    tick=tick_serial,
    move=move_serial,
    record=record_serial,
    separation=avoidance.separation_serial,
)
advance_parallel = compiled_variant(
    _advance,
    parallel=False,
    suffix="threaded",
    tick=tick_parallel,
    move=move_parallel,
    record=record_parallel,
    separation=avoidance.separation_parallel,
)
"""The time loop of imperfect robots with the serial or the threaded kernels."""
_crossing_exhaustive = compiled_variant(
    _crossing, parallel=False, suffix="exhaustive", inline="always", SHORTCUTS=False
)
_consider_exhaustive = compiled_variant(
    _consider,
    parallel=False,
    suffix="exhaustive",
    inline="always",
    _crossing=_crossing_exhaustive,
)
advance_exhaustive = compiled_variant(
    _advance,
    parallel=False,
    suffix="exhaustive",
    AVOID_SHORTCUTS=False,
    tick=tick_serial,
    move=move_serial,
    record=record_serial,
    select_all=compiled_variant(
        select_all,
        parallel=False,
        suffix="exhaustive",
        SHORTCUTS=False,
        _consider=_consider_exhaustive,
        _renew_pairs=compiled_variant(
            _renew_pairs,
            parallel=False,
            suffix="exhaustive",
            inline="always",
            _consider=_consider_exhaustive,
        ),
    ),
)
"""The serial loop without :data:`SHORTCUTS`: every mover tested against every resting
follower near it, and every pair near a sphere drawn in full, at every tick."""
