"""The control law (METHOD.md table, cases (a)-(e)): hand values, continuity, singular
directions, bounds, equivariance, and the compiled kernel against the NumPy reference."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmnav.method import law_compiled
from swarmnav.method.law import SAME_PLACE, control_law, law_terms
from swarmnav.method.parameters import (
    A_IN,
    A_OUT,
    INNER,
    OUTER,
    SIGMA,
    Follower,
    K,
    L,
    parameter_table,
)

SETTINGS = settings(max_examples=200, deadline=None)

# --- a follower with l < 1 and V < U, gains by hand --------------------------------------------
# Table 1 follower 2's radii and limits, with k = 0.6 (sqrt(1 - k^2) = 0.8) and sigma = -0.8:
#   rho=6, rho'=4, rho''=3, rho'''=1, U=0.7, A=2
#   h = 2, V = sqrt(4 / (sqrt5 (2 + sqrt3))) = 0.6923309 < U
#   a = V / 2 = 0.3461655, a' = V / 2 = 0.3461655
#   l = 2 / (2 sqrt(9 + 2 sqrt6) V^2) = 0.5596044 < 1
F = Follower(6.0, 4.0, 3.0, 1.0, 0.7, 2.0, 0.6, -0.8)
V_F = math.sqrt(4.0 / (math.sqrt(5.0) * (2.0 + math.sqrt(3.0))))
A_F = V_F / 2.0
AI_F = V_F / 2.0
L_F = 2.0 / (2.0 * math.sqrt(9.0 + 2.0 * math.sqrt(6.0)) * V_F**2)
K_F, KP_F, SIG_F = 0.6, 0.8, -0.8  # k, sqrt(1 - k^2), sigma
RHO1, RHO2 = 4.0, 3.0  # rho', rho''


def kernel_law(outer, inner, a, a_inner, l, k, sigma, dx, dy, dz, u_prime):  # noqa: E741
    """The compiled law called with the paper's gains (it takes two of them premultiplied)."""
    band_gain = 2.0 * l / (outer - inner)
    return law_compiled.law(
        outer, inner, a, a_inner, band_gain, k, math.sqrt(1.0 - k * k), sigma, dx, dy, dz, u_prime
    )


def test_hand_gains_match_model() -> None:
    g = F.gains
    assert (g.V, g.a, g.a_inner, g.l) == pytest.approx((V_F, A_F, AI_F, L_F), rel=1e-14)
    assert pytest.approx(0.6923309, abs=1e-7) == V_F
    assert pytest.approx(0.5596044, abs=1e-7) == L_F


def basis(theta: float, phi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    st_, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    e_r = np.array([st_ * cp, st_ * sp, ct])
    e_t = np.array([ct * cp, ct * sp, -st_])
    e_p = np.array([-sp, cp, 0.0])
    return e_r, e_t, e_p


def test_basis_is_right_handed_orthonormal() -> None:
    e_r, e_t, e_p = basis(1.1, 2.3)
    m = np.array([e_r, e_t, e_p])
    assert np.allclose(m @ m.T, np.eye(3), atol=1e-15)
    assert np.allclose(np.cross(e_r, e_t), e_p, atol=1e-15)


# Theta = 60 deg, phi = 0 (x-z plane), written out:
#   e_r = (sqrt3/2, 0, 1/2), e_theta = (1/2, 0, -sqrt3/2), e_phi = (0, 1, 0), sin(theta) = sqrt3/2
S3 = math.sqrt(3.0)
ER_60 = np.array([S3 / 2, 0.0, 0.5])
ET_60 = np.array([0.5, 0.0, -S3 / 2])
EP_60 = np.array([0.0, 1.0, 0.0])
SIN_60 = S3 / 2


def test_written_out_basis_matches_formula() -> None:
    e_r, e_t, e_p = basis(math.pi / 3, 0.0)
    assert np.allclose([e_r, e_t, e_p], [ER_60, ET_60, EP_60], atol=1e-15)


def run(r: float, u_prime: float, e_r: np.ndarray = ER_60) -> tuple[np.ndarray, float]:
    v, up = control_law(F, r * e_r, u_prime)
    assert np.all(np.isfinite(v))
    return v, up


UP = 0.4  # U' before the step, < V


def test_case_a_inner_backs_away() -> None:
    # r = 2.5 <= rho'' = 3: u_r = a'(2.5 - 3) = -0.5 a' = -0.1730827, no tangential part
    v, up = run(2.5, UP)
    u_r = -0.5 * AI_F
    assert u_r == pytest.approx(-0.1730827, abs=1e-7)
    assert np.allclose(v, u_r * ER_60, atol=1e-14, rtol=0)
    assert up == UP  # |u_r| < U'


def test_case_a_at_rho_inner_exactly_is_zero() -> None:
    v, up = run(3.0, UP, np.array([1.0, 0.0, 0.0]))
    assert np.all(v == 0.0)
    assert up == UP


def test_case_a_raises_u_prime() -> None:
    # r = 2 : u_r = -a' = -0.3461655 ; U' was 0.1 -> 0.3461655
    v, up = run(2.0, 0.1)
    assert up == pytest.approx(AI_F, rel=1e-14)
    assert np.allclose(v, -AI_F * ER_60, atol=1e-14, rtol=0)


def test_case_b() -> None:
    # r = 3.25 in (rho'', (rho''+rho')/2) = (3, 3.5); (r - rho'')/(rho' - rho'') = 0.25
    # u_theta = 2 k l sigma U' 0.25 sin th = 0.5 * 0.6 * l * (-0.8) * 0.4 * sqrt3/2
    # u_phi   = 0.5 * 0.8 * l * (-0.8) * 0.4 * sqrt3/2
    u_t = 0.5 * K_F * L_F * SIG_F * UP * SIN_60
    u_p = 0.5 * KP_F * L_F * SIG_F * UP * SIN_60
    assert u_t == pytest.approx(-0.0465246, abs=1e-7)
    v, up = run(3.25, UP)
    assert np.allclose(v, u_t * ET_60 + u_p * EP_60, atol=1e-14, rtol=0)
    assert up == UP
    # u_r = 0: the velocity is orthogonal to e_r
    assert abs(v @ ER_60) < 1e-15


def test_case_c() -> None:
    # r = 3.8 in [3.5, 4); (rho' - r)/(rho' - rho'') = 0.2 -> factor 2 * 0.2 = 0.4
    u_t = 0.4 * K_F * L_F * SIG_F * UP * SIN_60
    u_p = 0.4 * KP_F * L_F * SIG_F * UP * SIN_60
    v, up = run(3.8, UP)
    assert np.allclose(v, u_t * ET_60 + u_p * EP_60, atol=1e-14, rtol=0)
    assert up == UP


def test_case_d() -> None:
    # rho' + U'/(2a) = 4 + 0.4/0.692331 = 4.5777; r = 4.2 in [4, 4.5777)
    # u_r = a * 0.2 = 0.0692331 ; u_theta = k sigma sin th u_r ; u_phi = 0.8 sigma sin th u_r
    assert pytest.approx(4.5777, abs=1e-4) == RHO1 + UP / (2 * A_F)
    u_r = A_F * 0.2
    assert u_r == pytest.approx(0.0692331, abs=1e-7)
    u_t = K_F * SIG_F * SIN_60 * u_r
    u_p = KP_F * SIG_F * SIN_60 * u_r
    v, up = run(4.2, UP)
    assert np.allclose(v, u_r * ER_60 + u_t * ET_60 + u_p * EP_60, atol=1e-14, rtol=0)
    assert up == UP


def test_case_e() -> None:
    # rho' + U'/a = 4 + 0.4/0.3461655 = 5.1555; r = 4.8 in [4.5777, 5.1555]
    # u_r = a * 0.8 = 0.2769324 ; U' - u_r = 0.1230676
    assert pytest.approx(5.1555, abs=1e-4) == RHO1 + UP / A_F
    u_r = A_F * 0.8
    assert u_r == pytest.approx(0.2769324, abs=1e-7)
    u_t = K_F * SIG_F * SIN_60 * (UP - u_r)
    u_p = KP_F * SIG_F * SIN_60 * (UP - u_r)
    v, up = run(4.8, UP)
    assert np.allclose(v, u_r * ER_60 + u_t * ET_60 + u_p * EP_60, atol=1e-14, rtol=0)
    assert up == UP


def test_beyond_e_u_prime_grows_and_tangential_vanishes() -> None:
    # r = 5.5 > 5.1555: u_r = a * 1.5 = 0.5192482 > U' = 0.4 -> U' = u_r, tangential terms 0
    u_r = A_F * 1.5
    v, up = run(5.5, UP)
    assert up == pytest.approx(u_r, rel=1e-14)
    assert np.allclose(v, u_r * ER_60, atol=1e-14, rtol=0)


@pytest.mark.parametrize("theta_deg", [60.0, 120.0, 15.0])
@pytest.mark.parametrize("phi_deg", [0.0, 30.0, 200.0, -75.0])
def test_every_case_in_other_directions(theta_deg: float, phi_deg: float) -> None:
    th, ph = math.radians(theta_deg), math.radians(phi_deg)
    e_r, e_t, e_p = basis(th, ph)
    s = math.sin(th)
    lu = L_F * SIG_F * UP
    cases = [
        # r, (u_r, u_theta/k, ...) written per case
        (2.5, -0.5 * AI_F, 0.0),
        (3.25, 0.0, 0.5 * lu * s),
        (3.5, 0.0, 1.0 * lu * s),  # exactly the (b)/(c) boundary: k l sigma U' sin th
        (3.8, 0.0, 0.4 * lu * s),
        (4.2, 0.2 * A_F, SIG_F * s * 0.2 * A_F),
        (4.8, 0.8 * A_F, SIG_F * s * (UP - 0.8 * A_F)),
    ]
    for r, u_r, c in cases:
        v, up = control_law(F, r * e_r, UP)
        expected = u_r * e_r + K_F * c * e_t + KP_F * c * e_p
        assert np.allclose(v, expected, atol=1e-14, rtol=0), r
        assert up == UP


# --- an independent reference in explicit spherical coordinates --------------------------------


def reference(f: Follower, d: np.ndarray, u_prime: float) -> tuple[np.ndarray, float]:
    """The METHOD.md table evaluated literally (theta, phi via atan2, explicit e_theta, e_phi).
    Valid where sin(theta) is not tiny."""
    g = f.gains
    r = float(np.linalg.norm(d))
    theta = math.atan2(math.hypot(d[0], d[1]), d[2])
    phi = math.atan2(d[1], d[0])
    e_r, e_t, e_p = basis(theta, phi)
    o, i = f.outer_radius, f.inner_radius
    if r <= i:
        u_r = g.a_inner * (r - i)
    elif r >= o:
        u_r = g.a * (r - o)
    else:
        u_r = 0.0
    U = max(u_prime, abs(u_r))
    s = math.sin(theta)
    kp = math.sqrt(1.0 - f.k**2)
    if r <= i:
        c = 0.0
    elif r < (i + o) / 2:
        c = 2 * g.l * f.sigma * U * (r - i) / (o - i) * s
    elif r < o:
        c = 2 * g.l * f.sigma * U * (o - r) / (o - i) * s
    elif r < o + U / (2 * g.a):
        c = f.sigma * s * u_r
    else:  # (e), and beyond (e) where U' = u_r
        c = f.sigma * s * (U - u_r)
    return u_r * e_r + f.k * c * e_t + kp * c * e_p, U


@st.composite
def followers(draw: st.DrawFn) -> Follower:
    gap = st.floats(0.05, 4.0)
    m = draw(st.floats(0.05, 4.0))
    i = m + draw(gap)
    o = i + draw(gap)
    rho = o + draw(gap)
    unit = st.one_of(st.sampled_from([-1.0, 0.0, 1.0]), st.floats(-1.0, 1.0))
    return Follower(
        rho, o, i, m, draw(st.floats(0.05, 3.0)), draw(st.floats(0.05, 5.0)), draw(unit), draw(unit)
    )


def random_follower(rng: np.random.Generator) -> Follower:
    m = rng.uniform(0.05, 4.0)
    i = m + rng.uniform(0.05, 4.0)
    o = i + rng.uniform(0.05, 4.0)
    rho = o + rng.uniform(0.05, 4.0)
    k, sigma = rng.uniform(-1.0, 1.0, 2)
    if rng.random() < 0.1:
        k = float(rng.choice([-1.0, 0.0, 1.0]))
    if rng.random() < 0.1:
        sigma = float(rng.choice([-1.0, 0.0, 1.0]))
    return Follower(rho, o, i, m, rng.uniform(0.05, 3.0), rng.uniform(0.05, 5.0), k, sigma)


unit_vectors = (
    st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
    .map(np.array)
    .filter(lambda v: np.linalg.norm(v) > 1e-3)
    .map(lambda v: v / np.linalg.norm(v))
)


@SETTINGS
@given(f=followers(), e=unit_vectors, x=st.floats(0.0, 1.0), s=st.floats(1e-6, 3.0))
def test_matches_explicit_spherical_reference(
    f: Follower, e: np.ndarray, x: float, s: float
) -> None:
    if math.hypot(e[0], e[1]) < 1e-3:
        return
    g = f.gains
    u_prime = x * g.V
    r = s * (f.outer_radius + g.V / g.a)
    if r == 0.0:
        return
    v, up = control_law(f, r * e, u_prime)
    v_ref, up_ref = reference(f, r * e, u_prime)
    assert up == pytest.approx(up_ref, rel=1e-13, abs=1e-15)
    assert np.allclose(v, v_ref, atol=1e-12, rtol=0)


# --- U' -----------------------------------------------------------------------------------------


def radial(f: Follower, r: float) -> float:
    g = f.gains
    if r <= f.inner_radius:
        return g.a_inner * (r - f.inner_radius)
    if r >= f.outer_radius:
        return g.a * (r - f.outer_radius)
    return 0.0


@SETTINGS
@given(f=followers(), e=unit_vectors, r=st.floats(0.0, 30.0), u_prime=st.floats(0.0, 5.0))
def test_u_prime_is_running_max_of_abs_u_r(
    f: Follower, e: np.ndarray, r: float, u_prime: float
) -> None:
    v, up = control_law(f, r * e, u_prime)
    assert up >= u_prime
    r_actual = float(np.linalg.norm(r * e))
    assert up == pytest.approx(max(u_prime, abs(radial(f, r_actual))), rel=1e-14, abs=1e-300)
    # |u| never exceeds the running max (each case bounded by U', see Theorem 2's proof)
    assert np.linalg.norm(v) <= up * (1 + 1e-12) + 1e-300


def test_u_prime_never_decreases_along_a_path() -> None:
    rng = np.random.default_rng(3)
    up = 0.0
    for r in rng.uniform(0.0, 8.0, 500):
        prev = up
        _, up = control_law(F, r * ER_60, up)
        assert up >= prev
        assert up == max(prev, abs(radial(F, float(np.linalg.norm(r * ER_60)))))


# --- continuity across every case boundary -----------------------------------------------------


def boundaries(f: Follower, u_prime: float) -> list[float]:
    g = f.gains
    o, i = f.outer_radius, f.inner_radius
    return [i, 0.5 * (i + o), o, o + u_prime / (2 * g.a), o + u_prime / g.a]


def check_continuity(f: Follower, e: np.ndarray, u_prime: float, eps: float = 1e-9) -> None:
    g = f.gains
    slope = 1.0 + g.a + g.a_inner + 2.0 * u_prime / (f.outer_radius - f.inner_radius)
    for b in boundaries(f, u_prime):
        lo, up_lo = control_law(f, (b - eps) * e, u_prime)
        hi, up_hi = control_law(f, (b + eps) * e, u_prime)
        at, _ = control_law(f, b * e, u_prime)
        tol = 10.0 * eps * slope
        assert np.linalg.norm(hi - lo) <= tol, (b, hi, lo)
        assert np.linalg.norm(at - lo) <= tol and np.linalg.norm(at - hi) <= tol, b
        assert abs(up_hi - up_lo) <= tol


@pytest.mark.parametrize("u_prime", [0.1, 0.4, V_F])
@pytest.mark.parametrize("theta_deg", [60.0, 120.0, 90.0, 5.0])
def test_continuity_hand_follower(u_prime: float, theta_deg: float) -> None:
    check_continuity(F, basis(math.radians(theta_deg), 0.7)[0], u_prime)


def test_continuity_boundary_values_by_hand() -> None:
    # at (rho''+rho')/2 both (b) and (c) give k l sigma U' sin th;
    # at rho' + U'/(2a) both (d) and (e) give k sigma sin th U'/2
    e = ER_60
    v_mid, _ = control_law(F, 3.5 * e, UP)
    c = L_F * SIG_F * UP * SIN_60
    assert np.allclose(v_mid, K_F * c * ET_60 + KP_F * c * EP_60, atol=1e-14, rtol=0)
    b = RHO1 + UP / (2 * A_F)
    v_de, _ = control_law(F, b * e, UP)
    c = SIG_F * SIN_60 * UP / 2
    assert np.allclose(v_de, UP / 2 * ER_60 + K_F * c * ET_60 + KP_F * c * EP_60, atol=1e-12)
    # at rho' + U'/a: u_r = U', tangential 0
    v_e, up = control_law(F, (RHO1 + UP / A_F) * e, UP)
    assert np.allclose(v_e, UP * ER_60, atol=1e-12, rtol=0)
    assert up == pytest.approx(UP, rel=1e-12)


@SETTINGS
@given(f=followers(), e=unit_vectors, x=st.floats(0.01, 1.0))
def test_continuity_property(f: Follower, e: np.ndarray, x: float) -> None:
    check_continuity(f, e, x * f.gains.V)


# --- singular directions and r = 0 -------------------------------------------------------------


def all_radii(f: Follower, u_prime: float) -> list[float]:
    b = boundaries(f, u_prime)
    mids = [0.5 * b[0], *(0.5 * (p + q) for p, q in itertools.pairwise(b)), b[-1] + 1.0]
    return sorted([*b, *mids])


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("u_prime", [0.0, 0.3])
def test_straight_up_or_down_is_radial(sign: float, u_prime: float) -> None:
    e = np.array([0.0, 0.0, sign])
    for r in all_radii(F, max(u_prime, 0.1)):
        v, up = control_law(F, r * e, u_prime)
        assert np.all(np.isfinite(v))
        u_r = radial(F, r)
        assert np.allclose(v, u_r * e, atol=1e-15, rtol=0), r
        assert v[0] == 0.0 and v[1] == 0.0
        assert up == max(u_prime, abs(u_r))
        kv = kernel_law(RHO1, RHO2, A_F, AI_F, L_F, K_F, SIG_F, 0.0, 0.0, sign * r, u_prime)
        assert np.allclose(kv[:3], u_r * e, atol=1e-15, rtol=0)


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("offset", [1e-12, 1e-9, 1e-6])
@pytest.mark.parametrize("azimuth", [0.0, 1.0, 2.5, 4.0, 5.5])
def test_nearly_straight_up_is_close_to_exact(sign: float, offset: float, azimuth: float) -> None:
    u_prime = 0.3
    for r in all_radii(F, u_prime):
        exact, _ = control_law(F, np.array([0.0, 0.0, sign * r]), u_prime)
        d = np.array([offset * math.cos(azimuth), offset * math.sin(azimuth), sign * r])
        v, up = control_law(F, d, u_prime)
        assert np.all(np.isfinite(v))
        bound = 3.0 * offset * (abs(radial(F, r)) + up) / r + 1e-15
        assert np.linalg.norm(v - exact) <= bound, (r, v, exact)
        kv = np.array(kernel_law(RHO1, RHO2, A_F, AI_F, L_F, K_F, SIG_F, *d, u_prime)[:3])
        assert np.linalg.norm(kv - exact) <= bound


def test_zero_displacement_gives_zero_velocity() -> None:
    for u_prime in (0.0, 0.3):
        v, up = control_law(F, np.zeros(3), u_prime)
        assert np.all(v == 0.0)
        assert math.isfinite(up) and up >= u_prime
        kv = kernel_law(RHO1, RHO2, A_F, AI_F, L_F, K_F, SIG_F, 0.0, 0.0, 0.0, u_prime)
        assert kv[:3] == (0.0, 0.0, 0.0)
        assert all(math.isfinite(x) for x in kv)
        vt, upt, rt, ct = law_terms(
            RHO1, RHO2, A_F, AI_F, L_F, K_F, SIG_F, (0.0, 0.0, 0.0), u_prime
        )
        assert vt == (0.0, 0.0, 0.0) and rt == 0.0
        assert math.isfinite(ct) and math.isfinite(upt)


# --- Theorem 2 speed bound ---------------------------------------------------------------------


@SETTINGS
@given(f=followers(), e=unit_vectors, x=st.floats(0.0, 1.0), s=st.floats(0.0, 1.0))
def test_speed_bounded_in_theorem_1_range(f: Follower, e: np.ndarray, x: float, s: float) -> None:
    # with U' <= V (a single follower: U_leader = V) and
    # rho'' - V/a' <= r <= rho' + V/a (Theorem 1), |u| <= U' <= V (Theorem 2)
    g = f.gains
    u_prime = x * g.V
    lo, hi = f.inner_radius - g.V / g.a_inner, f.outer_radius + g.V / g.a
    r = lo + s * (hi - lo)
    v, up = control_law(f, r * e, u_prime)
    speed = float(np.linalg.norm(v))
    assert up <= g.V * (1 + 1e-12)
    assert speed <= up * (1 + 1e-12) + 1e-300
    assert speed <= g.V * (1 + 1e-12)


# --- a non-default up vector: rotation equivariance --------------------------------------------


def rotation(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


quaternions = (
    st.tuples(*[st.floats(-1, 1)] * 4).map(np.array).filter(lambda q: np.linalg.norm(q) > 1e-2)
)


@SETTINGS
@given(
    f=followers(),
    e=unit_vectors,
    q=quaternions,
    s=st.floats(0.0, 1.5),
    x=st.floats(0.0, 1.0),
    scale=st.floats(0.1, 10.0),
)
def test_rotation_equivariance(
    f: Follower, e: np.ndarray, q: np.ndarray, s: float, x: float, scale: float
) -> None:
    R = rotation(q)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) > 0
    g = f.gains
    u_prime = x * g.V
    d = s * (f.outer_radius + g.V / g.a) * e
    v, up = control_law(f, d, u_prime)
    v_rot, up_rot = control_law(f, R @ d, u_prime, up=scale * (R @ np.array([0.0, 0.0, 1.0])))
    assert up_rot == pytest.approx(up, rel=1e-9, abs=1e-12)
    # 1e-9 m/s: boundaries are continuous, so rounding of |R d| costs at most O(1e-15)
    assert np.allclose(v_rot, R @ v, atol=1e-9, rtol=0)


def test_up_default_and_explicit_agree_and_up_matters() -> None:
    d = 4.2 * ER_60
    v0, _ = control_law(F, d, UP)
    v1, _ = control_law(F, d, UP, up=np.array([0.0, 0.0, 2.0]))
    assert np.array_equal(v0, v1)
    # a different up changes the tangential part but not the radial one (u_r = a (r - rho'))
    v2, _ = control_law(F, d, UP, up=np.array([1.0, 0.0, 0.0]))
    assert np.linalg.norm(v2 - v0) > 1e-3
    assert v0 @ ER_60 == pytest.approx(0.2 * A_F, abs=1e-14)
    assert v2 @ ER_60 == pytest.approx(0.2 * A_F, abs=1e-14)


@pytest.mark.parametrize(
    ("kwargs"),
    [
        {"displacement": np.array([1.0, 2.0])},
        {"displacement": np.array([np.nan, 0.0, 1.0])},
        {"displacement": np.array([np.inf, 0.0, 1.0])},
        {"u_prime": -0.1},
        {"u_prime": math.nan},
        {"up": np.zeros(3)},
        {"up": np.array([np.nan, 0.0, 1.0])},
    ],
)
def test_bad_input_rejected(kwargs: dict[str, object]) -> None:
    args = {"displacement": np.array([1.0, 2.0, 3.0]), "u_prime": 0.1, **kwargs}
    with pytest.raises(ValueError):
        control_law(F, **args)


# --- compiled kernel against the NumPy reference -----------------------------------------------


def kernel_args(table: np.ndarray, i: int) -> tuple[float, ...]:
    row = table[i]
    return (row[OUTER], row[INNER], row[A_OUT], row[A_IN], row[L], row[K], row[SIGMA])


def states(rng: np.random.Generator, f: Follower) -> list[tuple[np.ndarray, float]]:
    """Displacements and U' covering every case of r, the exact boundaries and the poles."""
    g = f.gains
    o, i = f.outer_radius, f.inner_radius
    out = []
    u_prime = float(rng.choice([0.0, rng.uniform(0.0, g.V), rng.uniform(0.0, 2 * g.V)]))
    u_eff = max(u_prime, 1e-3)
    mid = 0.5 * (i + o)
    regions = [
        (0.0, i),
        (i, mid),
        (mid, o),
        (o, o + u_eff / (2 * g.a)),
        (o + u_eff / (2 * g.a), o + u_eff / g.a),
        (o + u_eff / g.a, o + 3 * u_eff / g.a),
    ]
    for lo, hi in regions:
        for _ in range(3):
            e = rng.normal(size=3)
            e /= np.linalg.norm(e)
            out.append((rng.uniform(lo, hi) * e, u_prime))
    axes = [np.array(a, dtype=float) for a in ([1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1])]
    for b in boundaries(f, u_prime):
        for a in axes:
            out.append((b * a, u_prime))  # |b a| == b exactly
    for r in (0.5 * i, 0.5 * (i + o), o + 0.5 * u_eff / g.a):
        for sign in (1.0, -1.0):
            out.append((np.array([0.0, 0.0, sign * r]), u_prime))
            off = 10.0 ** rng.uniform(-12, -6)
            az = rng.uniform(0, 2 * np.pi)
            out.append((np.array([off * np.cos(az), off * np.sin(az), sign * r]), u_prime))
    out.append((np.zeros(3), u_prime))
    return out


def test_kernel_agrees_with_numpy_on_random_states() -> None:
    rng = np.random.default_rng(20240607)
    followers_ = [random_follower(rng) for _ in range(100)]
    table = parameter_table(followers_)
    n = 0
    all_d, all_u, rows, kernel_v, kernel_up = [], [], [], [], []
    for idx, f in enumerate(followers_, start=1):
        for d, u_prime in states(rng, f):
            v_ref, up_ref = control_law(f, d, u_prime)
            vx, vy, vz, up_k, r_k, _ = kernel_law(*kernel_args(table, idx), *d, u_prime)
            assert np.all(np.abs(np.array([vx, vy, vz]) - v_ref) <= 1e-9), (idx, d, u_prime)
            assert abs(up_k - up_ref) <= 1e-9
            assert r_k == pytest.approx(np.linalg.norm(d), rel=1e-15, abs=0)
            all_d.append(d)
            all_u.append(u_prime)
            rows.append(idx)
            kernel_v.append((vx, vy, vz))
            kernel_up.append(up_k)
            n += 1
    assert n > 3000
    # law_terms (the scalar reference the engine's reference path uses) on the same states
    for m, (d, u_prime, idx) in enumerate(zip(all_d, all_u, rows, strict=True)):
        v_t, up_t, r_t, c_t = law_terms(*kernel_args(table, idx), tuple(d), u_prime)
        assert np.all(np.abs(np.array(v_t) - np.array(kernel_v[m])) <= 1e-9)
        assert abs(up_t - kernel_up[m]) <= 1e-9
        assert r_t == pytest.approx(np.linalg.norm(d), rel=1e-15, abs=0)
        if r_t > 0:
            assert c_t == pytest.approx(d[2] / r_t, abs=1e-15)


@SETTINGS
@given(
    f=followers(),
    e=unit_vectors,
    s=st.floats(0.0, 2.0),
    x=st.floats(0.0, 2.0),
    pole=st.booleans(),
)
def test_kernel_agrees_with_numpy_property(
    f: Follower, e: np.ndarray, s: float, x: float, pole: bool
) -> None:
    g = f.gains
    if pole:
        e = np.array([0.0, 0.0, math.copysign(1.0, e[2])])
    d = s * (f.outer_radius + g.V / g.a) * e
    u_prime = x * g.V
    v_ref, up_ref = control_law(f, d, u_prime)
    table = parameter_table([f])
    vx, vy, vz, up_k, r_k, c_k = kernel_law(*kernel_args(table, 1), *d, u_prime)
    assert np.all(np.abs(np.array([vx, vy, vz]) - v_ref) <= 1e-9)
    assert abs(up_k - up_ref) <= 1e-9
    _, up_t, r_t, c_t = law_terms(*kernel_args(table, 1), tuple(d), u_prime)
    assert up_k == up_t
    assert r_k == pytest.approx(r_t, rel=1e-15, abs=0)
    assert c_k == pytest.approx(c_t, abs=1e-15)


def test_the_corrected_gains_change_the_law_inside_the_inner_sphere() -> None:
    # a minimum radius of 0.1 m, far below rho'' / 9.2841: the corrected V is below the
    # paper's, and with k = sigma = 0, at r = 2 m < rho'' the law is case (a),
    # u = a' (r - rho'') e_r
    f = Follower(9.0, 7.0, 4.1, 0.1, 10.0, 2.1, 0.0, 0.0)
    paper, corrected = f.gains_for("paper"), f.gains_for("corrected")
    assert corrected.V < paper.V and paper == f.gains
    for name, g in (("paper", paper), ("corrected", corrected)):
        v, up = control_law(f, (0.0, 0.0, 2.0), 0.0, gains=name)
        assert v == pytest.approx((0.0, 0.0, g.a_inner * (2.0 - 4.1)), abs=1e-15)
        assert up == pytest.approx(g.a_inner * 2.1)


def test_a_target_closer_than_same_place_gives_no_radial_direction() -> None:
    # found by Hypothesis: at r = 1.3e-160 m the squares underflow and e_r loses its norm,
    # so |u| exceeded U'. Below SAME_PLACE the law treats the target as at r = 0.
    f = Follower(4.0, 3.0, 2.0, 1.0, 1.0, 1.0, -1.0, -1.0)
    e = np.array([0.0, 1.0, 1.0]) / np.sqrt(2.0)
    v, up = control_law(f, 1.3370924308988698e-160 * e, 0.0)
    assert np.linalg.norm(v) <= up and np.all(v == 0.0)
    kernel = kernel_law(*kernel_args(parameter_table([f]), 1), *(1.3370924308988698e-160 * e), 0.0)
    assert kernel[:3] == (0.0, 0.0, 0.0)
    at = kernel_law(*kernel_args(parameter_table([f]), 1), law_compiled.SAME_PLACE, 0.0, 0.0, 0.0)
    assert at[:3] == (0.0, 0.0, 0.0)  # at SAME_PLACE exactly, too
    at, _ = control_law(f, (SAME_PLACE, 0.0, 0.0), 0.0)
    assert np.all(at == 0.0)  # and in the plain law
    outside, _ = control_law(f, 1e-140 * e, 0.0)
    assert np.linalg.norm(outside) == pytest.approx(f.gains.a_inner * 2.0, rel=1e-12)
