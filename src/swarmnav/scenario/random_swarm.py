"""Random heterogeneous swarms, for studies and tests.

Each parameter is drawn independently and uniformly; the radii as fractions of the next larger
one, so the order ``0 < rho''' < rho'' < rho' < rho`` always holds:

==================  ==========================================  ====================
parameter           draw                                        default range
==================  ==========================================  ====================
``sensing_radius``  uniform                                     ``(6.0, 10.0)`` m
``outer_radius``    ``sensing_radius`` x uniform                ``(0.6, 0.85)``
``inner_radius``    ``outer_radius`` x uniform                  ``(0.5, 0.8)``
``min_radius``      ``inner_radius`` x uniform                  ``(0.3, 0.7)``
``max_speed``       uniform                                     ``(0.5, 1.0)`` m/s
``max_accel``       uniform                                     ``(1.0, 3.0)`` m/s^2
``k``               uniform                                     ``(-1.0, 1.0)``
``sigma``           uniform                                     ``(-1.0, 1.0)``
==================  ==========================================  ====================
"""

from __future__ import annotations

import numpy as np

from ..method.parameters import PARAMETER_NAMES, Follower, parameter_problem
from ..util.errors import ParameterError

DEFAULT_RANGES: dict[str, tuple[float, float]] = dict(
    zip(
        PARAMETER_NAMES,
        [
            (6.0, 10.0),
            (0.6, 0.85),
            (0.5, 0.8),
            (0.3, 0.7),
            (0.5, 1.0),
            (1.0, 3.0),
            (-1.0, 1.0),
            (-1.0, 1.0),
        ],
        strict=True,
    )
)
"""Each parameter's default range, in the order of :data:`PARAMETER_NAMES` (the table above)."""
MAX_RANDOM_FOLLOWERS = 10_000_000
"""Most followers drawn at once (``[followers] random.n``, ``swarmnav generate --n``)."""
_FRACTION_OF = {
    "outer_radius": "sensing_radius",
    "inner_radius": "outer_radius",
    "min_radius": "inner_radius",
}


def random_followers(n: int, seed: int = 0, **ranges: tuple[float, float]) -> list[Follower]:
    """``n`` random followers; keyword arguments override :data:`DEFAULT_RANGES` by name
    (a range ``(lo, hi)``; ``(x, x)`` fixes the value). Fractions for the three inner radii
    must lie in (0, 1)."""
    if not 1 <= n <= MAX_RANDOM_FOLLOWERS:
        raise ParameterError("n", f"must be from 1 to {MAX_RANDOM_FOLLOWERS} (got {n})")
    unknown = set(ranges) - set(DEFAULT_RANGES)
    if unknown:
        raise ParameterError(sorted(unknown)[0], "is not a follower parameter")
    spans = {**DEFAULT_RANGES, **ranges}
    for name, (lo, hi) in spans.items():
        if not lo <= hi:
            raise ParameterError(name, f"range must have low <= high (got {lo:g} > {hi:g})")
        if not np.isfinite(hi - lo):
            raise ParameterError(name, f"range must be finite and narrower (got {lo:g}..{hi:g})")
        if name in _FRACTION_OF and not 0.0 < lo <= hi < 1.0:
            raise ParameterError(name, f"fraction range must lie in (0, 1) (got {lo:g}..{hi:g})")
    rng = np.random.default_rng(seed)
    draws = {name: rng.uniform(lo, hi, size=n) for name, (lo, hi) in spans.items()}
    for name, parent in _FRACTION_OF.items():
        draws[name] = draws[name] * draws[parent]
    problem = parameter_problem(draws)
    if problem is not None:
        raise ParameterError(problem[1], f"{problem[2]} for the ranges given")
    return list(Follower.trusted_rows(np.column_stack([draws[name] for name in PARAMETER_NAMES])))
