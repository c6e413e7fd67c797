"""The compiled time loop: target selection on a grid, the law, monitors, recording, Euler.

Per step ``s`` (time ``s * dt``):

1. resting followers pick targets from the crossings of the last step (:func:`select_step`);
2. every follower with a target evaluates the law and its monitors (:func:`follower_step`);
3. if the target tree is not whole, the sensing graph is checked every ``graph_every`` steps;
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

from . import grid
from .kernels import (
    NO_TARGET,
    TIE_TOLERANCE,
    VIOLATION_TOLERANCE,
    crossing_fraction,
    law,
    leader_velocity,
    tie_key,
)
from .model import A_IN, A_OUT, INNER, MIN, OUTER, RHO, SIGMA, A, K, L

DISTANCE, SPEED, ACCEL = range(3)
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
    buckets = np.empty(27, dtype=np.int64)
    n_buckets = grid.neighbour_buckets(pos[j, 0], pos[j, 1], pos[j, 2], inv_cell, mask, buckets)
    crossed = False
    for q in range(n_buckets):
        b = buckets[q]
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
                if best_j[i] == NO_TARGET or key < best_key[i]:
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
):
    """Resting followers select targets from the crossings of step ``s - 1 -> s``.

    Only movers (the leader and followers with a target) whose travel since their last test
    reaches their budget are tested. The earliest crossing wins; crossings within
    :data:`TIE_TOLERANCE` of it are ranked by :func:`tie_key`. Returns how many selected.
    """
    earliest, best_j, _, touched, counts = scratch
    counts[0] = 0
    n_crossers = 0
    for j in range(len(target)):
        if j > 0 and target[j] == NO_TARGET:
            continue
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
    vel,
    target,
    u_prime,
    u,
    r_now,
    cos_now,
    inv_dt,
    inv_bound,
    t,
    s,
    max_r_ratio,
    min_r,
    max_speed_ratio,
    max_accel_ratio,
    window_accel,
    first_time,
    first_value,
):
    """Law and monitors of every follower at step ``s``; returns how many followers have no
    target or a broken link (``r > rho``). Monitor arrays come one by one, not in a tuple:
    inside ``prange``, writes to arrays unpacked from a tuple argument were seen to be lost."""
    loose = 0
    for i in prange(1, pos.shape[0]):
        j = target[i]
        if j == NO_TARGET:
            u[i, 0] = 0.0
            u[i, 1] = 0.0
            u[i, 2] = 0.0
            loose += 1
            continue
        vx, vy, vz, u_prime[i], r, cos_theta = law(
            table[i, OUTER],
            table[i, INNER],
            table[i, A_OUT],
            table[i, A_IN],
            table[i, L],
            table[i, K],
            table[i, SIGMA],
            pos[j, 0] - pos[i, 0],
            pos[j, 1] - pos[i, 1],
            pos[j, 2] - pos[i, 2],
            u_prime[i],
        )
        u[i, 0] = vx
        u[i, 1] = vy
        u[i, 2] = vz
        r_now[i] = r
        cos_now[i] = cos_theta
        ratio = r / table[i, RHO]
        max_r_ratio[i] = max(max_r_ratio[i], ratio)
        min_r[i] = min(min_r[i], r)
        if ratio > 1.0 + VIOLATION_TOLERANCE:
            loose += 1
        if (
            ratio > 1.0 + VIOLATION_TOLERANCE or r < table[i, MIN] * (1.0 - VIOLATION_TOLERANCE)
        ) and first_time[DISTANCE, i] == math.inf:
            first_time[DISTANCE, i] = t
            first_value[DISTANCE, i] = r
        speed_ratio = math.sqrt(vx * vx + vy * vy + vz * vz) * inv_bound
        max_speed_ratio[i] = max(max_speed_ratio[i], speed_ratio)
        if speed_ratio > 1.0 + VIOLATION_TOLERANCE and first_time[SPEED, i] == math.inf:
            first_time[SPEED, i] = t
            first_value[SPEED, i] = speed_ratio
        if s >= 1:
            ax = vx - vel[i, 0]
            ay = vy - vel[i, 1]
            az = vz - vel[i, 2]
            accel_ratio = math.sqrt(ax * ax + ay * ay + az * az) * inv_dt / table[i, A]
            max_accel_ratio[i] = max(max_accel_ratio[i], accel_ratio)
            window_accel[i] = max(window_accel[i], accel_ratio)
            if accel_ratio > 1.0 + VIOLATION_TOLERANCE and first_time[ACCEL, i] == math.inf:
                first_time[ACCEL, i] = t
                first_value[ACCEL, i] = accel_ratio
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
    r_now,
    cos_now,
    window_accel,
):
    rec_time[written] = t
    for i in prange(pos.shape[0]):
        for c in range(3):
            rec_pos[written, i, c] = pos[i, c]
            rec_vel[written, i, c] = u[i, c]
        if i > 0 and target[i] != NO_TARGET:
            rec_r[written, i] = r_now[i]
            rec_theta[written, i] = math.acos(min(1.0, max(-1.0, cos_now[i])))
        else:
            rec_r[written, i] = np.nan
            rec_theta[written, i] = np.nan
        rec_accel[written, i] = window_accel[i]
        window_accel[i] = 0.0


def _integrate(pos, prev_pos, vel, u, dt):
    for i in prange(pos.shape[0]):
        for c in range(3):
            prev_pos[i, c] = pos[i, c]
            pos[i, c] += dt * u[i, c]
            vel[i, c] = u[i, c]


def _compiled(function, parallel: bool):
    """``function`` compiled serial or threaded. Each variant gets its own name, so Numba's
    on-disk cache (keyed by name and signature, not by flags) keeps them apart."""
    suffix = "parallel" if parallel else "serial"
    variant = types.FunctionType(
        function.__code__, function.__globals__, f"{function.__name__}_{suffix}"
    )
    variant.__qualname__ = f"{function.__qualname__}_{suffix}"
    variant.__doc__ = function.__doc__
    return njit(cache=True, parallel=parallel)(variant)


follower_step_serial = _compiled(_follower_step, parallel=False)
follower_step_parallel = _compiled(_follower_step, parallel=True)
record_serial = _compiled(_record, parallel=False)
record_parallel = _compiled(_record, parallel=True)
integrate_serial = _compiled(_integrate, parallel=False)
integrate_parallel = _compiled(_integrate, parallel=True)


@njit(cache=True)
def leader_semi_connected_grid(table, pos, inv_cell, visited, queue):
    """Whether every follower is reachable from the leader in the sensing graph (edge
    ``j -> i`` when ``|x_j - x_i| <= rho_i``), by breadth-first search on a grid: O(n)."""
    members = np.arange(pos.shape[0])
    starts, items, mask = grid.build(pos, members, inv_cell)
    buckets = np.empty(27, dtype=np.int64)
    visited[:] = False
    visited[0] = True
    queue[0] = 0
    head, tail = 0, 1
    while head < tail:
        j = queue[head]
        head += 1
        n_buckets = grid.neighbour_buckets(pos[j, 0], pos[j, 1], pos[j, 2], inv_cell, mask, buckets)
        for q in range(n_buckets):
            b = buckets[q]
            for k in range(starts[b], starts[b + 1]):
                i = items[k]
                if visited[i] or i == 0:
                    continue
                dx = pos[j, 0] - pos[i, 0]
                dy = pos[j, 1] - pos[i, 1]
                dz = pos[j, 2] - pos[i, 2]
                if dx * dx + dy * dy + dz * dz <= table[i, RHO] * table[i, RHO]:
                    visited[i] = True
                    queue[tail] = i
                    tail += 1
    return tail == pos.shape[0]


@njit(cache=True)
def advance(
    table,
    state,
    leader,
    settings,
    frames,
    monitors,
    first_time,
    first_value,
    scratch,
):
    """Run steps ``step_begin <= s < step_end``; returns ``(frames written, connectivity
    first failure time or inf)``.

    ``state`` is ``(pos, prev_pos, vel, target, t_select, u_prime, traveled, gap)``;
    ``leader`` is ``(until, velocity)``; ``settings`` is ``(bound, dt, seed, step_begin,
    step_end, total_steps, record_every, graph_every, parallel)``.
    """
    pos, prev_pos, vel, target, t_select, u_prime, traveled, gap = state
    until, leader_vel = leader
    bound, dt, seed, step_begin, step_end, total_steps, record_every, graph_every, parallel = (
        settings
    )
    n_agents = pos.shape[0]
    cell = 0.0
    outer_max = 0.0
    for i in range(1, n_agents):
        cell = max(cell, table[i, RHO])
        outer_max = max(outer_max, table[i, OUTER])
    inv_cell = 1.0 / cell
    floor_gap = cell - outer_max
    u = np.zeros((n_agents, 3))
    r_now = np.full(n_agents, np.nan)
    cos_now = np.full(n_agents, np.nan)
    visited = np.zeros(n_agents, dtype=np.bool_)
    queue = np.zeros(n_agents, dtype=np.int64)
    crossers = np.zeros(n_agents, dtype=np.int64)
    resting = _resting_followers(target)
    n_resting = len(resting)
    grid_arrays = grid.build(pos, resting, inv_cell)
    window_accel = monitors[4]
    disconnected_at = math.inf
    written = 0
    for s in range(step_begin, step_end):
        t = s * dt
        if s >= 1 and n_resting > 0:
            n_resting -= select_step(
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
            )
        u[0, 0], u[0, 1], u[0, 2] = leader_velocity(until, leader_vel, t)
        step_args = (table, pos, vel, target, u_prime, u, r_now, cos_now, 1.0 / dt, 1.0 / bound)
        if parallel:
            loose = follower_step_parallel(*step_args, t, s, *monitors, first_time, first_value)
        else:
            loose = follower_step_serial(*step_args, t, s, *monitors, first_time, first_value)
        is_frame = s % record_every == 0 or s == total_steps
        if (
            loose > 0
            and disconnected_at == math.inf
            and (s % graph_every == 0 or is_frame)
            and not leader_semi_connected_grid(table, pos, inv_cell, visited, queue)
        ):
            disconnected_at = t
        if is_frame:
            record_args = (written, t, pos, u, target, r_now, cos_now, window_accel)
            if parallel:
                record_parallel(*frames, *record_args)
            else:
                record_serial(*frames, *record_args)
            written += 1
        if s < total_steps:
            if parallel:
                integrate_parallel(pos, prev_pos, vel, u, dt)
            else:
                integrate_serial(pos, prev_pos, vel, u, dt)
    return written, disconnected_at
