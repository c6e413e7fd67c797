"""The five cases (a)-(e) of the law (docs/method.md, eqs. 3-8) against values written out
from the method: states 1e-3 either side of every case boundary, the band-gain and
tangential-gain columns of the parameter table, and a Hypothesis strategy that draws every
case with the same weight, for the plain law and the compiled kernel alike."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import table_1_row
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmnav.method.law import control_law
from swarmnav.method.law_compiled import law
from swarmnav.method.parameters import BAND_GAIN, K_PHI, Follower, parameter_table

C_V = math.sqrt(5.0) * (2.0 + math.sqrt(3.0))
C_L = 2.0 * math.sqrt(9.0 + 2.0 * math.sqrt(6.0))
CASES = "abcde"
NEAR = 1e-3


def hand_gains(f: Follower) -> dict[str, float]:
    """Eq. (9) written out: h, V, a, a', l."""
    h = min(f.sensing_radius - f.outer_radius, f.inner_radius - f.min_radius)
    v = min(f.max_speed, math.sqrt(f.max_accel * h / C_V))
    return {
        "V": v,
        "a": v / (f.sensing_radius - f.outer_radius),
        "a_inner": v / (f.inner_radius - f.min_radius),
        "l": min(1.0, (f.outer_radius - f.inner_radius) * f.max_accel / (C_L * v * v)),
    }


def boundaries(f: Follower, u_prime: float) -> dict[str, float]:
    """Where each case ends: (a) at rho'', (b) at the middle of the band, (c) at rho',
    (d) at rho' + U'/(2a)."""
    mid = 0.5 * (f.inner_radius + f.outer_radius)
    de = f.outer_radius + u_prime / (2.0 * hand_gains(f)["a"])
    return {"a": f.inner_radius, "b": mid, "c": f.outer_radius, "d": de}


def hand_law(f: Follower, r: float, u_prime: float) -> tuple[str, float, float, float]:
    """``(case, u_r, c, new U')`` from the method's cases, with U' raised by |u_r| first."""
    g = hand_gains(f)
    inner, outer, sigma = f.inner_radius, f.outer_radius, f.sigma
    band = outer - inner
    if r <= inner:
        u_r = g["a_inner"] * (r - inner)
    elif r >= outer:
        u_r = g["a"] * (r - outer)
    else:
        u_r = 0.0
    u_prime = max(u_prime, abs(u_r))
    ends = boundaries(f, u_prime)
    if r <= ends["a"]:
        return "a", u_r, 0.0, u_prime
    if r < ends["b"]:
        return "b", u_r, 2.0 * g["l"] * sigma * u_prime * (r - inner) / band, u_prime
    if r < ends["c"]:
        return "c", u_r, 2.0 * g["l"] * sigma * u_prime * (outer - r) / band, u_prime
    if r < ends["d"]:
        return "d", u_r, sigma * u_r, u_prime
    return "e", u_r, sigma * (u_prime - u_r), u_prime


def spherical(theta: float, phi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """e_r, e_theta, e_phi at polar angle ``theta`` from up = e_z and azimuth ``phi``."""
    st_, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    return (
        np.array([st_ * cp, st_ * sp, ct]),
        np.array([ct * cp, ct * sp, -st_]),
        np.array([-sp, cp, 0.0]),
    )


def expected_velocity(f: Follower, r: float, theta: float, phi: float, u_prime: float):
    case, u_r, c, new_u_prime = hand_law(f, r, u_prime)
    e_r, e_theta, e_phi = spherical(theta, phi)
    s = math.sin(theta)
    tangential = f.k * c * s * e_theta + math.sqrt(1.0 - f.k**2) * c * s * e_phi
    return case, u_r * e_r + tangential, new_u_prime


def both_laws(f: Follower, r: float, theta: float, phi: float, u_prime: float):
    """The plain law's and the compiled kernel's ``(velocity, new U')`` at distance ``r``."""
    displacement = r * spherical(theta, phi)[0]
    plain = control_law(f, displacement, u_prime)
    row = parameter_table([f])[1]
    g = f.gains
    vx, vy, vz, new_u_prime, _, _ = law(
        f.outer_radius, f.inner_radius, g.a, g.a_inner, row[BAND_GAIN], f.k, row[K_PHI],
        f.sigma, *map(float, displacement), u_prime,
    )  # fmt: skip
    return plain, (np.array([vx, vy, vz]), new_u_prime)


def assert_law(f: Follower, r: float, theta: float, phi: float, u_prime: float) -> str:
    case, velocity, new_u_prime = expected_velocity(f, r, theta, phi, u_prime)
    for got, got_u_prime in both_laws(f, r, theta, phi, u_prime):
        np.testing.assert_allclose(got, velocity, rtol=1e-10, atol=1e-12, err_msg=case)
        assert got_u_prime == pytest.approx(new_u_prime, rel=1e-12, abs=1e-15), case
    return case


FOLLOWERS = [Follower(**table_1_row(i)) for i in (1, 2, 8)] + [
    Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, 0.4, 0.6)
]


# --- the gain columns ----------------------------------------------------------------------------


def test_band_gain_and_tangential_gain_columns_by_hand():
    # Table 1, follower 2: rho = 6, rho' = 4, rho'' = 3, rho''' = 1, U = 0.7, A = 2, k = -0.9.
    # h = min(2, 2) = 2; V = min(0.7, sqrt(2 * 2 / 8.345119)) = 0.692331;
    # l = min(1, 1 * 2 / (7.456267 * 0.479322)) = 0.559604; 2 l / (rho' - rho'') = 1.119209;
    # sqrt(1 - 0.81) = 0.435890.
    # Follower 1: l = 1 (6 / (7.456267 * 0.36) = 2.24), so 2 l / 3 = 2 / 3; sqrt(0.51) = 0.714143.
    table = parameter_table([Follower(**table_1_row(i)) for i in (1, 2)])
    assert table[0, BAND_GAIN] == 0.0 and table[0, K_PHI] == 0.0
    assert table[1, BAND_GAIN] == pytest.approx(2.0 / 3.0, rel=1e-15)
    assert table[1, K_PHI] == pytest.approx(math.sqrt(0.51), rel=1e-15)
    assert table[2, BAND_GAIN] == pytest.approx(1.119209, abs=1e-6)
    assert table[2, K_PHI] == pytest.approx(0.435890, abs=1e-6)
    for i, f in enumerate([Follower(**table_1_row(i)) for i in (1, 2)], start=1):
        g = hand_gains(f)
        band = f.outer_radius - f.inner_radius
        assert table[i, BAND_GAIN] == pytest.approx(2.0 * g["l"] / band, rel=1e-14)
        assert table[i, K_PHI] == pytest.approx(math.sqrt(1.0 - f.k**2), rel=1e-15)


@pytest.mark.parametrize("k", [-1.0, -0.6, 0.0, 0.8, 1.0])
def test_tangential_gain_column_over_k(k):
    f = Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, k, 1.0)
    assert parameter_table([f])[1, K_PHI] == pytest.approx(math.sqrt(1.0 - k * k), abs=1e-15)


# --- states within 1e-3 of every case boundary --------------------------------------------------


@pytest.mark.parametrize("f", FOLLOWERS, ids=lambda f: f"k={f.k},sigma={f.sigma}")
@pytest.mark.parametrize("boundary", "abcd")
@pytest.mark.parametrize(("theta", "phi"), [(1.1, 0.4), (2.5, -2.0)])
def test_either_side_of_each_case_boundary(f, boundary, theta, phi):
    u_prime = 0.8 * hand_gains(f)["V"]
    at = boundaries(f, u_prime)[boundary]
    after = CASES[CASES.index(boundary) + 1]
    assert assert_law(f, at - NEAR, theta, phi, u_prime) == boundary
    assert assert_law(f, at + NEAR, theta, phi, u_prime) == after


@pytest.mark.parametrize("f", FOLLOWERS[:2], ids=["follower 1", "follower 2"])
def test_tangential_term_either_side_of_each_boundary_by_hand(f):
    # Across each boundary c is continuous; 1e-3 either side it changes by the case's slope:
    # (a)|(b): 0 | 2 l sigma U' 1e-3 / band; (b)|(c): 2 l sigma U' (band / 2 -+ 1e-3) / band;
    # (c)|(d): 2 l sigma U' 1e-3 / band | sigma a 1e-3; (d)|(e): sigma (U'/2 - a 1e-3) both.
    g, u_prime = hand_gains(f), 0.5 * hand_gains(f)["V"]
    band, sigma = f.outer_radius - f.inner_radius, f.sigma
    slope = 2.0 * g["l"] * sigma * u_prime / band
    ends = boundaries(f, u_prime)
    expected = {
        ("a", -1): 0.0,
        ("a", 1): slope * NEAR,
        ("b", -1): slope * (band / 2 - NEAR),
        ("b", 1): slope * (band / 2 - NEAR),
        ("c", -1): slope * NEAR,
        ("c", 1): sigma * g["a"] * NEAR,
        ("d", -1): sigma * (u_prime / 2 - g["a"] * NEAR),
        ("d", 1): sigma * (u_prime / 2 - g["a"] * NEAR),
    }
    for (boundary, side), c in expected.items():
        # straight along e_phi at the equator: the velocity's y component is sqrt(1-k^2) c
        (vel, _), (kernel_vel, _) = both_laws(
            f, ends[boundary] + side * NEAR, math.pi / 2, 0, u_prime
        )
        for v in (vel, kernel_vel):
            assert v[1] == pytest.approx(math.sqrt(1 - f.k**2) * c, rel=1e-9, abs=1e-15)
            assert v[2] == pytest.approx(-f.k * c, rel=1e-9, abs=1e-15)


# --- every case drawn with the same weight -----------------------------------------------------


@st.composite
def law_states(draw, case: str):
    """``(follower, r, theta, phi, U')`` with ``r`` inside case ``case`` of the law. The
    property test below runs once per case with the same number of examples, so cases
    (a)-(e) are drawn with exactly the same weight."""
    f = draw(st.sampled_from(FOLLOWERS))
    u_prime = draw(st.floats(0.05, 1.0)) * hand_gains(f)["V"]
    ends = boundaries(f, u_prime)
    low = {
        "a": 0.25 * f.min_radius,
        "b": ends["a"],
        "c": ends["b"],
        "d": ends["c"],
        "e": ends["d"],
    }[case]
    high = ends.get(case, ends["d"] + 2.0 * (f.sensing_radius - f.outer_radius))
    r = draw(st.floats(low, high, exclude_min=case != "a", exclude_max=case in "bcd"))
    theta = draw(st.floats(0.05, math.pi - 0.05))
    phi = draw(st.floats(-math.pi, math.pi))
    return f, r, theta, phi, u_prime


@pytest.mark.parametrize("case", CASES)
@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_every_case_matches_the_method(case, data):
    f, r, theta, phi, u_prime = data.draw(law_states(case))
    assert assert_law(f, r, theta, phi, u_prime) == case
