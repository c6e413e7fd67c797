"""The control law (eqs. 3-9) compiled with Numba, on scalars: the twin of :mod:`.law`.

The engine calls it inside its time loop; tests hold it to the plain law to 1e-9.
"""

from __future__ import annotations

import math

from numba import njit

from .parameters import A_IN, A_OUT, BAND_GAIN, INNER, K_PHI, OUTER, SIGMA, K

SAME_PLACE = 1e-150
"""m: at or below this distance the direction to the target is not defined (its squares
underflow), and the radial term is zero, as at r = 0."""


@njit(cache=True, inline="always", error_model="numpy")
def law(outer, inner, a, a_inner, band_gain, k, k_phi, sigma, dx, dy, dz, u_prime):
    """The control law for one follower; see :func:`swarmnav.method.law.law_terms` for the symbols.

    ``band_gain`` is ``2 l / (rho' - rho'')`` and ``k_phi`` is ``sqrt(1 - k^2)`` (columns
    ``BAND_GAIN`` and ``K_PHI`` of the parameter table). Returns
    ``(vx, vy, vz, new_u_prime, r, cos_theta)``; "up" is ``(0, 0, 1)``. Cases (b) and (c)
    are one expression: ``min(r - rho'', rho' - r)`` picks the right one either side of
    the middle of the band.
    """
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    inv_r = 1.0 / r if r > SAME_PLACE else 0.0
    ex, ey, ez = dx * inv_r, dy * inv_r, dz * inv_r
    if r <= inner:
        u_r = a_inner * (r - inner)
        u_prime = max(u_prime, -u_r)
        c = 0.0
    elif r >= outer:
        u_r = a * (r - outer)
        u_prime = max(u_prime, u_r)
        # r < rho' + U'/(2a) is 2 u_r < U', as u_r = a (r - rho')
        c = sigma * u_r if 2.0 * u_r < u_prime else sigma * (u_prime - u_r)
    else:
        u_r = 0.0
        c = band_gain * sigma * u_prime * min(r - inner, outer - r)
    c_theta = k * c
    c_phi = k_phi * c
    # sin(theta) e_theta = cos(theta) e_r - e_z ; sin(theta) e_phi = e_z x e_r = (-ey, ex, 0)
    vx = u_r * ex + c_theta * (ez * ex) - c_phi * ey
    vy = u_r * ey + c_theta * (ez * ey) + c_phi * ex
    vz = u_r * ez + c_theta * (ez * ez - 1.0)
    return vx, vy, vz, u_prime, r, ez


@njit(cache=True, inline="always", error_model="numpy")
def law_row(table, i, dx, dy, dz, u_prime):
    """:func:`law` for follower ``i``, its parameters from row ``i`` of the parameter table
    (:func:`swarmnav.method.parameters.parameter_table`)."""
    return law(
        table[i, OUTER],
        table[i, INNER],
        table[i, A_OUT],
        table[i, A_IN],
        table[i, BAND_GAIN],
        table[i, K],
        table[i, K_PHI],
        table[i, SIGMA],
        dx,
        dy,
        dz,
        u_prime,
    )
