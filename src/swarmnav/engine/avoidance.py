"""The safety filter and the separation monitors in the loop of imperfect robots.

:func:`filter_follower` gathers, for one follower at a control tick, the constraints of what
it senses (agents on the grid of the step, and obstacles within its sensing radius) and
filters its command (:func:`swarmnav.method.avoidance_compiled.safe_command`).
:func:`separation` monitors every step, on the same grid, the smallest distance between any
two agents and from every agent to every obstacle, the contacts (closer than D), the first
one, and the followers the filter holds outside their band.

Per-follower monitors are the columns of ``follower_mon`` (:data:`FOLLOWER_COLUMNS`), flags
the columns of ``flags`` (:data:`FLAG_COLUMNS`), the run's the entries of ``run_mon``
(:data:`RUN_ENTRIES`), and per obstacle ``(least distance, time)`` rows of ``obstacle_mon``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..method.avoidance import SEPARATION_MONITORS
from ..method.avoidance_compiled import (
    AT_REST,
    FULL_SHARE,
    HALF_SHARE,
    add_constraint,
    add_obstacle_constraints,
    agent_constraint,
    in_reach,
    obstacle_distance,
    safe_command,
)
from ..method.guarantees import LIMIT, VIOLATION_TOLERANCE
from ..method.parameters import MIN, RHO
from ..method.selection_compiled import NO_TARGET
from ..method.sensing_noise import noisy
from ..util import grid
from .loop import GAP_SAFETY, compiled_variant

detects = None
"""The engine's detection rule, bound where :func:`_agent_rows` is compiled."""
agent_rows = None
"""The constraints of the sensed agents (:func:`_agent_rows`), bound where
:func:`filter_follower` is compiled."""

FOLLOWER_COLUMNS = (
    "filter_active_time",
    "max_filter_change",
    "first_filter_time",
    "band_left",
    "band_left_time",
    "nearest",
)
"""Per agent: seconds the filter changed the command, the largest change (m/s), the first
time it did (s, inf never), the most the follower was held out of its band (m) and when
first (s), and (scratch) the distance to the nearest agent this step (m)."""
ACTIVE_TIME, MAX_CHANGE, FIRST_ACTIVE, BAND_LEFT, BAND_LEFT_TIME, NEAREST = range(6)
FLAG_COLUMNS = ("active", "was_active", "overriding", "touching_agent", "touching_obstacle")
"""Per agent: whether the filter changed the command at the last tick, at the tick before,
whether the follower is held out of its band, in contact with an agent, with an obstacle."""
ACTIVE, WAS_ACTIVE, OVERRIDING, TOUCHING_AGENT, TOUCHING_OBSTACLE = range(5)
RUN_ENTRIES = SEPARATION_MONITORS
(MIN_PAIR, MIN_PAIR_TIME, FIRST_TIME, FIRST_AGENT, FIRST_OTHER, FIRST_VALUE, AGENT_CONTACTS,
 OBSTACLE_CONTACTS) = range(8)  # fmt: skip
DISTANCE, GAMMA, REACH, SPEED, RADIUS = range(5)
"""Entries of ``params``: D (m), gamma (1/s), the reach beyond which no sensed agent can
constrain a command (m, ``D + 2 U horizon``), the speed bound U of the filter (m/s), and
the monitors' radius (m, the reach): an agent's nearest neighbour is counted when it lies
within it."""


def initial_run_monitors() -> np.ndarray:
    run = np.zeros(len(RUN_ENTRIES))
    run[[MIN_PAIR, MIN_PAIR_TIME, FIRST_TIME]] = np.inf
    run[[FIRST_AGENT, FIRST_OTHER]] = -1
    return run


@njit(cache=True, inline="always")
def _sensed_at(sensing, hist, s, i, j, tick):
    """The displacement of ``j`` that ``i`` sensed at tick ``tick`` (step ``s``)."""
    delay = sensing[1][i]
    row = max(0, s - delay) % hist.shape[0]
    dx = hist[row, j, 0] - hist[row, i, 0]
    dy = hist[row, j, 1] - hist[row, i, 1]
    dz = hist[row, j, 2] - hist[row, i, 2]
    return noisy(sensing[3], tick, i, j, dx, dy, dz, sensing[0][i])


@njit(cache=True, inline="always")
def _own_velocity(hist, s, tick_steps, dt, i):
    """Follower ``i``'s own velocity (m/s) over the last tick (its odometry)."""
    h_len = hist.shape[0]
    now, before = s % h_len, max(0, s - tick_steps) % h_len
    inv = 1.0 / (tick_steps * dt)
    return (
        (hist[now, i, 0] - hist[before, i, 0]) * inv,
        (hist[now, i, 1] - hist[before, i, 1]) * inv,
        (hist[now, i, 2] - hist[before, i, 2]) * inv,
    )


@njit(cache=True, inline="always")
def _sensed_velocity(sensing, hist, s, tick, tick_steps, dt, i, j, ox, oy, oz):
    """Agent ``j``'s velocity (m/s) as follower ``i`` senses it: the change of the sensed
    displacement over the last tick, over the tick, plus ``i``'s own velocity ``o``."""
    if tick < 1:
        return 0.0, 0.0, 0.0
    d1x, d1y, d1z = _sensed_at(sensing, hist, s, i, j, tick)
    d0x, d0y, d0z = _sensed_at(sensing, hist, s - tick_steps, i, j, tick - 1)
    inv = 1.0 / (tick_steps * dt)
    return (d1x - d0x) * inv + ox, (d1y - d0y) * inv + oy, (d1z - d0z) * inv + oz


@njit(cache=True, inline="always")
def _neighbour_bucket(cx, cy, cz, q, mask):
    """The ``q``-th of the 27 cells around cell ``(cx, cy, cz)`` and its bucket."""
    nx, ny, nz = grid.neighbour_cell(cx, cy, cz, q)
    return nx, ny, nz, grid.bucket(nx, ny, nz, mask)


@njit(cache=True, inline="always")
def _within(pos, exists, cells, i, radius):
    """The existing agents other than ``i`` within ``radius`` (m) of it, in index order.
    ``cells`` is ``(starts, items, mask, inv_cell, reach, item_cells)``, a grid
    (:func:`swarmnav.util.grid.build_keyed`) whose 27 cells around ``i`` hold every agent
    within ``radius``; an item counts in the cell it was hashed in, ``item_cells[k]``, not
    in the other cells sharing its bucket."""
    starts, items, mask, inv_cell, _, item_cells = cells
    px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
    cx, cy, cz = grid.cell_of(px, py, pz, inv_cell)
    size = 0
    for q in range(27):
        _, _, _, b = _neighbour_bucket(cx, cy, cz, q, mask)
        size += starts[b + 1] - starts[b]
    out = np.empty(size, dtype=np.int64)
    radius2 = radius * radius
    count = 0
    for q in range(27):
        nx, ny, nz, b = _neighbour_bucket(cx, cy, cz, q, mask)
        for k in range(starts[b], starts[b + 1]):
            j = items[k]
            if item_cells[k, 0] != nx or item_cells[k, 1] != ny or item_cells[k, 2] != nz:
                continue
            if j == i or not exists[j]:
                continue
            if (pos[j, 0] - px) ** 2 + (pos[j, 1] - py) ** 2 + (pos[j, 2] - pz) ** 2 <= radius2:
                out[count] = j
                count += 1
    return np.sort(out[:count])


def filter_follower(
    table, sensing, hist, s, tick, tick_steps, dt, i, ux, uy, uz, pos, exists, moving,
    cells, params, obstacles, rows, sense_agents,
):  # fmt: skip
    """Follower ``i``'s command ``u`` (m/s) filtered at tick ``tick`` (step ``s``): returns
    ``(vx, vy, vz, active)``. ``detects`` is the engine's detection rule (bound by
    :mod:`.robot_loop`, which compiles this with its kernels); ``cells`` the grid of the
    step ``(starts, items, mask, inv_cell, reach)``, whose 27 cells around a follower hold
    every agent within ``reach`` (m) of it, and no agent farther than ``reach`` now can be
    sensed within the filter's reach; the grid is searched only when ``sense_agents`` (the
    caller knows no agent lies within ``reach`` otherwise). ``moving`` marks the followers
    that were moving at the tick's start (they take their half). Sensed agents are taken in
    index order, so the command does not depend on the grid."""
    count = 0
    if sense_agents:
        count = agent_rows(
            table, sensing, hist, s, tick, tick_steps, dt, i, pos, exists, moving, cells,
            params, rows,
        )  # fmt: skip
    count = add_obstacle_constraints(
        rows, count, obstacles, pos[i, 0], pos[i, 1], pos[i, 2], table[i, RHO],
        params[REACH], params[DISTANCE], params[GAMMA],
    )  # fmt: skip
    return safe_command(ux, uy, uz, rows, count, params[SPEED])


def _agent_rows(
    table, sensing, hist, s, tick, tick_steps, dt, i, pos, exists, moving, cells, params, rows
):  # fmt: skip
    """The constraints of the agents follower ``i`` senses within the filter's reach at tick
    ``tick`` into ``rows`` (:func:`filter_follower`); returns how many. Compiled, like
    :func:`filter_follower`, where :data:`detects` is bound."""
    distance, gamma, reach = params[DISTANCE], params[GAMMA], params[REACH]
    count = 0
    ox, oy, oz = _own_velocity(hist, s, tick_steps, dt, i)
    for j in _within(pos, exists, cells, i, cells[4]):
        seen, dx, dy, dz = detects(table, sensing, hist, s, i, j, tick, exists)
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not seen or not in_reach(r, reach):
            continue
        share, vx, vy, vz = AT_REST, 0.0, 0.0, 0.0
        if j == 0 or moving[j]:
            share = FULL_SHARE if j == 0 else HALF_SHARE
            vx, vy, vz = _sensed_velocity(sensing, hist, s, tick, tick_steps, dt, i, j,
                                          ox, oy, oz)  # fmt: skip
        ax, ay, az, bound = agent_constraint(
            dx, dy, dz, r, distance, gamma, share, ox, oy, oz, vx, vy, vz
        )
        count = add_constraint(rows, count, ax, ay, az, bound)
    return count


@njit(cache=True, inline="always")
def _scan(pos, exists, cells, i, radius, touch):
    """Agent ``i``'s distance (m) to the nearest other existing agent within ``radius`` of it
    (inf if none), how many lie closer than ``touch`` (m, at most ``radius``), and the
    distance to the nearest other existing agent in the 27 cells around it (inf if none)."""
    starts, items, mask, inv_cell, _, item_cells = cells
    radius2, touch2 = radius * radius, touch * touch
    nearest, touching, nearest_any2 = math.inf, 0, math.inf
    cx, cy, cz = grid.cell_of(pos[i, 0], pos[i, 1], pos[i, 2], inv_cell)
    for q in range(27):
        nx, ny, nz, b = _neighbour_bucket(cx, cy, cz, q, mask)
        for k in range(starts[b], starts[b + 1]):
            j = items[k]
            if item_cells[k, 0] != nx or item_cells[k, 1] != ny or item_cells[k, 2] != nz:
                continue
            if j != i and exists[j]:
                d2 = (
                    (pos[j, 0] - pos[i, 0]) ** 2
                    + (pos[j, 1] - pos[i, 1]) ** 2
                    + (pos[j, 2] - pos[i, 2]) ** 2
                )
                if d2 <= radius2:
                    nearest = min(nearest, math.sqrt(d2))
                touching += d2 < touch2
                nearest_any2 = min(nearest_any2, d2)
    return nearest, touching, math.sqrt(nearest_any2)


def _nearest(pos, exists, cells, radius, touch, follower_mon, touch_count):
    """Per existing agent, the distance (m) to the nearest other one within ``radius`` (inf
    if none) into column :data:`NEAREST`, and how many lie closer than ``touch`` (m) into
    ``touch_count``."""
    for i in prange(pos.shape[0]):
        nearest, touching = math.inf, 0
        if exists[i]:
            nearest, touching, _ = _scan(pos, exists, cells, i, radius, touch)
        follower_mon[i, NEAREST], touch_count[i] = nearest, touching


@njit(cache=True)
def _nearest_other(pos, exists, cells, i, nearest):
    """The lowest-numbered agent at distance ``nearest`` from agent ``i`` (for the report)."""
    starts, items, mask, inv_cell = cells[0], cells[1], cells[2], cells[3]
    found = -1
    cx, cy, cz = grid.cell_of(pos[i, 0], pos[i, 1], pos[i, 2], inv_cell)
    for q in range(27):
        _, _, _, b = _neighbour_bucket(cx, cy, cz, q, mask)
        for k in range(starts[b], starts[b + 1]):
            j = items[k]
            d = math.sqrt(
                (pos[j, 0] - pos[i, 0]) ** 2
                + (pos[j, 1] - pos[i, 1]) ** 2
                + (pos[j, 2] - pos[i, 2]) ** 2
            )
            if j != i and exists[j] and d == nearest and (found < 0 or j < found):
                found = j
    return found


@njit(cache=True)
def _first_contact(pos, exists, t, cells, params, obstacles, flags, run_mon):
    """The first contact of the run, at step ``t`` (s), into ``run_mon``: the lowest-numbered
    agent in contact, with the nearest agent (lowest-numbered of equals) if it touches one,
    else the first obstacle it is inside D of."""
    touch = params[DISTANCE] * (1.0 - VIOLATION_TOLERANCE)
    for i in range(pos.shape[0]):
        if not exists[i]:
            continue
        if flags[i, TOUCHING_AGENT]:
            nearest, _, _ = _scan(pos, exists, cells, i, params[RADIUS], touch)
            run_mon[FIRST_TIME], run_mon[FIRST_AGENT] = t, i
            run_mon[FIRST_OTHER] = _nearest_other(pos, exists, cells, i, nearest)
            run_mon[FIRST_VALUE] = nearest
            return
        if flags[i, TOUCHING_OBSTACLE]:
            for k in range(obstacles.shape[0]):
                signed, _, _, _ = obstacle_distance(obstacles[k], pos[i, 0], pos[i, 1], pos[i, 2])
                if signed < touch:
                    run_mon[FIRST_TIME], run_mon[FIRST_AGENT] = t, i
                    run_mon[FIRST_OTHER], run_mon[FIRST_VALUE] = -(k + 1), signed
                    return


@njit(cache=True, inline="always")
def _contact_flags(i, agent, obstacle, flags, run_mon):
    """Agent ``i`` now in contact with an agent, with an obstacle: counts the contacts that
    begin; returns whether one did."""
    began = agent and not flags[i, TOUCHING_AGENT]
    run_mon[AGENT_CONTACTS] += began
    began_obstacle = obstacle and not flags[i, TOUCHING_OBSTACLE]
    run_mon[OBSTACLE_CONTACTS] += began_obstacle
    flags[i, TOUCHING_AGENT], flags[i, TOUCHING_OBSTACLE] = agent, obstacle
    return began or began_obstacle


def _separation(
    table, pos, exists, target, t, cells, params, obstacles, follower_mon, flags, run_mon,
    obstacle_mon, touch_count, movers,
):  # fmt: skip
    """The monitors of step ``t`` (s) on the true positions ``pos``, looking at every agent:
    nearest agents within the monitors' radius and the contacts closer than D (relative
    tolerance :data:`swarmnav.method.guarantees.VIOLATION_TOLERANCE`) of each
    (:func:`_nearest`, threaded in the threaded loop, into ``touch_count``), the least
    distances, contacts that begin, the first; and, for the followers of ``movers`` (those
    with a target, or halted), how far each whose filter is active is out of its band
    ``[rho''', rho]``."""
    touch = params[DISTANCE] * (1.0 - VIOLATION_TOLERANCE)
    nearest_all(pos, exists, cells, params[RADIUS], touch, follower_mon, touch_count)
    for i in range(pos.shape[0]):
        if exists[i] and follower_mon[i, NEAREST] < run_mon[MIN_PAIR]:
            run_mon[MIN_PAIR], run_mon[MIN_PAIR_TIME] = follower_mon[i, NEAREST], t
    everyone = np.arange(pos.shape[0])
    began = _contacts_of(pos, exists, t, touch, obstacles, obstacle_mon, touch_count, everyone,
                         flags, run_mon)  # fmt: skip
    if began and run_mon[FIRST_TIME] == math.inf:
        _first_contact(pos, exists, t, cells, params, obstacles, flags, run_mon)
    _bands(table, pos, exists, target, t, movers, follower_mon, flags)


@njit(cache=True, inline="always")
def clear_of(clear, clear_at, closing):
    """A lower bound (m) on an agent's distance now to every other agent, from the arrays
    ``clearance = (clear, clear_at, closing)``: ``clear`` the bound found at its last scan
    (m; -inf before any), ``clear_at`` the value ``closing`` had then, and ``closing`` twice
    the sum over the steps of each step's largest move (m), the most any pair can close."""
    return clear - (closing - clear_at)


@njit(cache=True)
def separation_moved(
    table, pos, last_pos, exists, target, t, cells, params, obstacles, follower_mon, flags,
    run_mon, obstacle_mon, touch_count, moved, movers, radius, scratch, clearance, coverage,
):  # fmt: skip
    """The monitors of step ``t`` (s) of :func:`_separation`, looking only at what changed:
    the agents that ``moved`` since the last step (from ``last_pos`` to ``pos``; every other
    agent kept its place), their nearest agents within the monitors' radius and their
    distances to the obstacles, and each pair of one of them and an agent within ``radius``
    (m: at least D plus twice the step's largest move) that comes into or out of contact,
    which updates ``touch_count`` of both. A pair of agents that did not move adds nothing
    new. ``scratch`` is ``(is_moved, changed)``: a flag per agent, all False (left so), and
    an index array of one entry per agent.

    A mover whose ``clearance`` (:func:`clear_of`) exceeds both radii has no agent within
    them, and is not searched; one that is searched gets its clearance anew: its nearest
    agent in the 27 cells, or ``coverage`` (m: no agent beyond the cells is nearer) if
    nearer."""
    is_moved, changed = scratch
    clear, clear_at, closing = clearance
    touch = params[DISTANCE] * (1.0 - VIOLATION_TOLERANCE)
    beyond = max(params[RADIUS], radius) + GAP_SAFETY
    pending = 0  # movers with an agent within radius, listed at the start of changed
    for m in range(len(moved)):
        i = moved[m]
        if not exists[i]:
            continue
        if clear_of(clear[i], clear_at[i], closing[0]) > beyond:
            follower_mon[i, NEAREST] = math.inf
            continue
        nearest, _, nearest_any = _scan(pos, exists, cells, i, params[RADIUS], touch)
        clear[i], clear_at[i] = min(nearest_any, coverage) - GAP_SAFETY, closing[0]
        if nearest < run_mon[MIN_PAIR]:
            run_mon[MIN_PAIR], run_mon[MIN_PAIR_TIME] = nearest, t
        follower_mon[i, NEAREST] = nearest
        if nearest <= radius or radius > params[RADIUS]:
            changed[pending] = i
            pending += 1
        # else no pair of it was or is closer than D: none is within radius now
    count = 0
    if pending > 0:
        count = _pair_changes(pos, last_pos, exists, cells, touch, touch_count, moved, radius,
                              scratch, pending)  # fmt: skip
    began = _contacts_of(pos, exists, t, touch, obstacles, obstacle_mon, touch_count, moved,
                         flags, run_mon)  # fmt: skip
    for k in range(count):
        j = changed[k]
        if not is_moved[j]:
            began |= _contact_flags(j, touch_count[j] > 0, flags[j, TOUCHING_OBSTACLE], flags,
                                    run_mon)  # fmt: skip
    if pending > 0:
        for m in range(len(moved)):
            is_moved[moved[m]] = False
    if began and run_mon[FIRST_TIME] == math.inf:
        _first_contact(pos, exists, t, cells, params, obstacles, flags, run_mon)
    _bands(table, pos, exists, target, t, movers, follower_mon, flags)


@njit(cache=True)
def _contacts_of(
    pos, exists, t, touch, obstacles, obstacle_mon, touch_count, moved, flags, run_mon
):  # fmt: skip
    """For each existing agent of ``moved``: its least distances to the obstacles into
    ``obstacle_mon``, and its contacts with agents (``touch_count``) and obstacles (closer
    than ``touch``, m) into ``flags``, counting those that begin (:func:`_contact_flags`,
    written out here: a helper taking the arrays would count references at every agent);
    returns whether one did."""
    began = False
    for m in range(len(moved)):
        i = moved[m]
        if not exists[i]:
            continue
        inside = False
        for k in range(obstacles.shape[0]):
            signed, _, _, _ = obstacle_distance(obstacles[k], pos[i, 0], pos[i, 1], pos[i, 2])
            if signed < obstacle_mon[k, 0]:
                obstacle_mon[k, 0], obstacle_mon[k, 1] = signed, t
            inside = inside or signed < touch
        agent = touch_count[i] > 0
        began_agent = agent and not flags[i, TOUCHING_AGENT]
        began_obstacle = inside and not flags[i, TOUCHING_OBSTACLE]
        if began_agent:
            run_mon[AGENT_CONTACTS] += 1
        if began_obstacle:
            run_mon[OBSTACLE_CONTACTS] += 1
        flags[i, TOUCHING_AGENT], flags[i, TOUCHING_OBSTACLE] = agent, inside
        began = began or began_agent or began_obstacle
    return began


@njit(cache=True, inline="always")
def _pair_changes(
    pos, last_pos, exists, cells, touch, touch_count, moved, radius, scratch, pending
):  # fmt: skip
    """The pairs of the first ``pending`` agents of ``scratch[1]`` (movers with an agent
    within ``radius``) that came into or out of contact (closer than ``touch``, m) between
    ``last_pos`` and ``pos``, into ``touch_count`` of both; returns how many such pairs,
    their agent at rest (or moved and numbered after the mover) listed at the start of
    ``scratch[1]``. Flags the agents of ``moved`` in ``scratch[0]``."""
    is_moved, changed = scratch
    touch2 = touch * touch
    for m in range(len(moved)):
        is_moved[moved[m]] = exists[moved[m]]
    listed = changed[:pending].copy()
    count = 0
    for p in range(pending):
        i = listed[p]
        for j in _within(pos, exists, cells, i, radius):
            if is_moved[j] and j < i:
                continue  # the pair is counted from j
            now = (
                (pos[j, 0] - pos[i, 0]) ** 2
                + (pos[j, 1] - pos[i, 1]) ** 2
                + (pos[j, 2] - pos[i, 2]) ** 2
            )
            before = (
                (last_pos[j, 0] - last_pos[i, 0]) ** 2
                + (last_pos[j, 1] - last_pos[i, 1]) ** 2
                + (last_pos[j, 2] - last_pos[i, 2]) ** 2
            )
            step = (now < touch2) - (before < touch2)
            if step != 0:
                touch_count[i] += step
                touch_count[j] += step
                changed[count] = j
                count += 1
    return count


@njit(cache=True)
def _bands(table, pos, exists, target, t, movers, follower_mon, flags):
    """How far (m) each existing follower of ``movers`` is out of its band while its filter
    holds it there: from a step it is out with its filter active at the last tick or the one
    before (a command filtered at one tick moves it out by the next) until it is back in."""
    for m in range(len(movers)):
        i = movers[m]
        if i == 0 or not exists[i]:
            continue
        j = target[i]
        if j == NO_TARGET or not exists[j]:
            continue
        if not (flags[i, ACTIVE] or flags[i, WAS_ACTIVE] or flags[i, OVERRIDING]):
            continue  # neither held out nor able to be: nothing below would change
        r = math.sqrt(
            (pos[j, 0] - pos[i, 0]) ** 2
            + (pos[j, 1] - pos[i, 1]) ** 2
            + (pos[j, 2] - pos[i, 2]) ** 2
        )
        out = max(r - table[i, RHO] * LIMIT, table[i, MIN] * (1.0 - VIOLATION_TOLERANCE) - r)
        if out <= 0.0:
            flags[i, OVERRIDING] = False
            continue
        if (flags[i, ACTIVE] or flags[i, WAS_ACTIVE]) and not flags[i, OVERRIDING]:
            flags[i, OVERRIDING] = True
            follower_mon[i, BAND_LEFT_TIME] = min(follower_mon[i, BAND_LEFT_TIME], t)
        if flags[i, OVERRIDING]:
            excess = max(r - table[i, RHO], table[i, MIN] - r)
            follower_mon[i, BAND_LEFT] = max(follower_mon[i, BAND_LEFT], excess)


@njit(cache=True)
def largest_step(pos, new_pos, movers, last_pos):
    """The largest distance (m) an agent of ``movers`` goes from ``pos`` to ``new_pos`` (the
    others stay); their ``pos`` into ``last_pos``."""
    largest = 0.0
    for m in range(len(movers)):
        i = movers[m]
        step = math.sqrt(
            (new_pos[i, 0] - pos[i, 0]) ** 2
            + (new_pos[i, 1] - pos[i, 1]) ** 2
            + (new_pos[i, 2] - pos[i, 2]) ** 2
        )
        largest = max(largest, step)
        last_pos[i, 0], last_pos[i, 1], last_pos[i, 2] = pos[i, 0], pos[i, 1], pos[i, 2]
    return largest


@njit(cache=True)
def existing_agents(exists):
    """The indices of the agents that exist."""
    return np.flatnonzero(exists)


@njit(cache=True)
def moving_followers(target, exists, halted, moving):
    """Mark in ``moving`` the existing, working followers with a target."""
    for i in range(len(target)):
        moving[i] = i > 0 and exists[i] and not halted[i] and target[i] != NO_TARGET


nearest_serial = compiled_variant(_nearest, parallel=False, inline="always")
nearest_parallel = compiled_variant(_nearest, parallel=True)
nearest_all = nearest_serial
separation_serial = compiled_variant(_separation, parallel=False, nearest_all=nearest_serial)
separation_parallel = compiled_variant(
    _separation, parallel=False, suffix="threaded", nearest_all=nearest_parallel
)
"""The monitors looking at every agent, with the serial or the threaded search for nearest
agents."""
