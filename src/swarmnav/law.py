"""The control law (eqs. 3-9) in plain NumPy: the reference meaning of the law.

The compiled engine (:mod:`swarmnav.kernels`) implements the same law on scalars and is tested
against this module. Spherical basis vectors are never formed: every tangential term carries a
factor ``sin(theta)``, and ``sin(theta) e_theta = cos(theta) e_r - up`` and
``sin(theta) e_phi = up x e_r`` are smooth everywhere, so the law has no singular direction.
"""

from __future__ import annotations

import numpy as np

from .model import Follower

E_Z = np.array([0.0, 0.0, 1.0])


def law_arrays(
    outer_radius: np.ndarray,
    inner_radius: np.ndarray,
    a: np.ndarray,
    a_inner: np.ndarray,
    l: np.ndarray,  # noqa: E741
    k: np.ndarray,
    sigma: np.ndarray,
    displacement: np.ndarray,
    u_prime: np.ndarray,
    up: np.ndarray = E_Z,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The law for ``m`` followers at once.

    Parameters are arrays of shape ``(m,)``: ``outer_radius`` (rho', m), ``inner_radius``
    (rho'', m), ``a`` and ``a_inner`` (a and a', 1/s), ``l``, ``k``, ``sigma``;
    ``displacement`` is ``x_target - x_follower``, shape ``(m, 3)`` in m; ``u_prime`` is the
    running maximum ``U'`` (m/s) before this evaluation; ``up`` the unit "up" vector.

    Returns ``velocity`` (m, 3) in m/s, the updated ``U'`` (m,), ``r`` (m,) and
    ``cos(theta)`` (m,).
    """
    r = np.sqrt(np.einsum("ij,ij->i", displacement, displacement))
    safe_r = np.where(r > 0.0, r, 1.0)
    e_r = np.where((r > 0.0)[:, None], displacement / safe_r[:, None], 0.0)
    cos_theta = e_r @ up

    u_r = np.where(
        r <= inner_radius,
        a_inner * (r - inner_radius),
        np.where(r >= outer_radius, a * (r - outer_radius), 0.0),
    )
    u_prime = np.maximum(u_prime, np.abs(u_r))
    band = outer_radius - inner_radius
    mid = 0.5 * (inner_radius + outer_radius)
    coefficient = np.select(
        [
            r <= inner_radius,
            r < mid,
            r < outer_radius,
            r < outer_radius + u_prime / (2.0 * a),
        ],
        [
            0.0,
            2.0 * l * sigma * u_prime * (r - inner_radius) / band,
            2.0 * l * sigma * u_prime * (outer_radius - r) / band,
            sigma * u_r,
        ],
        default=sigma * (u_prime - u_r),
    )
    sin_e_theta = cos_theta[:, None] * e_r - up
    sin_e_phi = np.cross(up, e_r)
    velocity = (
        u_r[:, None] * e_r
        + (k * coefficient)[:, None] * sin_e_theta
        + (np.sqrt(1.0 - k * k) * coefficient)[:, None] * sin_e_phi
    )
    return velocity, u_prime, r, cos_theta


def control_law(
    follower: Follower,
    displacement: np.ndarray,
    u_prime: float,
    up: np.ndarray | None = None,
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
        The "up" direction ``e_z`` in the frame of ``displacement``; default ``(0, 0, 1)``.

    Returns
    -------
    velocity : ndarray, shape (3,)
        ``u_i`` in m/s, in the frame of ``displacement``.
    new_u_prime : float
        ``U'`` after this step (``max(u_prime, |u_r|)``).
    """
    d = np.asarray(displacement, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise ValueError(f"displacement must be 3 finite numbers (got {displacement!r})")
    if not np.isfinite(u_prime) or u_prime < 0:
        raise ValueError(f"u_prime must be a finite number >= 0 (got {u_prime!r})")
    up_vec = E_Z if up is None else _unit(up)
    g = follower.gains
    velocity, new_u_prime, _, _ = law_arrays(
        *(np.array([value]) for value in (follower.outer_radius, follower.inner_radius)),
        np.array([g.a]),
        np.array([g.a_inner]),
        np.array([g.l]),
        np.array([follower.k]),
        np.array([follower.sigma]),
        d[None, :],
        np.array([float(u_prime)]),
        up_vec,
    )
    return velocity[0], float(new_u_prime[0])


def _unit(vector: np.ndarray) -> np.ndarray:
    v = np.asarray(vector, dtype=float)
    norm = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"up must be a non-zero finite 3-vector (got {vector!r})")
    return v / norm
