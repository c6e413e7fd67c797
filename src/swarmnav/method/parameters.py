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
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

from ..util.errors import ParameterError
from .theorems import corrected_speed_cap, inner_accel_sup, max_stable_dt

SQRT5_2_SQRT3 = math.sqrt(5.0) * (2.0 + math.sqrt(3.0))
SQRT_9_2_SQRT6 = math.sqrt(9.0 + 2.0 * math.sqrt(6.0))

GAINS = ("paper", "corrected")
"""The choices of ``[method] gains``: eq. (9) as printed, or with ``V`` capped so that
Theorem 4 holds whatever ``min_radius`` (:func:`swarmnav.method.theorems.corrected_speed_cap`)."""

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


def _columns_of(values: Mapping[str, float]) -> dict[str, np.ndarray]:
    return {name: np.array([values[name]], dtype=float) for name in PARAMETER_NAMES}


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
        problem = parameter_problem(_columns_of(self.as_dict()))
        if problem is not None:
            raise ParameterError(problem[1], problem[2])

    @classmethod
    def trusted(cls, values: Mapping[str, float]) -> Follower:
        """A follower from float parameters already checked by :func:`parameter_problem`
        (for whole tables, which are validated at once)."""
        follower = object.__new__(cls)
        for name in PARAMETER_NAMES:
            object.__setattr__(follower, name, values[name])
        return follower

    @classmethod
    def trusted_rows(cls, rows: np.ndarray) -> tuple[Follower, ...]:
        """Followers from the rows of an ``(n, 8)`` array of parameters (in the order of
        :data:`PARAMETER_NAMES`) already checked by :func:`parameter_problem`."""
        new = object.__new__
        followers = []
        for row in np.asarray(rows, dtype=float).reshape(-1, len(PARAMETER_NAMES)).tolist():
            follower = new(cls)
            follower.__dict__.update(zip(PARAMETER_NAMES, row, strict=True))  # frozen
            followers.append(follower)
        return tuple(followers)

    @cached_property
    def gains(self) -> Gains:
        """The derived gains ``h, V, a, a', l`` of eq. (9)."""
        return self.gains_for("paper")

    def gains_for(self, gains: str) -> Gains:
        """The derived gains under one of :data:`GAINS` (``"paper"``: :attr:`gains`)."""
        columns = gain_columns(_columns_of(self.as_dict()), gains)
        return Gains(**{name: float(values[0]) for name, values in columns.items()})

    def as_dict(self) -> dict[str, float]:
        """The eight parameters by name."""
        return {name: getattr(self, name) for name in PARAMETER_NAMES}


def parameter_problem(columns: Mapping[str, np.ndarray]) -> tuple[int, str, str] | None:
    """The first rule broken by followers given as columns, or None.

    ``columns`` maps each of :data:`PARAMETER_NAMES` to an array of finite numbers over
    followers. Returns ``(row, field, rule)`` for the earliest row breaking a rule. The rules:
    ``0 < min_radius < inner_radius < outer_radius < sensing_radius``, ``max_speed > 0``,
    ``max_accel > 0``, ``|k| <= 1``, ``|sigma| <= 1``.
    """
    checks: list[Check] = []
    low = columns["min_radius"]
    checks.append(("min_radius", low <= 0, lambda r: f"must be > 0 (got {low[r]:g})"))
    order = ("min_radius", "inner_radius", "outer_radius", "sensing_radius")
    for smaller, larger in itertools.pairwise(order):
        lo, hi = columns[smaller], columns[larger]

        def rule(r: int, lo=lo, hi=hi, larger=larger) -> str:
            return f"must be smaller than {larger} ({lo[r]:g} >= {hi[r]:g})"

        checks.append((smaller, ~(lo < hi), rule))
    for name in ("max_speed", "max_accel"):
        v = columns[name]
        checks.append((name, v <= 0, lambda r, v=v: f"must be > 0 (got {v[r]:g})"))
    for name in ("k", "sigma"):
        v = columns[name]
        checks.append(
            (name, np.abs(v) > 1, lambda r, v=v, n=name: f"must satisfy |{n}| <= 1 (got {v[r]:g})")
        )
    for name in ("sensing_radius", "max_speed", "max_accel"):
        v = columns[name]
        checks.append(
            (name, v > MAX_SCALE, lambda r, v=v: f"too large (got {v[r]:g}, at most {MAX_SCALE:g})")
        )
    problem = _first(checks)
    return problem if problem is not None else _first(_gain_checks(columns))


MAX_SCALE = 1e15
"""Largest radius (m), speed (m/s) or acceleration (m/s^2) accepted: beyond it, squares of
distances and the gains leave the range where floating point is exact enough."""

_TINY = float(np.finfo(float).tiny)


Check = tuple[str | np.ndarray, np.ndarray, Callable[[int], str]]
"""A rule over followers: the field (or one per follower), where it is broken, the message."""


def _first(checks: list[Check]) -> tuple[int, str, str] | None:
    broken = np.stack([bad for _, bad, _ in checks])
    rows = np.flatnonzero(broken.any(axis=0))
    if len(rows) == 0:
        return None
    row = int(rows[0])
    field, _, describe = checks[int(np.argmax(broken[:, row]))]
    return row, str(field if isinstance(field, str) else field[row]), describe(row)


def _gain_checks(columns: Mapping[str, np.ndarray]) -> list[Check]:
    """Rules on the gains of eq. (9), for parameters that pass the basic rules: each gain
    (and ``V**2``, the band gain ``2 l / (rho' - rho'')``) is a normal float, neither 0,
    subnormal nor infinite. A broken one is blamed on the parameter that sets it."""
    with np.errstate(all="ignore"):
        gains = gain_columns(columns)
        band = 2.0 * gains["l"] / (columns["outer_radius"] - columns["inner_radius"])
        quantities = {"h": gains["h"], "V": gains["V"], "V²": gains["V"] ** 2}
        quantities |= {"a": gains["a"], "a'": gains["a_inner"], "l": gains["l"], "band": band}
        depth = columns["inner_radius"] - columns["min_radius"]
        quantities["x"] = depth / columns["min_radius"]  # of Theorem 4 (method/theorems.py)
    speed_limited = columns["max_speed"] <= gains["V"]
    blame = {
        "h": np.where(
            columns["sensing_radius"] - columns["outer_radius"] == gains["h"],
            "outer_radius",
            "min_radius",
        ),
        "V": np.where(speed_limited, "max_speed", "max_accel"),
        "V²": np.where(speed_limited, "max_speed", "max_accel"),
        "a": np.full(len(gains["h"]), "outer_radius"),
        "a'": np.full(len(gains["h"]), "min_radius"),
        "l": np.full(len(gains["h"]), "inner_radius"),
        "band": np.full(len(gains["h"]), "inner_radius"),
        "x": np.full(len(gains["h"]), "min_radius"),
    }
    checks: list[Check] = []
    for name, values in quantities.items():
        symbol = {
            "band": "the band gain 2 l / (rho' - rho'')",
            "V²": "V",
            "x": "x = (rho'' - rho''') / rho'''",
        }.get(name, name)
        for bad, rule in (
            (~(values >= _TINY), f"too small, {symbol} underflows"),
            (~(values <= 1.0 / _TINY), f"too large, {symbol} overflows"),
        ):
            checks.append((blame[name], bad, lambda r, rule=rule: rule))
    return checks


def gain_columns(columns: Mapping[str, np.ndarray], gains: str = "paper") -> dict[str, np.ndarray]:
    """The gains of eq. (9) for followers given as columns: ``h`` (m), ``V`` (m/s), ``a`` and
    ``a_inner`` (1/s), ``l``; each an array over followers. ``gains`` is one of :data:`GAINS`:
    ``"corrected"`` also caps ``V`` by :func:`swarmnav.method.theorems.corrected_speed_cap`."""
    if gains not in GAINS:
        raise ParameterError("gains", f"must be one of {', '.join(GAINS)} (got {gains!r})")
    rho, outer = columns["sensing_radius"], columns["outer_radius"]
    inner, low = columns["inner_radius"], columns["min_radius"]
    accel = columns["max_accel"]
    h = np.minimum(rho - outer, inner - low)
    V = np.minimum(columns["max_speed"], np.sqrt(accel * h / SQRT5_2_SQRT3))
    if gains == "corrected":
        V = np.minimum(V, corrected_speed_cap(accel, inner, low))
    l = np.minimum(1.0, (outer - inner) * accel / (2.0 * SQRT_9_2_SQRT6 * V**2))  # noqa: E741
    return {"h": h, "V": V, "a": V / (rho - outer), "a_inner": V / (inner - low), "l": l}


def leader_speed_bound(followers: Sequence[Follower]) -> float:
    """``U_leader = min_i V_i`` (eq. 2), in m/s: the fastest the leader may go."""
    if not followers:
        raise ParameterError("followers", "at least one follower is needed")
    return table_leader_speed_bound(parameter_table(followers))


def table_leader_speed_bound(table: np.ndarray) -> float:
    """``U_leader = min_i V_i`` (eq. 2), in m/s, of followers given as a parameter table."""
    return float(table[1:, V].min())


def table_accel_sup(table: np.ndarray) -> np.ndarray:
    """Theorem 4's supremum of ``|du/dt| / A`` inside ``rho''`` for every follower of a
    parameter table, shape ``(n,)``, with the gains the table holds
    (:func:`swarmnav.method.theorems.inner_accel_sup`)."""
    rows = table[1:]
    return inner_accel_sup(rows[:, V], rows[:, A], rows[:, INNER], rows[:, MIN])


def table_max_stable_dt(table: np.ndarray) -> float:
    """``1 / max_i max(a_i, a'_i)`` (s) of a parameter table's gains
    (:func:`swarmnav.method.theorems.max_stable_dt`)."""
    return max_stable_dt(table[1:, A_OUT], table[1:, A_IN])


# Column layout of the parameter table used by the array kernels (row 0 is the leader).
RHO, OUTER, INNER, MIN, U, A, K, SIGMA, A_OUT, A_IN, L, V, BAND_GAIN, K_PHI = range(14)
N_COLUMNS = 14


def parameter_table(followers: Sequence[Follower], gains: str = "paper") -> np.ndarray:
    """Followers as a struct-of-arrays table, shape ``(n + 1, N_COLUMNS)``.

    Row ``i`` is follower ``i`` (1-based, as in the paper); row 0 stands for the leader and is
    all zeros. Columns: ``RHO, OUTER, INNER, MIN, U, A, K, SIGMA`` (the parameters), then the
    gains ``A_OUT`` (a), ``A_IN`` (a'), ``L`` (l) and ``V``, and two constants of the law:
    ``BAND_GAIN`` (``2 l / (rho' - rho'')``, 1/m) and ``K_PHI`` (``sqrt(1 - k^2)``).
    ``gains`` is one of :data:`GAINS`.
    """
    values = np.array(list(map(operator.attrgetter(*PARAMETER_NAMES), followers)), dtype=float)
    columns = dict(zip(PARAMETER_NAMES, values.reshape(-1, 8).T, strict=True))
    return table_from_columns(columns, gains)


def table_from_columns(columns: Mapping[str, np.ndarray], gains: str = "paper") -> np.ndarray:
    """:func:`parameter_table` for followers given as validated columns."""
    n = len(columns["sensing_radius"])
    table = np.zeros((n + 1, N_COLUMNS))
    for col, name in enumerate(PARAMETER_NAMES):
        table[1:, col] = columns[name]
    derived = gain_columns(columns, gains)
    table[1:, A_OUT], table[1:, A_IN] = derived["a"], derived["a_inner"]
    table[1:, L], table[1:, V] = derived["l"], derived["V"]
    band = columns["outer_radius"] - columns["inner_radius"]
    table[1:, BAND_GAIN] = 2.0 * derived["l"] / band
    table[1:, K_PHI] = np.sqrt(1.0 - columns["k"] ** 2)
    return table
