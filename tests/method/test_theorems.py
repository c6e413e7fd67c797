"""Theorem 4 inside rho'': the closed form against the law itself, the threshold, the corrected
gains on the law's whole state space, and the discretisation limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import table_1_row
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmnav.method.law_compiled import law
from swarmnav.method.parameters import SQRT5_2_SQRT3, Follower
from swarmnav.method.theorems import (
    THRESHOLD_X,
    corrected_speed_cap,
    inner_accel_sup,
    max_stable_dt,
    turn_factor,
)

SETTINGS = settings(max_examples=200, deadline=None)
COUNTEREXAMPLE = Follower(10.0, 6.0, 4.1, 0.1, 1.0, 2.1, 0.0, 0.0)


def _law(f: Follower, gains: str, d: np.ndarray, u_prime: float):
    g = f.gains_for(gains)
    band_gain = 2.0 * g.l / (f.outer_radius - f.inner_radius)
    k_phi = math.sqrt(1.0 - f.k**2)
    return law(
        f.outer_radius, f.inner_radius, g.a, g.a_inner, band_gain, f.k, k_phi, f.sigma,
        d[0], d[1], d[2], u_prime,
    )  # fmt: skip


def accel_ratio(f: Follower, gains: str, d, u_prime: float, target_velocity) -> float:
    """``|du/dt| / A`` of the law at displacement ``d`` (m) with the target moving at
    ``target_velocity`` (m/s): the directional derivative of ``u(d)`` along
    ``dd/dt = v_target - u(d)``, by central differences (``U'`` held)."""
    d = np.asarray(d, dtype=float)
    vx, vy, vz, u_prime, _, _ = _law(f, gains, d, u_prime)
    rate = np.asarray(target_velocity, dtype=float) - np.array([vx, vy, vz])
    eps = 1e-7 * max(1.0, float(np.linalg.norm(d))) / max(float(np.linalg.norm(rate)), 1e-12)
    ahead = np.array(_law(f, gains, d + eps * rate, u_prime)[:3])
    behind = np.array(_law(f, gains, d - eps * rate, u_prime)[:3])
    return float(np.linalg.norm(ahead - behind) / (2.0 * eps) / f.max_accel)


def _sup(f: Follower, gains: str = "paper") -> float:
    g = f.gains_for(gains)
    return float(inner_accel_sup(np.array([g.V]), f.max_accel, f.inner_radius, f.min_radius)[0])


def _dense_inner_max(f: Follower, gains: str = "paper", n: int = 250) -> float:
    """The largest ratio over a grid of case (a) states: distance from ``rho''`` down to
    ``rho'' - V/a'`` (geometrically spaced from there, where the supremum lies) and the
    target's velocity (speed V) at every angle to ``e_r``."""
    g = f.gains_for(gains)
    closest = f.inner_radius - g.V / g.a_inner
    best = 0.0
    for r in closest + np.geomspace(1e-9, g.V / g.a_inner, n):
        for phi in np.linspace(0.0, math.pi, n):
            d = np.array([r, 0.0, 0.0])
            v = g.V * np.array([math.cos(phi), math.sin(phi), 0.0])
            best = max(best, accel_ratio(f, gains, d, 0.0, v))
    return best


def test_turn_factor_hand_values():
    assert turn_factor(1.0) == 2.0
    assert turn_factor(math.sqrt(2.0)) == pytest.approx(2.0)
    assert turn_factor(3.0) == pytest.approx(9.0 / math.sqrt(8.0))


def test_closed_form_is_the_supremum_over_the_inner_region():
    """A dense search of the law's states inside rho'' reaches the closed form (to the grid's
    resolution) and never exceeds it: the counterexample's follower and Table 1's."""
    for f in (COUNTEREXAMPLE, Follower(**table_1_row(1)), Follower(**table_1_row(2))):
        closed = _sup(f)
        found = _dense_inner_max(f)
        assert found <= closed * (1 + 1e-6)
        assert found >= closed * 0.97


def test_counterexample_breaks_theorem_4_and_table_1_does_not():
    # x = 40, V = U = 1: sup = V^2 g(x) / ((rho'' - rho''') A) = 1600/sqrt(1599) / 8.4
    assert _sup(COUNTEREXAMPLE) == pytest.approx(1600 / math.sqrt(1599) / 8.4)
    assert _sup(COUNTEREXAMPLE) > 4.7
    for number in range(1, 11):
        assert _sup(Follower(**table_1_row(number))) < 1


def _accel_limited(x: float) -> Follower:
    """A follower whose V is limited by A and whose h is rho'' - rho''', with
    x = (rho'' - rho''')/rho''' given."""
    inner = 4.0
    low = inner / (1.0 + x)
    return Follower(
        sensing_radius=20.0, outer_radius=10.0, inner_radius=inner, min_radius=low,
        max_speed=100.0, max_accel=1.0, k=0.0, sigma=0.0,
    )  # fmt: skip


def test_threshold_is_rho_inner_over_9_2841():
    """For V limited by A and h = rho'' - rho''', the sup is g(x)/(sqrt(5)(2+sqrt(3))): 1 at
    x = 8.2841, above it beyond and below it before (the issue's x^2/(c sqrt(x^2 - 1)))."""
    assert turn_factor(THRESHOLD_X) == pytest.approx(SQRT5_2_SQRT3, rel=1e-12)
    for x in (2.0, 5.0, THRESHOLD_X * 0.999, THRESHOLD_X * 1.001, 20.0):
        f = _accel_limited(x)
        speed = f.gains.V
        assert speed < f.max_speed
        issue = x * x / (SQRT5_2_SQRT3 * math.sqrt(x * x - 1))
        assert _sup(f) == pytest.approx(issue, rel=1e-9)
        assert (_sup(f) < 1) == (x < THRESHOLD_X)
    assert _sup(_accel_limited(1.2)) == pytest.approx(2.0 / SQRT5_2_SQRT3)


def test_corrected_gains_equal_the_papers_where_theorem_4_held():
    for number in range(1, 11):
        f = Follower(**table_1_row(number))
        assert f.gains_for("corrected") == f.gains
    assert f.gains_for("paper") == f.gains


def test_corrected_gains_cap_v_exactly_at_the_bound():
    g = COUNTEREXAMPLE.gains_for("corrected")
    speed = g.V
    assert speed == pytest.approx(math.sqrt(2.1 * 4.0 / turn_factor(40.0)))
    assert speed == pytest.approx(float(corrected_speed_cap(2.1, 4.1, 0.1)))
    assert _sup(COUNTEREXAMPLE, "corrected") == pytest.approx(1.0)
    assert _dense_inner_max(COUNTEREXAMPLE, "corrected", 200) <= 1 + 1e-6


def test_head_on_then_turn():
    """The worst state: the follower backed into r = rho''' by a head-on target, which then
    turns to cos(phi) = 1/(x^2 - 1) off e_r."""
    f = COUNTEREXAMPLE
    x = 40.0
    phi = math.acos(1.0 / (x * x - 1.0))
    for gains, expected in (("paper", _sup(f)), ("corrected", 1.0)):
        g = f.gains_for(gains)
        d = np.array([f.min_radius * (1 + 1e-9), 0.0, 0.0])
        v = g.V * np.array([math.cos(phi), math.sin(phi), 0.0])
        assert accel_ratio(f, gains, d, 0.0, v) == pytest.approx(expected, rel=1e-4)


def follower_strategy():
    def build(rho, f_outer, f_inner, f_low, speed, accel, k, sigma):
        outer = rho * f_outer
        inner = outer * f_inner
        return Follower(rho, outer, inner, inner * f_low, speed, accel, k, sigma)

    unit = st.floats(0.05, 0.95)
    return st.builds(
        build,
        st.floats(1.0, 20.0),
        unit,
        unit,
        st.floats(0.001, 0.95),
        st.floats(0.1, 5.0),
        st.floats(0.1, 5.0),
        st.floats(-1.0, 1.0),
        st.floats(-1.0, 1.0),
    )


@st.composite
def states(draw, gains: str):
    """A follower and a state of its law within Theorem 1's range of distances: the
    displacement, U' and the target's velocity (speed up to V)."""
    f = draw(follower_strategy())
    g = f.gains_for(gains)
    lo = f.inner_radius - g.V / g.a_inner
    hi = f.outer_radius + g.V / g.a
    r = draw(st.floats(lo + 1e-9 * hi, hi))
    unit = st.floats(-1.0, 1.0)
    direction = np.array([draw(unit), draw(unit), draw(unit)])
    velocity = np.array([draw(unit), draw(unit), draw(unit)])
    if np.linalg.norm(direction) < 1e-3 or np.linalg.norm(velocity) < 1e-3:
        direction = velocity = np.array([1.0, 0.0, 0.0])
    d = r * direction / np.linalg.norm(direction)
    speed = g.V * draw(st.floats(0.0, 1.0))
    u_prime = max(g.V * draw(st.floats(0.0, 1.0)), abs(g.a * (r - f.outer_radius)) * (r > hi))
    return f, d, u_prime, speed * velocity / np.linalg.norm(velocity)


@SETTINGS
@given(states("corrected"))
def test_corrected_gains_keep_theorem_4_on_the_whole_state_space(state):
    f, d, u_prime, v = state
    assert accel_ratio(f, "corrected", d, u_prime, v) <= 1 + 1e-5


@SETTINGS
@given(states("paper"))
def test_inner_region_never_exceeds_the_closed_form(state):
    f, d, u_prime, v = state
    if np.linalg.norm(d) <= f.inner_radius * (1 - 1e-6):
        assert accel_ratio(f, "paper", d, u_prime, v) <= _sup(f) * (1 + 1e-5)


def test_max_stable_dt_of_table_1():
    """Follower 6 has the largest gain: h = rho - rho' = 1.5 m, V = sqrt(2.5 h / c) and
    a = V / 1.5, so max_stable_dt = 1.5 / sqrt(2.5 * 1.5 / c) = 2.2376 s."""
    followers = [Follower(**table_1_row(n)) for n in range(1, 11)]
    a = np.array([f.gains.a for f in followers])
    a_inner = np.array([f.gains.a_inner for f in followers])
    by_hand = 1.5 / math.sqrt(2.5 * 1.5 / (math.sqrt(5) * (2 + math.sqrt(3))))
    assert max_stable_dt(a, a_inner) == pytest.approx(by_hand, rel=1e-12)
    assert by_hand == pytest.approx(2.2376, abs=1e-4)
