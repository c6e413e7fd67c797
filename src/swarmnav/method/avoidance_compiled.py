"""The safety filter of a follower and the geometry of obstacles, compiled with Numba.

A follower's constraints are half-spaces ``a . u >= b`` of commands (``a`` a unit vector):
for a sensed agent at displacement ``d`` (``h = |d| - D`` the gap, ``a = -d / |d|``) and for
an obstacle at signed distance ``s`` (``h = s - D``, ``a`` its outward normal),

    a . u >= -gamma * h + a . v_neighbour

for the leader (``v_neighbour`` its velocity as sensed over the last tick), a follower at
rest or halted and an obstacle (``v_neighbour = 0``); for another moving follower, which
takes the other half,

    a . u >= (-gamma * h + a . (v_own + v_neighbour)) / 2

with both velocities those of the last tick: the pair's two constraints add up to
``d|d|/dt >= -gamma h`` whatever those velocities were. The filtered command is the point
nearest the paper's command ``u0`` in the intersection of the half-spaces and the ball
``|u| <= U`` (Dykstra's alternating projections, :func:`safe_command`); ``u0`` itself, bit
for bit, when it meets every half-space and the ball. See docs/avoidance.md for why this
keeps the distance.
"""

from __future__ import annotations

import math

from numba import njit

CONSTRAINTS = 24
"""Most constraints a follower keeps per tick (the tightest, largest ``b``)."""
SWEEPS = 60
"""Most sweeps of Dykstra's projections per filtered command."""
FEASIBLE = 1e-12
"""m/s: a constraint counts as met within this (relative to the speed bound)."""
PLANE, SPHERE, BOX, CYLINDER = 0, 1, 2, 3


@njit(cache=True, inline="always")
def _axis_side(x, low, high):
    """How far (m) ``x`` lies outside ``[low, high]`` (negative inside: minus the distance to
    the nearer end) and the outward direction (-1 or +1)."""
    if low - x > x - high:
        return low - x, -1.0
    return x - high, 1.0


@njit(cache=True)
def obstacle_distance(row, x, y, z):
    """Signed distance (m, negative inside) from point ``(x, y, z)`` to the obstacle ``row``
    (:func:`swarmnav.method.avoidance.obstacle_row`) and the outward unit normal there (the
    gradient of the signed distance)."""
    kind = int(row[0])
    if kind == PLANE:
        nx, ny, nz = row[4], row[5], row[6]
        return nx * (x - row[1]) + ny * (y - row[2]) + nz * (z - row[3]), nx, ny, nz
    if kind == SPHERE:
        dx, dy, dz = x - row[1], y - row[2], z - row[3]
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        if r == 0.0:
            return -row[4], 0.0, 0.0, 1.0
        return r - row[4], dx / r, dy / r, dz / r
    if kind == BOX:
        qx, sx = _axis_side(x, row[1], row[4])
        qy, sy = _axis_side(y, row[2], row[5])
        qz, sz = _axis_side(z, row[3], row[6])
        return _box_like(qx, qy, qz, sx, 0.0, 0.0, 0.0, sy, 0.0, 0.0, 0.0, sz)
    # cylinder: base, unit axis, radius, height
    wx, wy, wz = x - row[1], y - row[2], z - row[3]
    ax, ay, az = row[4], row[5], row[6]
    t = wx * ax + wy * ay + wz * az
    rx, ry, rz = wx - t * ax, wy - t * ay, wz - t * az
    rho = math.sqrt(rx * rx + ry * ry + rz * rz)
    if rho > 0.0:
        ux, uy, uz = rx / rho, ry / rho, rz / rho
    else:  # on the axis: any direction across it
        ux, uy, uz = _across(ax, ay, az)
    qa, sa = _axis_side(t, 0.0, row[8])
    return _box_like(rho - row[7], qa, -math.inf, ux, uy, uz, sa * ax, sa * ay, sa * az,
                     0.0, 0.0, 0.0)  # fmt: skip


@njit(cache=True, inline="always")
def _across(ax, ay, az):
    """A unit vector perpendicular to the unit vector ``a``."""
    if abs(ax) < 0.9:
        cx, cy, cz = 0.0, az, -ay  # a x (1, 0, 0)
    else:
        cx, cy, cz = -az, 0.0, ax  # a x (0, 1, 0)
    size = math.sqrt(cx * cx + cy * cy + cz * cz)
    return cx / size, cy / size, cz / size


@njit(cache=True, inline="always")
def _box_like(q1, q2, q3, e1x, e1y, e1z, e2x, e2y, e2z, e3x, e3y, e3z):
    """Signed distance and normal of an intersection of slabs, from how far the point lies
    outside each (``q``, m) along its outward direction ``e`` (the directions orthogonal).
    Inside, the nearest face gives the normal; on ties the first slab's, then the second's."""
    o1, o2, o3 = max(q1, 0.0), max(q2, 0.0), max(q3, 0.0)
    outside = math.sqrt(o1 * o1 + o2 * o2 + o3 * o3)
    if outside > 0.0:
        nx = (o1 * e1x + o2 * e2x + o3 * e3x) / outside
        ny = (o1 * e1y + o2 * e2y + o3 * e3y) / outside
        nz = (o1 * e1z + o2 * e2z + o3 * e3z) / outside
        return outside, nx, ny, nz
    if q1 >= q2 and q1 >= q3:
        return q1, e1x, e1y, e1z
    if q2 >= q3:
        return q2, e2x, e2y, e2z
    return q3, e3x, e3y, e3z


AT_REST, FULL_SHARE, HALF_SHARE = 0, 1, 2
"""How a sensed agent shares the avoidance (:func:`agent_constraint`): it does not move (a
follower at rest or halted), it moves and does not cooperate (the leader: the follower takes
it all), it is another moving follower (each takes half)."""


@njit(cache=True, inline="always")
def in_reach(r, reach):
    """Whether an agent sensed at distance ``r`` (m) can constrain a command: within the
    filter's reach ``D + 2 U horizon`` (m; a farther one cannot bind any ``|u| <= U``)."""
    return 0.0 < r < reach


@njit(cache=True, inline="always")
def agent_constraint(dx, dy, dz, r, distance, gamma, share, ox, oy, oz, vx, vy, vz):
    """The constraint ``a . u >= b`` of an agent sensed at displacement ``d`` (m, ``r =
    |d| > 0``): returns ``(ax, ay, az, b)`` with ``a = -d / r`` and ``h = r - D``, and ``b``
    by ``share``: ``-gamma h`` (:data:`AT_REST`), ``-gamma h + a . v`` (:data:`FULL_SHARE`)
    or ``(-gamma h + a . (o + v)) / 2`` (:data:`HALF_SHARE`), with ``o`` the follower's own
    velocity and ``v`` the agent's as sensed, both over the last tick (m/s)."""
    ax, ay, az = -dx / r, -dy / r, -dz / r
    gap = r - distance
    if share == FULL_SHARE:
        return ax, ay, az, -gamma * gap + ax * vx + ay * vy + az * vz
    if share == HALF_SHARE:  # the half of the slack at the last tick's velocities
        return ax, ay, az, 0.5 * (-gamma * gap + ax * (vx + ox) + ay * (vy + oy) + az * (vz + oz))
    return ax, ay, az, -gamma * gap


@njit(cache=True, inline="always")
def add_constraint(rows, count, ax, ay, az, b):
    """Add ``a . u >= b`` to the constraints ``rows[:count]`` (columns ``ax, ay, az, b`` and
    three of work space); when full, it replaces the loosest (smallest ``b``) if tighter.
    Returns the new count."""
    if count < rows.shape[0]:
        k = count
        count += 1
    else:
        k = 0
        for e in range(1, count):
            if rows[e, 3] < rows[k, 3]:
                k = e
        if rows[k, 3] >= b:
            return count
    rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3] = ax, ay, az, b
    return count


@njit(cache=True, inline="always")
def add_obstacle_constraints(rows, count, obstacles, x, y, z, rho, reach, distance, gamma):
    """Add ``a . u >= -gamma (s - D)`` for every obstacle (rows of
    :func:`swarmnav.method.avoidance.obstacle_rows`) whose signed distance ``s`` (m) from
    the follower at ``(x, y, z)`` is at most its sensing radius ``rho`` and below the reach
    (m), ``a`` the outward normal (:func:`add_constraint`). Returns the new count."""
    for k in range(obstacles.shape[0]):
        signed, nx, ny, nz = obstacle_distance(obstacles[k], x, y, z)
        if signed > rho or signed >= reach:
            continue  # not sensed, or too far to constrain any command
        count = add_constraint(rows, count, nx, ny, nz, -gamma * (signed - distance))
    return count


@njit(cache=True)
def safe_command(ux, uy, uz, rows, count, speed):
    """The command nearest ``u0 = (ux, uy, uz)`` (m/s) that meets the constraints
    ``rows[:count]`` (:func:`add_constraint`) and ``|u| <= speed``; ``u0`` unchanged when it
    meets them all (the ball within a relative ``2 FEASIBLE``). Returns ``(vx, vy, vz, active)``.

    Dykstra's alternating projections (the half-spaces and the ball, at most :data:`SWEEPS`
    sweeps) converge to that nearest point when the sets meet; they stop once an iterate
    meets every constraint and moved less than the tolerance over its sweep (the first
    iterate that meets them all is in general not yet the nearest). If a constraint is still
    broken after them, the command is scaled towards 0, which meets every constraint with
    ``b <= 0`` (those of agents and obstacles not closer than D); constraints with ``b > 0``
    (a leader coming closer) may then stay broken, and the monitors count what follows."""
    tolerance = FEASIBLE * max(speed, 1.0)
    active = ux * ux + uy * uy + uz * uz > (speed * speed) * (1.0 + 2.0 * FEASIBLE)
    for k in range(count):
        if rows[k, 0] * ux + rows[k, 1] * uy + rows[k, 2] * uz < rows[k, 3]:
            active = True
            break
    if not active:
        return ux, uy, uz, False
    for k in range(count):
        rows[k, 4] = rows[k, 5] = rows[k, 6] = 0.0
    x, y, z = ux, uy, uz
    px = py = pz = 0.0
    for _ in range(SWEEPS):
        sx, sy, sz = x, y, z
        for k in range(count):
            ax, ay, az, b = rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3]
            yx, yy, yz = x + rows[k, 4], y + rows[k, 5], z + rows[k, 6]
            short = b - (ax * yx + ay * yy + az * yz)
            x, y, z = yx, yy, yz
            if short > 0.0:
                x, y, z = yx + short * ax, yy + short * ay, yz + short * az
            rows[k, 4], rows[k, 5], rows[k, 6] = yx - x, yy - y, yz - z
        yx, yy, yz = x + px, y + py, z + pz
        size = math.sqrt(yx * yx + yy * yy + yz * yz)
        cut = speed / size if size > speed else 1.0
        x, y, z = yx * cut, yy * cut, yz * cut
        px, py, pz = yx - x, yy - y, yz - z
        worst = max(abs(x - sx), abs(y - sy), abs(z - sz))  # a feasible iterate may still move
        for k in range(count):
            worst = max(worst, rows[k, 3] - (rows[k, 0] * x + rows[k, 1] * y + rows[k, 2] * z))
        if worst <= tolerance:
            return x, y, z, True
    scale = 1.0
    for k in range(count):
        dot = rows[k, 0] * x + rows[k, 1] * y + rows[k, 2] * z
        if dot < rows[k, 3] and dot < 0.0 and rows[k, 3] <= 0.0:
            scale = min(scale, rows[k, 3] / dot)
    return x * scale, y * scale, z * scale, True
