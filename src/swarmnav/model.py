"""Followers, their derived gains and the leader speed bound (eqs. 2 and 9).

Symbols of the paper and their names here:

=========  ==================  ============================================
symbol     attribute           meaning
=========  ==================  ============================================
rho        ``sensing_radius``  sensing range, m
rho'       ``outer_radius``    outer switching radius, m
rho''      ``inner_radius``    inner switching radius, m
rho'''     ``min_radius``      lowest allowed distance to the target, m
U          ``max_speed``       maximum speed, m/s
A          ``max_accel``       maximum acceleration, m/s^2
k          ``k``               split of the tangential input, in [-1, 1]
sigma      ``sigma``           spread of the swarm, in [-1, 1]
=========  ==================  ============================================
"""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from .errors import ParameterError

SQRT5_2_SQRT3 = math.sqrt(5.0) * (2.0 + math.sqrt(3.0))
SQRT_9_2_SQRT6 = math.sqrt(9.0 + 2.0 * math.sqrt(6.0))

PARAMETER_NAMES = (
    "sensing_radius",
    "outer_radius",
    "inner_radius",
    "min_radius",
    "max_speed",
    "max_accel",
    "k",
    "sigma",
)


@dataclass(frozen=True)
class Gains:
    """Gains derived from a follower's parameters (eq. 9).

    ``h`` (m), ``V`` (m/s, the follower's share of the leader bound), ``a`` (1/s, outer gain),
    ``a_inner`` (1/s, ``a'``, inner gain), ``l`` (dimensionless, tangential scale).
    """

    h: float
    V: float
    a: float
    a_inner: float
    l: float  # noqa: E741 - the paper's symbol


@dataclass(frozen=True)
class Follower:
    """One follower's parameters, validated on construction.

    Raises :class:`ParameterError` (a ``ValueError``) naming the field and the rule broken.
    """

    sensing_radius: float
    outer_radius: float
    inner_radius: float
    min_radius: float
    max_speed: float
    max_accel: float
    k: float
    sigma: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise ParameterError(f.name, f"must be a number (got {value!r})")
            if not math.isfinite(value):
                raise ParameterError(f.name, f"must be finite (got {value!r})")
            object.__setattr__(self, f.name, float(value))
        self._check_rules()

    def _check_rules(self) -> None:
        if self.min_radius <= 0:
            raise ParameterError("min_radius", f"must be > 0 (got {self.min_radius:g})")
        order = ("min_radius", "inner_radius", "outer_radius", "sensing_radius")
        for smaller, larger in itertools.pairwise(order):
            lo, hi = getattr(self, smaller), getattr(self, larger)
            if not lo < hi:
                raise ParameterError(smaller, f"must be smaller than {larger} ({lo:g} >= {hi:g})")
        for name in ("max_speed", "max_accel"):
            if getattr(self, name) <= 0:
                raise ParameterError(name, f"must be > 0 (got {getattr(self, name):g})")
        for name in ("k", "sigma"):
            if abs(getattr(self, name)) > 1:
                raise ParameterError(
                    name, f"must satisfy |{name}| <= 1 (got {getattr(self, name):g})"
                )

    @cached_property
    def gains(self) -> Gains:
        """The derived gains ``h, V, a, a', l`` of eq. (9)."""
        h = min(self.sensing_radius - self.outer_radius, self.inner_radius - self.min_radius)
        V = min(self.max_speed, math.sqrt(self.max_accel * h / SQRT5_2_SQRT3))
        a = V / (self.sensing_radius - self.outer_radius)
        a_inner = V / (self.inner_radius - self.min_radius)
        l = min(  # noqa: E741
            1.0,
            (self.outer_radius - self.inner_radius)
            * self.max_accel
            / (2.0 * SQRT_9_2_SQRT6 * V**2),
        )
        return Gains(h=h, V=V, a=a, a_inner=a_inner, l=l)

    def as_dict(self) -> dict[str, float]:
        """The eight parameters by name."""
        return {name: getattr(self, name) for name in PARAMETER_NAMES}


def leader_speed_bound(followers: Sequence[Follower]) -> float:
    """``U_leader = min_i V_i`` (eq. 2), in m/s: the fastest the leader may go."""
    if not followers:
        raise ParameterError("followers", "at least one follower is needed")
    return min(f.gains.V for f in followers)


# Column layout of the parameter table used by the array kernels (row 0 is the leader).
RHO, OUTER, INNER, MIN, U, A, K, SIGMA, A_OUT, A_IN, L, V = range(12)
N_COLUMNS = 12


def parameter_table(followers: Sequence[Follower]) -> np.ndarray:
    """Followers as a struct-of-arrays table, shape ``(n + 1, N_COLUMNS)``.

    Row ``i`` is follower ``i`` (1-based, as in the paper); row 0 stands for the leader and is
    all zeros. Columns: ``RHO, OUTER, INNER, MIN, U, A, K, SIGMA`` (the parameters), then the
    gains ``A_OUT`` (a), ``A_IN`` (a'), ``L`` (l) and ``V``.
    """
    table = np.zeros((len(followers) + 1, N_COLUMNS))
    for i, f in enumerate(followers, start=1):
        g = f.gains
        table[i, :8] = [getattr(f, name) for name in PARAMETER_NAMES]
        table[i, A_OUT], table[i, A_IN], table[i, L], table[i, V] = g.a, g.a_inner, g.l, g.V
    return table
