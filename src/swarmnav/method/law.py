"""The control law (eqs. 3-9) in plain Python: the reference meaning of the law.

The compiled engine (:func:`swarmnav.method.law_compiled.law`) implements the same law and is tested
against this module. Spherical basis vectors are never formed: every tangential term carries a
factor ``sin(theta)``, and ``sin(theta) e_theta = cos(theta) e_r - up`` and
``sin(theta) e_phi = up x e_r`` are smooth everywhere, so the law has no singular direction.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .parameters import Follower

E_Z = (0.0, 0.0, 1.0)
SAME_PLACE = 1e-150
"""m: at or below this distance the direction to the target is not defined (its squares
underflow), and the radial term is zero, as at r = 0."""


def radial_speed(r: float, outer_radius: float, inner_radius: float, a: float, a_inner: float):
    """``u_r`` (m/s) at distance ``r`` (m): ``a'(r - rho'')`` inside ``rho''``, ``a(r - rho')``
    outside ``rho'``, zero in the band between."""
    if r <= inner_radius:
        return a_inner * (r - inner_radius)
    if r >= outer_radius:
        return a * (r - outer_radius)
    return 0.0


def tangential_coefficient(
    r: float,
    outer_radius: float,
    inner_radius: float,
    a: float,
    l: float,  # noqa: E741
    sigma: float,
    u_r: float,
    u_prime: float,
) -> float:
    """``c`` with ``u_theta = k c sin(theta)`` and ``u_phi = sqrt(1 - k^2) c sin(theta)``.

    Cases (a)-(e) of docs/method.md; ``u_prime`` is ``U'`` already updated with ``|u_r|``.
    """
    if r <= inner_radius:
        return 0.0
    band = outer_radius - inner_radius
    if r < 0.5 * (inner_radius + outer_radius):
        return 2.0 * l * sigma * u_prime * (r - inner_radius) / band
    if r < outer_radius:
        return 2.0 * l * sigma * u_prime * (outer_radius - r) / band
    if r < outer_radius + u_prime / (2.0 * a):
        return sigma * u_r
    return sigma * (u_prime - u_r)


def law_terms(
    outer_radius: float,
    inner_radius: float,
    a: float,
    a_inner: float,
    l: float,  # noqa: E741
    k: float,
    sigma: float,
    displacement: tuple[float, float, float],
    u_prime: float,
    up: tuple[float, float, float] = E_Z,
) -> tuple[tuple[float, float, float], float, float, float]:
    """The law on plain floats: ``(velocity, new_u_prime, r, cos_theta)``.

    ``displacement`` is ``x_target - x_follower`` (m); ``up`` a unit vector; gains as in
    :class:`swarmnav.Gains`. ``U'`` is updated with ``|u_r|`` before the tangential terms.
    """
    dx, dy, dz = displacement
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    ex, ey, ez = (dx / r, dy / r, dz / r) if r > SAME_PLACE else (0.0, 0.0, 0.0)
    ux, uy, uz = up
    cos_theta = ex * ux + ey * uy + ez * uz
    u_r = radial_speed(r, outer_radius, inner_radius, a, a_inner)
    u_prime = max(u_prime, abs(u_r))
    c = tangential_coefficient(r, outer_radius, inner_radius, a, l, sigma, u_r, u_prime)
    c_theta, c_phi = k * c, math.sqrt(1.0 - k * k) * c
    # sin(theta) e_theta = cos(theta) e_r - up ; sin(theta) e_phi = up x e_r
    velocity = (
        u_r * ex + c_theta * (cos_theta * ex - ux) + c_phi * (uy * ez - uz * ey),
        u_r * ey + c_theta * (cos_theta * ey - uy) + c_phi * (uz * ex - ux * ez),
        u_r * ez + c_theta * (cos_theta * ez - uz) + c_phi * (ux * ey - uy * ex),
    )
    return velocity, u_prime, r, cos_theta


def control_law(
    follower: Follower,
    displacement: ArrayLike,
    u_prime: float,
    up: ArrayLike | None = None,
    gains: str = "paper",
) -> tuple[np.ndarray, float]:
    """Velocity command of one follower (eqs. 3-8).

    Parameters
    ----------
    follower : Follower
        The follower's parameters.
    displacement : array_like, shape (3,)
        ``x_target - x_follower`` in m.
    u_prime : float
        ``U'``, the running maximum of ``|u_r|`` (m/s) before this step; 0 at selection.
    up : array_like, shape (3,), optional
        The "up" direction ``e_z`` in the frame of ``displacement`` (normalised here);
        default ``(0, 0, 1)``.
    gains : {"paper", "corrected"}
        The gains of eq. 9 as printed, or the corrected ones that keep Theorem 4 whatever
        ``min_radius`` (docs/method.md); a scenario's ``[method] gains``.

    Returns
    -------
    velocity : ndarray, shape (3,)
        ``u_i`` in m/s, in the frame of ``displacement``.
    new_u_prime : float
        ``U'`` after this step: ``max(u_prime, |u_r|)``.
    """
    d = _vector(displacement, "displacement")
    if not math.isfinite(u_prime) or u_prime < 0:
        raise ValueError(f"u_prime must be a finite number >= 0 (got {u_prime!r})")
    up_unit = E_Z if up is None else _unit(_vector(up, "up"))
    g = follower.gains if gains == "paper" else follower.gains_for(gains)
    velocity, new_u_prime, _, _ = law_terms(
        follower.outer_radius,
        follower.inner_radius,
        g.a,
        g.a_inner,
        g.l,
        follower.k,
        follower.sigma,
        d,
        float(u_prime),
        up_unit,
    )
    return np.array(velocity), new_u_prime


def _vector(value: ArrayLike, name: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(c) for c in np.asarray(value, dtype=float).reshape(3))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 3 numbers (got {value!r})") from None
    if not all(math.isfinite(c) for c in (x, y, z)):
        raise ValueError(f"{name} must be finite (got {value!r})")
    return x, y, z


def _unit(v: tuple[float, float, float]) -> tuple[float, float, float]:
    norm = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    if norm == 0.0:
        raise ValueError("up must be a non-zero vector")
    return v[0] / norm, v[1] / norm, v[2] / norm
