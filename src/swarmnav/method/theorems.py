"""Where the paper's theorems hold: Theorem 4 inside ``rho''``, and the discretisation limit.

Inside ``rho''`` (case (a)) the law is radial, ``u = a'(r - rho'') e_r``. Its derivative has a
radial part ``a' dr/dt`` and a turning part ``a'(rho'' - r) |de_r/dt|``, where ``e_r`` turns at
``|w_perp| / r`` for a target moving at ``w``. The gains of eq. (9) bound the first and not the
second, which grows like ``V^2 / rho'''``. With the target at speed ``w``, ``s = rho'' - r`` in
``[0, w/a']`` (Theorem 1) and ``phi`` the angle of the target's velocity to ``e_r``::

    |du/dt|^2 = a'^2 w^2 [(cos(phi) + a's/w)^2 + (a's/w)^2 sin(phi)^2 (w/(a' r))^2]

Its supremum is at the closest distance ``r_min = rho'' - w/a'`` (``a's = w``), and, with
``q = (w/a') / r_min``, over ``phi`` it is ``a' w g(q)`` where ``g(q) = q^2 / sqrt(q^2 - 1)``
for ``q >= sqrt(2)`` (at ``cos(phi) = 1/(q^2 - 1)``) and ``g(q) = 2`` below (head-on). For the
paper's gains (``V`` limited by ``A``, ``h = rho'' - rho'''``, ``w = V``) that is
``g(x) / (sqrt(5)(2 + sqrt(3)))`` with ``x = (rho'' - rho''')/rho'''``: above 1 once
``x > 8.2841``, i.e. ``rho''' < rho''/9.2841``. docs/method.md has the derivation.
"""

from __future__ import annotations

import math

import numpy as np

THRESHOLD_X = 8.284094940874926
"""``x = (rho'' - rho''')/rho'''`` above which the paper's gains break Theorem 4 (``V`` limited
by ``A``, ``h = rho'' - rho'''``): the root of ``g(x) = sqrt(5)(2 + sqrt(3))``."""


def turn_factor(q: np.ndarray | float) -> np.ndarray:
    """``g(q) = sup_phi sqrt((cos(phi) + 1)^2 + q^2 sin(phi)^2)``: ``q^2 / sqrt(q^2 - 1)`` for
    ``q >= sqrt(2)``, else 2 (dimensionless; ``q`` is the inner band's depth over the closest
    distance)."""
    q = np.maximum(np.asarray(q, dtype=float), math.sqrt(2.0))
    inverse = 1.0 / q  # q^2 / sqrt(q^2 - 1) = q / sqrt(1 - 1/q^2), never squaring q
    return np.where(q > math.sqrt(2.0), q / np.sqrt(1.0 - inverse * inverse), 2.0)


def inner_accel_sup(
    V: np.ndarray,
    accel: np.ndarray,
    inner: np.ndarray,
    low: np.ndarray,
    target_speed: np.ndarray | float | None = None,
) -> np.ndarray:
    """Supremum of ``|du/dt| / A`` inside ``rho''`` (case (a)), per follower.

    ``V`` (m/s) is the follower's gain of eq. (9), so ``a' = V / (rho'' - rho''')``;
    ``accel`` is ``A`` (m/s^2), ``inner`` and ``low`` are ``rho''`` and ``rho'''`` (m).
    ``target_speed`` (m/s) bounds the target's speed; by default ``V`` itself, the worst the
    rest of any swarm can make it (``U_leader = min_j V_j <= V``).
    """
    depth = inner - low
    w = V if target_speed is None else np.minimum(target_speed, V)
    reach = depth * w / V  # w / a'
    q = reach / (low + (depth - reach))  # over the closest distance rho'' - reach, unrounded
    return V * w / (depth * accel) * turn_factor(q)


def corrected_speed_cap(accel: np.ndarray, inner: np.ndarray, low: np.ndarray) -> np.ndarray:
    """The largest ``V`` (m/s) for which :func:`inner_accel_sup` is at most 1:
    ``sqrt(A (rho'' - rho''') / g(x))``, ``x = (rho'' - rho''')/rho'''``. The corrected gains
    take ``V = min(U, sqrt(A h / (sqrt(5)(2 + sqrt(3)))), this)``."""
    depth = inner - low
    return np.sqrt(accel * depth / turn_factor(depth / low))


def max_stable_dt(a: np.ndarray, a_inner: np.ndarray) -> float:
    """``1 / max_i max(a_i, a'_i)`` (s): the explicit Euler step below which every run tried
    kept the guarantees (the radial law is ``du_r/dt = -a u_r``, stable for ``a dt < 2`` and
    monotone for ``a dt < 1``)."""
    return float(1.0 / max(np.max(a), np.max(a_inner)))
