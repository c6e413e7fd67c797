"""Target selection at the edges of its rules: an agent exactly at rho at either end of the
step is sensed, one a rounding step beyond is not; a chord ending on the sphere; a step
leaving from just inside timed well within the tie tolerance; a miss without a floating-point
error. Plain NumPy and compiled kernels alike."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmnav.method import selection_compiled as kernels
from swarmnav.method.parameters import Follower, parameter_table
from swarmnav.method.selection import TIE_TOLERANCE, choose_target, crossing_fractions

F = Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, 0.5, 1.0)
BEYOND = float(np.nextafter(9.0, 10.0))


def test_a_chord_ending_exactly_on_the_sphere_counts_at_its_entry():
    # through the unit sphere along x from -2 to 1, ending on it (on it is not inside): it
    # enters at -1, 1/3 of the way
    got = crossing_fractions(np.array([[-2.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]), 1.0)
    assert got[0] == pytest.approx(1.0 / 3.0)
    assert kernels.crossing_fraction(-2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0) == pytest.approx(1 / 3)


@pytest.mark.parametrize(
    ("start", "end", "tau"),
    [
        (6.0, 9.0, 1.0 / 3.0),
        (9.0, 6.0, 2.0 / 3.0),
        (6.0, BEYOND, math.inf),
        (BEYOND, 6.0, math.inf),
    ],
)
def test_sensed_exactly_at_rho_at_either_end(start, end, tau):
    # agent 2 moves along x from `start` to `end` relative to follower 1 at the origin and
    # crosses rho' = 7; it counts only while it is within rho = 9 at both ends
    d0, d1 = np.array([[start, 0.0, 0.0]]), np.array([[end, 0.0, 0.0]])
    j, got = choose_target(np.array([2]), d0, d1, 9.0, 7.0, 4.0, 1, seed=0)
    assert (j, got) == ((2, pytest.approx(tau)) if tau < math.inf else (None, math.inf))
    table = parameter_table([F, F])
    prev_pos = np.array([[50.0, 50.0, 50.0], [0.0, 0.0, 0.0], [start, 0.0, 0.0]])
    pos = np.array([[50.0, 50.0, 50.0], [0.0, 0.0, 0.0], [end, 0.0, 0.0]])
    k, kernel_tau = kernels.select_target(table, prev_pos, pos, 1, 0)
    assert k == (2 if tau < math.inf else kernels.NO_TARGET)
    assert kernel_tau == pytest.approx(tau)


def _both(d0, d1, radius):
    """The crossing fraction by the plain NumPy and the compiled kernel, NumPy's floating-point
    errors raised (a user never sees a warning)."""
    with np.errstate(all="raise"):
        got = crossing_fractions(np.array([d0]), np.array([d1]), radius)[0]
    return float(got), kernels.crossing_fraction(*d0, *d1, radius)


@pytest.mark.parametrize(
    ("d0", "d1", "radius", "exit_x"),
    [
        ((4.0 - 2.0**-20, 3.0, 0.0), (4.0 - 2.0**-20 + 1e-5, 3.0, 0.0), 5.0, 4.0),
        ((-0.25 + 2.0**-20, 0.0, 0.0), (0.35 + 2.0**-20, 0.0, 0.0), 0.25, 0.25),
    ],
    ids=["a 10 um step out of 5 m", "across 0.5 m in a 0.6 m step"],
)
def test_a_step_leaving_from_just_inside_is_timed_well_within_the_tie_tolerance(
    d0, d1, radius, exit_x
):
    # 2^-20 m inside the sphere, along x: it leaves where x = exit_x, a fraction
    # (exit_x - x0) / (x1 - x0) of the step. Both roots of the quadratic are taken in the
    # form without cancellation (its other form loses 1e-11 here, ten times TIE_TOLERANCE)
    tau = (exit_x - d0[0]) / (d1[0] - d0[0])
    for got in _both(d0, d1, radius):
        assert abs(got - tau) <= 0.1 * TIE_TOLERANCE


def test_a_step_missing_the_sphere_raises_no_floating_point_error():
    # past the sphere of 7 m at 8 m: the quadratic has no real root (disc < 0)
    assert _both((-10.0, 8.0, 0.0), (10.0, 8.0, 0.0), 7.0) == (math.inf, math.inf)


def test_an_agent_arriving_tangentially_on_the_sphere_has_not_crossed_it():
    # from (-0.1, 7, 0) to (0, 7, 0): nearest the centre at the end of the step, on the
    # sphere of 7 m (on it is not inside), after rounding has made the quadratic's
    # discriminant a little positive
    assert _both((-0.1, 7.0, 0.0), (0.0, 7.0, 0.0), 7.0) == (math.inf, math.inf)


def test_a_step_leaving_onto_the_sphere_at_its_end_crosses_at_exactly_one():
    # from (-2.1, 0, 0) to (7, 0, 0) out of the sphere of 7 m: the root rounds to 1 + 2^-52,
    # and a fraction of the step is at most 1
    assert _both((-2.1, 0.0, 0.0), (7.0, 0.0, 0.0), 7.0) == (1.0, 1.0)


@pytest.mark.xfail(
    strict=True,
    reason="the parameter checks accept radii down to 1e-300 m, but the crossing quadratic "
    "multiplies squares of lengths, which underflow below about 1e-78 m",
)
@pytest.mark.parametrize("scale", [1e-100, 1e-300])
def test_a_follower_at_the_bottom_of_floating_point_times_its_crossings(scale):
    # from 4 to 2 (times scale) through the sphere of 3: half way, as at any scale
    d0, d1 = (4.0 * scale, 0.0, 0.0), (2.0 * scale, 0.0, 0.0)
    assert _both(d0, d1, 3.0 * scale) == (pytest.approx(0.5), pytest.approx(0.5))
