"""Limits checked before any work: the step count, how far agents can travel, seeds, and the
gains of eq. (9) that would underflow or overflow; each refused by name on one side of its
boundary and accepted on the other."""

from __future__ import annotations

import math
import sys
import warnings
from typing import Any

import pytest
from helpers import table_1_row

from swarmnav.method.parameters import BAND_GAIN, MAX_SCALE, Follower, parameter_table
from swarmnav.scenario.scenario import scenario_from_dict
from swarmnav.scenario.schema import MAX_COORDINATE, MAX_SEED, MAX_STEPS
from swarmnav.util.errors import ParameterError, ScenarioError

SOURCE = "limits.toml"

# Table 1, follower 1: h = min(9 - 7, 4 - 2) = 2 m; sqrt(A h / (sqrt5 (2 + sqrt3))) = 0.692 m/s
# > U = 0.6 m/s, so V = U = 0.6 m/s and the leader bound is 0.6 m/s.
ROW_1 = table_1_row(1)


def one_follower(dt: float = 0.01, duration: float = 2.0, seed: int = 0) -> dict[str, Any]:
    return {
        "simulation": {"dt": dt, "duration": duration, "seed": seed},
        "leader": {"segments": [{"until": 1.0, "direction": [1.0, 0.0, 0.0]}]},
        "followers": [dict(ROW_1)],
    }


def refused(data: dict[str, Any]) -> ScenarioError:
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, SOURCE)
    return caught.value


def test_dt_longer_than_duration_is_refused_and_equal_is_one_step() -> None:
    error = refused(one_follower(dt=2.5, duration=2.0))
    assert error.field == "simulation.dt"
    assert "must not exceed duration" in error.rule
    assert scenario_from_dict(one_follower(dt=2.0, duration=2.0), SOURCE).steps == 1


def test_step_count_limit() -> None:
    dt = 2.0**-20  # duration = MAX_STEPS * dt is exact: MAX_STEPS steps
    error = refused(one_follower(dt=dt, duration=2.0 * MAX_STEPS * dt))
    assert error.field == "simulation"
    assert f"{2 * MAX_STEPS:.3g} steps" in error.rule
    assert scenario_from_dict(one_follower(dt=dt, duration=MAX_STEPS * dt), SOURCE)


@pytest.mark.parametrize("dt, duration", [(1e-300, 60.0), (1.0, 1e308), (1e-320, 1.0)])
def test_edges_of_floating_point_are_refused_without_a_warning(dt: float, duration: float):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        error = refused(one_follower(dt=dt, duration=duration))
    assert error.field == "simulation"


def test_travel_beyond_the_coordinates_is_refused() -> None:
    # at V = 0.6 m/s: 2e9 s reaches 1.2e9 m > 1e9 m; 1e9 s reaches 6e8 m
    error = refused(one_follower(dt=1.0, duration=2e9))
    assert error.field == "simulation.duration"
    assert f"{MAX_COORDINATE:g} m" in error.rule
    assert scenario_from_dict(one_follower(dt=1.0, duration=1e9), SOURCE)


def test_seed_fits_64_bits() -> None:
    assert refused(one_follower(seed=MAX_SEED + 1)).field == "simulation.seed"
    assert scenario_from_dict(one_follower(seed=MAX_SEED), SOURCE).seed == MAX_SEED


def follower(**changes: float) -> Follower:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # refused by a rule, never by a NumPy warning
        return Follower(**{**ROW_1, **changes})


def refused_follower(**changes: float) -> str:
    with pytest.raises(ParameterError) as caught:
        follower(**changes)
    return str(caught.value)


def test_a_speed_whose_square_underflows_is_refused() -> None:
    # V = U; V**2 = 1e-320 is subnormal, 1e-300 is normal
    assert refused_follower(max_speed=1e-160) == "max_speed: too small, V underflows"
    assert follower(max_speed=1e-150).gains.V == 1e-150


def test_an_acceleration_whose_gain_underflows_is_refused() -> None:
    # V = sqrt(A h / (sqrt5 (2 + sqrt3))) < U: A = 1e-310 gives V**2 = 2.4e-311 (subnormal)
    assert refused_follower(max_accel=1e-310) == "max_accel: too small, V underflows"
    assert math.isclose(follower(max_accel=1e-300).gains.V, 4.8955188e-151, rel_tol=1e-7)


def test_radii_at_the_bottom_of_floating_point() -> None:
    tiny = {"sensing_radius": 4.0, "outer_radius": 3.0, "inner_radius": 2.0, "min_radius": 1.0}
    # h = 1e-310 is subnormal; at 1e-300 every gain is a normal number
    rule = refused_follower(**{k: v * 1e-310 for k, v in tiny.items()})
    assert rule == "outer_radius: too small, h underflows"
    accepted = follower(**{k: v * 1e-300 for k, v in tiny.items()})
    assert accepted.gains.h == pytest.approx(1e-300)


def test_a_gain_of_exactly_the_smallest_normal_float_is_accepted() -> None:
    # radii 6, 5, 2, 1 times the smallest normal float: h = min(rho - rho', rho'' - rho''')
    # is that float exactly, normal, so accepted (A = 100 keeps V**2 and the band gain normal)
    tiny = sys.float_info.min
    radii = [6.0 * tiny, 5.0 * tiny, 2.0 * tiny, tiny]
    names = ["sensing_radius", "outer_radius", "inner_radius", "min_radius"]
    accepted = follower(**dict(zip(names, radii, strict=True)), max_accel=100.0)
    assert accepted.gains.h == tiny


def test_a_band_gain_that_overflows_is_refused() -> None:
    # rho'' - rho''' = 1e-300 m, and the band rho' - rho'' = w a few times the smallest normal
    # float: with U**2 = 10 tiny and A = 100, w A / (2 sqrt(9 + 2 sqrt6) U**2) > 1, so l = 1
    # and the band gain is 2 / w: above 1 / tiny at w = 1.5 tiny, below it at w = 2.5 tiny
    tiny = sys.float_info.min
    radii = {"sensing_radius": 3e-300, "inner_radius": 2e-300, "min_radius": 1e-300}
    limits = {"max_speed": math.sqrt(10.0 * tiny), "max_accel": 100.0, **radii}
    rule = refused_follower(outer_radius=2e-300 + 1.5 * tiny, **limits)
    assert rule == "inner_radius: too large, the band gain 2 l / (rho' - rho'') overflows"
    accepted = follower(outer_radius=2e-300 + 2.5 * tiny, **limits)
    assert accepted.gains.l == 1.0


def test_a_band_gain_of_exactly_1_over_the_smallest_normal_float_is_accepted() -> None:
    # as above with w = rho' - rho'' = 2 tiny = 2^-1021 (exact: 2e-300 is a multiple of
    # 2^-1048): l = 1 and the band gain 2 / w = 2^1022 = 1 / tiny, the largest accepted
    tiny = sys.float_info.min
    radii = {"sensing_radius": 3e-300, "inner_radius": 2e-300, "min_radius": 1e-300}
    limits = {"max_speed": math.sqrt(10.0 * tiny), "max_accel": 100.0, **radii}
    accepted = follower(outer_radius=2e-300 + 2.0 * tiny, **limits)
    assert accepted.outer_radius - accepted.inner_radius == 2.0 * tiny
    assert parameter_table([accepted])[1, BAND_GAIN] == 2.0**1022 == 1.0 / tiny


def test_radii_speeds_and_accelerations_have_a_ceiling() -> None:
    assert refused_follower(sensing_radius=2 * MAX_SCALE).startswith("sensing_radius: too large")
    assert refused_follower(max_speed=2 * MAX_SCALE).startswith("max_speed: too large")
    assert refused_follower(max_accel=2 * MAX_SCALE).startswith("max_accel: too large")
    assert follower(sensing_radius=MAX_SCALE).sensing_radius == MAX_SCALE
    # the README's ceiling, 10^15, is accepted; the next float above it is not
    assert follower(max_speed=1e15).max_speed == 1e15
    assert refused_follower(max_speed=math.nextafter(1e15, math.inf)).startswith(
        "max_speed: too large"
    )
