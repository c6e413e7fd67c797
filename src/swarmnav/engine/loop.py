"""The compiled time loop: target selection on a grid, the law, monitors, recording, Euler.

Per step ``s`` (time ``s * dt``):

1. resting followers pick targets from the crossings of the last step (:func:`select_step`);
2. every follower with a target evaluates the law and its monitors (:func:`follower_step`);
3. if the target tree is not whole (a follower without a target, or a link beyond its
   sensing radius), leader semi-connectivity is judged at this step: by the last search's
   spanning tree if every follower still senses its parent in it (only edges with a moving
   end can have changed), or can be given another parent it senses outside its own subtree,
   else by a new search (:mod:`swarmnav.method.connectivity`), so a break is timed to the
   step;
4. a frame is recorded every ``record_every`` steps and at the last step;
5. unless ``s`` is the last step, every agent moves by explicit Euler.

Steps 2, 4 and 5 are data-parallel over followers and compiled twice, serial and with
``prange``; nothing sums floating-point values across followers, so both give bitwise the same
result whatever the number of threads.

Target selection only looks at moving agents (the leader and followers with a target): a
resting follower's spheres can only be crossed by them. Resting followers sit in a hash grid
with cells of the largest sensing radius; a moving agent is tested against the resting
followers in the 27 cells around it, and not again until it has travelled the distance
(``gap``) to the nearest sphere it could cross.
"""

from __future__ import annotations

import math
import types

import numpy as np
from numba import njit, prange

from ..method.connectivity import certificate_repaired, leader_semi_connected_tree, link_tree
from ..method.guarantees import ACCEL, DISTANCE, LIMIT, SPEED, VIOLATION_TOLERANCE
from ..method.law_compiled import law_row
from ..method.leader import leader_velocity
from ..method.parameters import INNER, MIN, OUTER, RHO, A
from ..method.selection_compiled import NO_TARGET, TIE_TOLERANCE, crossing_fraction, tie_key
from ..util import grid

LIMIT2 = LIMIT * LIMIT
GAP_SAFETY = 1e-9
"""Metres taken off every travel budget, so rounding can never skip a crossing."""


@njit(cache=True)
def _resting_followers(target):
    count = 0
    for i in range(1, len(target)):
        if target[i] == NO_TARGET:
            count += 1
    members = np.empty(count, dtype=np.int64)
    k = 0
    for i in range(1, len(target)):
        if target[i] == NO_TARGET:
            members[k] = i
            k += 1
    return members


@njit(cache=True)
def _followers_in(parent):
    """How many followers the tree ``parent`` holds (those with a parent)."""
    count = 0
    for i in range(1, len(parent)):
        count += parent[i] >= 0
    return count


@njit(cache=True)
def _append(items, count, new, n_new):
    """Append ``new[:n_new]`` to ``items[:count]``; returns the new count."""
    for c in range(n_new):
        items[count + c] = new[c]
    return count + n_new


@njit(cache=True)
def _movers(target, members):
    """Write the agents that move (the leader and the followers with a target) to the
    start of ``members``; returns how many."""
    members[0] = 0
    count = 1
    for i in range(1, len(target)):
        if target[i] != NO_TARGET:
            members[count] = i
            count += 1
    return count


@njit(cache=True)
def _crossings(table, prev_pos, pos, target, j, grid_arrays, inv_cell, gap, scratch, ranking, seed):
    """Crossings by mover ``j`` of the resting followers near it during the last step.

    Pass 1 (``ranking`` false): lowers ``earliest[i]`` of every follower ``i`` crossed, notes
    newly touched followers, and returns the travel budget (m) from the new position and
    whether ``j`` crossed anything. Pass 2 (``ranking`` true): offers ``j`` to each follower
    it crossed within :data:`TIE_TOLERANCE` of that follower's earliest crossing; the
    smallest :func:`tie_key` wins.
    """
    starts, items, mask = grid_arrays
    earliest, best_j, best_key, touched, counts = scratch
    cx, cy, cz = grid.cell_of(pos[j, 0], pos[j, 1], pos[j, 2], inv_cell)
    crossed = False
    for q in range(27):
        b = grid.neighbour_bucket(cx, cy, cz, q, mask)
        for k in range(starts[b], starts[b + 1]):
            i = items[k]
            if target[i] != NO_TARGET or i == j:
                continue
            d1x = pos[j, 0] - pos[i, 0]
            d1y = pos[j, 1] - pos[i, 1]
            d1z = pos[j, 2] - pos[i, 2]
            r1 = math.sqrt(d1x * d1x + d1y * d1y + d1z * d1z)
            gap = min(gap, abs(r1 - table[i, OUTER]), abs(r1 - table[i, INNER]))
            if r1 > table[i, RHO]:
                continue
            d0x = prev_pos[j, 0] - prev_pos[i, 0]
            d0y = prev_pos[j, 1] - prev_pos[i, 1]
            d0z = prev_pos[j, 2] - prev_pos[i, 2]
            if d0x * d0x + d0y * d0y + d0z * d0z > table[i, RHO] * table[i, RHO]:
                continue
            tau = min(
                crossing_fraction(d0x, d0y, d0z, d1x, d1y, d1z, table[i, OUTER]),
                crossing_fraction(d0x, d0y, d0z, d1x, d1y, d1z, table[i, INNER]),
            )
            if tau == math.inf:
                continue
            crossed = True
            if not ranking:
                if earliest[i] == math.inf:
                    touched[counts[0]] = i
                    counts[0] += 1
                earliest[i] = min(earliest[i], tau)
            elif tau <= earliest[i] + TIE_TOLERANCE:
                key = tie_key(seed, i, j)
                if (
                    best_j[i] == NO_TARGET
                    or key < best_key[i]
                    or (key == best_key[i] and j < best_j[i])
                ):
                    best_j[i] = j
                    best_key[i] = key
    return gap, crossed


@njit(cache=True)
def select_step(
    table,
    prev_pos,
    pos,
    target,
    t_select,
    traveled,
    gap,
    grid_arrays,
    inv_cell,
    floor_gap,
    seed,
    s,
    dt,
    scratch,
    crossers,
    movers,
    n_movers,
):
    """Resting followers select targets from the crossings of step ``s - 1 -> s``.

    Only movers (``movers[:n_movers]``: the leader and followers with a target, in any order)
    whose travel since their last test reaches their budget are tested. The earliest crossing
    wins; crossings within :data:`TIE_TOLERANCE` of it are ranked by :func:`tie_key` (then by
    the lower number, so the order of the movers does not matter). Returns how many selected.
    """
    earliest, best_j, _, touched, counts = scratch
    counts[0] = 0
    n_crossers = 0
    for m in range(n_movers):
        j = movers[m]
        dx = pos[j, 0] - prev_pos[j, 0]
        dy = pos[j, 1] - prev_pos[j, 1]
        dz = pos[j, 2] - prev_pos[j, 2]
        traveled[j] += math.sqrt(dx * dx + dy * dy + dz * dz)
        if traveled[j] < gap[j]:
            continue
        budget, crossed = _crossings(
            table,
            prev_pos,
            pos,
            target,
            j,
            grid_arrays,
            inv_cell,
            floor_gap,
            scratch,
            False,
            seed,
        )
        gap[j] = budget - GAP_SAFETY
        traveled[j] = 0.0
        if crossed:
            crossers[n_crossers] = j
            n_crossers += 1
    for c in range(n_crossers):
        _crossings(
            table,
            prev_pos,
            pos,
            target,
            crossers[c],
            grid_arrays,
            inv_cell,
            floor_gap,
            scratch,
            True,
            seed,
        )
    for c in range(counts[0]):
        i = touched[c]
        target[i] = best_j[i]
        t_select[i] = (s - 1) * dt + earliest[i] * dt
        best_j[i] = NO_TARGET
        earliest[i] = math.inf
    return counts[0]


def _follower_step(
    table,
    pos,
    new_pos,
    vel,
    target,
    u_prime,
    dt,
    bound,
    t,
    s,
    max_r_ratio,
    min_r,
    max_speed2,
    max_accel2,
    window_accel2,
    first_time,
    first_value,
    movers,
    n_movers,
):
    """Step ``s`` for every follower with a target (``movers[1:n_movers]``; ``movers[0]`` is
    the leader): the law, its monitors, and the Euler update. A resting follower is not
    touched: it never moved, so every position buffer holds its start and its velocity is 0.

    Speed and acceleration monitors hold squared ratios (``(|u|/U_leader)^2``,
    ``(|du/dt|/A)^2``), which spares two square roots per follower and step.

    Reads positions ``pos``; replaces each follower's last velocity in ``vel`` by its command
    at time ``t`` (only follower ``i`` reads ``vel[i]``) and writes ``new_pos = pos + dt *
    vel``. Returns how many of them have a broken link (``r > rho``). Arrays come one by one,
    not in a tuple: inside ``prange``, writes to arrays unpacked from a tuple argument were
    seen to be lost.
    """
    loose = 0
    inv_dt2 = 1.0 / (dt * dt)
    inv_bound2 = 1.0 / (bound * bound)
    for k in prange(1, n_movers):
        i = movers[k]
        j = target[i]
        vx, vy, vz, u_prime_i, r, _ = law_row(
            table, i, pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], pos[j, 2] - pos[i, 2],
            u_prime[i],
        )  # fmt: skip
        u_prime[i] = u_prime_i
        ax = vx - vel[i, 0]
        ay = vy - vel[i, 1]
        az = vz - vel[i, 2]
        vel[i, 0] = vx
        vel[i, 1] = vy
        vel[i, 2] = vz
        new_pos[i, 0] = pos[i, 0] + dt * vx
        new_pos[i, 1] = pos[i, 1] + dt * vy
        new_pos[i, 2] = pos[i, 2] + dt * vz
        ratio = r / table[i, RHO]
        max_r_ratio[i] = max(max_r_ratio[i], ratio)
        min_r[i] = min(min_r[i], r)
        if ratio > LIMIT:
            loose += 1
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
            accel2 = (ax * ax + ay * ay + az * az) * inv_dt2 / (table[i, A] * table[i, A])
            max_accel2[i] = max(max_accel2[i], accel2)
            window_accel2[i] = max(window_accel2[i], accel2)
            if accel2 > LIMIT2 and first_time[ACCEL, i] == math.inf:
                first_time[ACCEL, i] = t
                first_value[ACCEL, i] = math.sqrt(accel2)
    return loose


def _record(
    rec_time,
    rec_pos,
    rec_vel,
    rec_r,
    rec_theta,
    rec_accel,
    written,
    t,
    pos,
    u,
    target,
    exists,
    window_accel2,
):
    """Frame ``written``: time, positions, velocities, and ``r`` and ``theta`` to the target
    computed as the law computes them (NaN without a target, or where it or the follower no
    longer ``exists``), and the largest acceleration ratio since the last frame."""
    rec_time[written] = t
    for i in prange(pos.shape[0]):
        for c in range(3):
            rec_pos[written, i, c] = pos[i, c]
            rec_vel[written, i, c] = u[i, c]
        j = target[i] if i > 0 else NO_TARGET
        if j != NO_TARGET and exists[i] and exists[j]:
            dx = pos[j, 0] - pos[i, 0]
            dy = pos[j, 1] - pos[i, 1]
            dz = pos[j, 2] - pos[i, 2]
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            rec_r[written, i] = r
            cos_theta = dz / r if r > 0.0 else 0.0
            rec_theta[written, i] = math.acos(min(1.0, max(-1.0, cos_theta)))
        else:
            rec_r[written, i] = np.nan
            rec_theta[written, i] = np.nan
        rec_accel[written, i] = math.sqrt(window_accel2[i])
        window_accel2[i] = 0.0


def compiled_variant(function, parallel: bool, suffix: str = "", inline: str = "never", **names):
    """``function`` compiled serial or threaded, with global ``names`` rebound (so one
    driver calls either set of kernels). Each variant gets its own name (``suffix``, by
    default from ``parallel``), so Numba's on-disk cache, keyed by name and signature and
    not by flags or globals, keeps them apart. ``function`` may be plain or already compiled
    (its Python function is taken)."""
    function = getattr(function, "py_func", function)
    suffix = suffix or ("parallel" if parallel else "serial")
    variant = types.FunctionType(
        function.__code__, {**function.__globals__, **names}, f"{function.__name__}_{suffix}"
    )
    variant.__qualname__ = f"{function.__qualname__}_{suffix}"
    variant.__doc__ = function.__doc__
    if parallel:
        return njit(cache=True, parallel=True, error_model="numpy")(variant)
    return njit(cache=True, inline=inline, error_model="numpy")(variant)


follower_step_serial = compiled_variant(_follower_step, parallel=False, inline="always")
follower_step_parallel = compiled_variant(_follower_step, parallel=True)
record_serial = compiled_variant(_record, parallel=False)
record_parallel = compiled_variant(_record, parallel=True)


# The kernels the driver template calls; advance_parallel rebinds them to the threaded ones.
follower_step = follower_step_serial
record = record_serial


def _advance(table, state, leader, settings, frames, monitors, first_time, first_value, scratch):
    """Run steps ``step_begin <= s < step_end``; returns ``(frames written, first time the
    sensing graph was found not leader semi-connected, or inf)``.

    ``scratch`` holds the work arrays of target selection and, kept from chunk to chunk, the
    last connectivity search's spanning tree, as repaired since (``parent``, and its child
    lists ``links``).

    ``state`` is ``(pos, prev_pos, vel, target, t_select, u_prime, traveled, gap)``, updated
    in place; ``leader`` is ``(until, velocity)``; ``settings`` is ``(bound, dt, seed,
    step_begin, step_end, total_steps, record_every)``. Positions
    are double-buffered (each step writes the next ones beside the current); velocities are
    updated in place.
    """
    state_pos, state_prev_pos, state_vel, target, t_select, u_prime, traveled, gap = state
    until, leader_vel = leader
    bound, dt, seed, step_begin, step_end, total_steps, record_every = settings
    max_r_ratio, min_r, max_speed2, max_accel2, window_accel2 = monitors
    n_agents = state_pos.shape[0]
    cell = 0.0
    outer_max = 0.0
    for i in range(1, n_agents):
        cell = max(cell, table[i, RHO])
        outer_max = max(outer_max, table[i, OUTER])
    inv_cell = 1.0 / cell
    floor_gap = cell - outer_max
    pos, prev_pos, vel = state_pos, state_prev_pos, state_vel  # vel is updated in place
    spare_pos = pos.copy()  # a resting follower's start, in every buffer
    visited = np.zeros(n_agents, dtype=np.bool_)
    everyone = np.ones(n_agents, dtype=np.bool_)
    queue = np.zeros(n_agents, dtype=np.int64)
    selection, tree = scratch[:5], scratch[5:]
    parent, links = tree
    spanning = _followers_in(parent) == n_agents - 1
    movers = np.zeros(n_agents, dtype=np.int64)
    n_movers = _movers(target, movers)
    crossers = np.zeros(n_agents, dtype=np.int64)
    resting = _resting_followers(target)
    n_resting = len(resting)
    grid_arrays = grid.build(pos, resting, inv_cell)
    disconnected_at = math.inf
    written = 0
    for s in range(step_begin, step_end):
        t = s * dt
        if s >= 1 and n_resting > 0:
            selected = select_step(
                table, prev_pos, pos, target, t_select, traveled, gap, grid_arrays,
                inv_cell, floor_gap, seed, s, dt, selection, crossers, movers, n_movers,
            )  # fmt: skip
            n_resting -= selected
            if selected > 0:
                n_movers = _append(movers, n_movers, selection[3], selected)
        new_pos = spare_pos
        lx, ly, lz = leader_velocity(until, leader_vel, t)
        vel[0, 0], vel[0, 1], vel[0, 2] = lx, ly, lz
        new_pos[0, 0] = pos[0, 0] + dt * lx
        new_pos[0, 1] = pos[0, 1] + dt * ly
        new_pos[0, 2] = pos[0, 2] + dt * lz
        loose = n_resting + follower_step(
            table, pos, new_pos, vel, target, u_prime, dt, bound, t, s,
            max_r_ratio, min_r, max_speed2, max_accel2, window_accel2, first_time, first_value,
            movers, n_movers,
        )  # fmt: skip
        if (
            loose > 0
            and disconnected_at == math.inf
            and not (
                spanning
                and certificate_repaired(
                    table, pos, parent, links, movers, n_movers, target, everyone
                )
            )
        ):
            spanning = leader_semi_connected_tree(table, pos, visited, queue, parent, everyone)
            if spanning:
                link_tree(parent, links)
            else:
                disconnected_at = t
        is_frame = s % record_every == 0 or s == total_steps
        if is_frame:
            record_args = (written, t, pos, vel, target, everyone, window_accel2)
            record(*frames, *record_args)
            written += 1
        if s < total_steps:
            spare_pos = prev_pos
            prev_pos, pos = pos, new_pos
    _restore(state_pos, state_prev_pos, pos, prev_pos)
    return written, disconnected_at


@njit(cache=True)
def _restore(state_pos, state_prev_pos, pos, prev_pos):
    """Put the latest positions back into the caller's arrays, whichever buffers they ended
    in (any may alias any)."""
    latest, previous = pos.copy(), prev_pos.copy()
    state_pos[:] = latest
    state_prev_pos[:] = previous


advance_serial = compiled_variant(
    _advance, parallel=False, follower_step=follower_step_serial, record=record_serial
)
advance_parallel = compiled_variant(
    _advance,
    parallel=False,
    suffix="threaded",
    follower_step=follower_step_parallel,
    record=record_parallel,
)
"""The time loop with the serial or the threaded kernels; only the one used is compiled."""
