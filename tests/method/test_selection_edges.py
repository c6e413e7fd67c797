"""Target selection at the edges of its rules: an agent exactly at rho at either end of the
step is sensed, one a rounding step beyond is not; plain NumPy and compiled kernels alike."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmnav.method import selection_compiled as kernels
from swarmnav.method.parameters import Follower, parameter_table
from swarmnav.method.selection import choose_target, crossing_fractions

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
