"""Followers, derived gains (eq. 9), the leader speed bound (eq. 2) and parameter validation."""

from __future__ import annotations

import math
import tomllib
from importlib import resources

import numpy as np
import pytest
from helpers import TABLE_1, table_1_row

from swarmnav.method.parameters import (
    A_IN,
    A_OUT,
    BAND_GAIN,
    N_COLUMNS,
    PARAMETER_NAMES,
    Follower,
    leader_speed_bound,
    parameter_problem,
    parameter_table,
    table_accel_sup,
    table_max_stable_dt,
)
from swarmnav.method.parameters import L as L_COL
from swarmnav.method.parameters import V as V_COL
from swarmnav.method.theorems import inner_accel_sup
from swarmnav.util.errors import ParameterError

# sqrt(5) (2 + sqrt(3)) = 2.2360680 * 3.7320508 = 8.3451193
C_V = 8.345119301206996
# sqrt(9 + 2 sqrt(6)) = sqrt(9 + 4.8989795) = sqrt(13.8989795) = 3.7281335
C_L = 3.7281335123042947

# V_i = min(U_i, sqrt(A_i h_i / 8.3451193)), by hand from Table 1:
#   h = min(rho - rho', rho'' - rho''') -> 2, 2, 2.5, 2.5, 2, 1.5, 2, 2.5, 2, 1.5
#   A h = 4 -> sqrt(4 / 8.3451193)    = 0.6923309  (followers 1, 2, 5, 7, 9)
#   A h = 3.75 -> sqrt(3.75 / 8.3451193) = 0.6703465 (followers 3, 4, 6, 8, 10)
#   then capped by U_i.
V_BY_HAND = [0.6, 0.6923309, 0.6703465, 0.6, 0.6923309, 0.6703465, 0.6, 0.6703465, 0.6923309, 0.6]


def table_1_followers() -> list[Follower]:
    return [Follower(**{name: TABLE_1[name][i] for name in PARAMETER_NAMES}) for i in range(10)]


VALID = {
    "sensing_radius": 9.0,
    "outer_radius": 7.0,
    "inner_radius": 4.0,
    "min_radius": 2.0,
    "max_speed": 0.6,
    "max_accel": 2.0,
    "k": 0.7,
    "sigma": 1.0,
}


def follower(**changes: object) -> Follower:
    return Follower(**{**VALID, **changes})


# --- Table 1, gains, leader bound ------------------------------------------------------------


def test_table_1_matches_paper_scenario_file() -> None:
    text = resources.files("swarmnav.scenario").joinpath("builtin/paper.toml").read_text()
    rows = tomllib.loads(text)["followers"]
    assert len(rows) == 10
    for i, row in enumerate(rows):
        for name in PARAMETER_NAMES:
            assert row[name] == TABLE_1[name][i], (i + 1, name)


def test_leader_bound_of_table_1_is_0_6000() -> None:
    followers = table_1_followers()
    bound = leader_speed_bound(followers)
    assert round(bound, 4) == 0.6000
    assert bound == pytest.approx(0.6, abs=1e-12)


def test_table_1_each_V_by_hand() -> None:
    for f, v in zip(table_1_followers(), V_BY_HAND, strict=True):
        assert pytest.approx(v, abs=5e-7) == f.gains.V
        assert f.max_speed >= f.gains.V


def test_gains_of_follower_1_by_hand() -> None:
    # rho=9, rho'=7, rho''=4, rho'''=2, U=0.6, A=2
    # h  = min(9 - 7, 4 - 2) = 2
    # V  = min(0.6, sqrt(2*2 / (sqrt5 (2 + sqrt3)))) = min(0.6, 0.6923) = 0.6
    # a  = 0.6 / 2 = 0.3 ; a' = 0.6 / 2 = 0.3
    # l  = min(1, 3*2 / (2 * sqrt(9 + 2 sqrt6) * 0.36)) = min(1, 6 / 2.684256) = min(1, 2.2353) = 1
    g = table_1_followers()[0].gains
    assert g.h == pytest.approx(2.0, abs=1e-15)
    assert pytest.approx(0.6, abs=1e-15) == g.V
    assert g.a == pytest.approx(0.3, abs=1e-15)
    assert g.a_inner == pytest.approx(0.3, abs=1e-15)
    assert g.l == 1.0
    unclipped = 3 * 2 / (2 * math.sqrt(9 + 2 * math.sqrt(6)) * 0.36)
    assert unclipped == pytest.approx(2.2352561, abs=1e-6)


def test_gains_of_follower_2_by_hand_l_below_1_and_V_below_U() -> None:
    # Table 1 follower 2: rho=6, rho'=4, rho''=3, rho'''=1, U=0.7, A=2
    # h  = min(6 - 4, 3 - 1) = 2
    # V  = min(0.7, sqrt(2*2 / 8.3451193)) = min(0.7, sqrt(0.4793223)) = 0.6923309  (< U)
    # a  = 0.6923309 / 2 = 0.3461655 ; a' = 0.6923309 / 2 = 0.3461655
    # l  = min(1, (4 - 3)*2 / (2 * 3.7281335 * 0.4793223))
    #    = min(1, 2 / 3.5739381) = 0.5596044  (< 1)
    # (the (fix) in METHOD.md: V**2 outside the root; the OCR reading would give
    #  l = min(1, 2 / (2 sqrt(9 + 2 sqrt6 * 0.4793223))) = min(1, 0.297) -- a different number)
    g = table_1_followers()[1].gains
    assert g.h == pytest.approx(2.0, abs=1e-15)
    assert pytest.approx(0.6923309, abs=1e-7) == g.V
    assert g.V < 0.7
    assert g.a == pytest.approx(0.3461655, abs=1e-7)
    assert g.a_inner == pytest.approx(0.3461655, abs=1e-7)
    assert g.l == pytest.approx(0.5596044, abs=1e-7)
    assert g.l < 1.0
    # exact formula, written independently of the module's constants
    V = math.sqrt(4.0 / (math.sqrt(5.0) * (2.0 + math.sqrt(3.0))))
    assert pytest.approx(V, rel=1e-14) == g.V
    assert g.l == pytest.approx(
        2.0 / (2.0 * math.sqrt(9.0 + 2.0 * math.sqrt(6.0)) * V**2), rel=1e-14
    )


def test_gains_with_different_outer_and_inner_gaps() -> None:
    # rho=10, rho'=9, rho''=5, rho'''=2, U=5, A=1
    # h = min(1, 3) = 1 ; V = min(5, sqrt(1/8.3451193)) = 0.3461655
    # a = V / 1 = 0.3461655 ; a' = V / 3 = 0.1153885
    # l = min(1, 4*1 / (2 * 3.7281335 * V^2)) = min(1, 4 / (7.456267 * 0.1198306))
    #   = min(1, 4.477) = 1
    g = Follower(10.0, 9.0, 5.0, 2.0, 5.0, 1.0, 0.0, 0.0).gains
    assert g.h == 1.0
    assert pytest.approx(0.3461655, abs=1e-7) == g.V
    assert g.a == pytest.approx(0.3461655, abs=1e-7)
    assert g.a_inner == pytest.approx(0.1153885, abs=1e-7)
    assert g.l == 1.0
    # and with h from the inner gap: rho''-rho''' = 0.5 < rho - rho' = 1
    g2 = Follower(10.0, 9.0, 5.0, 4.5, 5.0, 1.0, 0.0, 0.0).gains
    assert g2.h == 0.5
    assert pytest.approx(math.sqrt(0.5 / C_V), rel=1e-14) == g2.V
    assert g2.a == pytest.approx(g2.V / 1.0, rel=1e-14)
    assert g2.a_inner == pytest.approx(g2.V / 0.5, rel=1e-14)


def test_l_formula_randomly_against_independent_evaluation() -> None:
    rng = np.random.default_rng(7)
    for _ in range(200):
        m = rng.uniform(0.1, 3)
        i = m + rng.uniform(0.05, 3)
        o = i + rng.uniform(0.05, 3)
        rho = o + rng.uniform(0.05, 3)
        U, A = rng.uniform(0.05, 3), rng.uniform(0.05, 3)
        g = Follower(rho, o, i, m, U, A, 0.0, 0.0).gains
        h = min(rho - o, i - m)
        V = min(U, math.sqrt(A * h / C_V))
        assert g.h == pytest.approx(h, rel=1e-14)
        assert pytest.approx(V, rel=1e-14) == g.V
        assert g.a == pytest.approx(V / (rho - o), rel=1e-14)
        assert g.a_inner == pytest.approx(V / (i - m), rel=1e-14)
        assert g.l == pytest.approx(min(1.0, (o - i) * A / (2 * C_L * V * V)), rel=1e-14)
        assert 0 < g.l <= 1 and 0 < g.V <= U


def test_leader_bound_is_min_of_V() -> None:
    followers = table_1_followers()
    fast = Follower(20.0, 10.0, 5.0, 1.0, 0.3, 100.0, 0.0, 0.0)  # V = U = 0.3
    assert leader_speed_bound([*followers, fast]) == 0.3
    assert leader_speed_bound([followers[2]]) == pytest.approx(0.6703465, abs=1e-7)


@pytest.mark.parametrize(
    ("equal", "message"),
    [
        ({"min_radius": 4.0}, "min_radius: must be smaller than inner_radius (4 >= 4)"),
        ({"inner_radius": 7.0}, "inner_radius: must be smaller than outer_radius (7 >= 7)"),
        ({"outer_radius": 9.0}, "outer_radius: must be smaller than sensing_radius (9 >= 9)"),
    ],
)
def test_equal_radii_are_refused(equal, message) -> None:
    # the radii are strictly ordered, min < inner < outer < sensing (follower 1: 2, 4, 7, 9 m)
    with pytest.raises(ParameterError) as info:
        Follower(**{**table_1_row(1), **equal})
    assert str(info.value) == message


def test_the_first_follower_breaking_a_rule_is_the_one_named() -> None:
    # followers 2 and 3 (rows 1 and 2) both break a rule: row 1 is reported, with its rule
    columns = {name: np.array(TABLE_1[name][:3], dtype=float) for name in PARAMETER_NAMES}
    columns["k"][1:] = (1.5, -2.0)
    assert parameter_problem(columns) == (1, "k", "must satisfy |k| <= 1 (got 1.5)")


def test_a_min_radius_of_zero_is_refused() -> None:
    with pytest.raises(ParameterError) as info:
        Follower(**{**table_1_row(1), "min_radius": 0.0})
    assert str(info.value) == "min_radius: must be > 0 (got 0)"


def test_a_trusted_follower_holds_the_values_given() -> None:
    values = table_1_row(3)
    trusted = Follower.trusted(values)
    assert trusted.as_dict() == values and trusted == Follower(**values)


def test_trusted_rows_are_the_followers_of_each_row_in_order() -> None:
    followers = table_1_followers()
    rows = np.array([[f.as_dict()[name] for name in PARAMETER_NAMES] for f in followers])
    assert Follower.trusted_rows(rows) == tuple(followers)
    assert Follower.trusted_rows(rows[3]) == (followers[3],)  # one row, flat


def test_leader_bound_needs_followers() -> None:
    with pytest.raises(ParameterError) as info:
        leader_speed_bound([])
    assert info.value.field == "followers"


def test_parameter_table_layout() -> None:
    followers = table_1_followers()
    table = parameter_table(followers)
    assert table.shape == (11, N_COLUMNS)
    assert np.all(table[0] == 0.0)
    for i, f in enumerate(followers, start=1):
        for c, name in enumerate(PARAMETER_NAMES):
            assert table[i, c] == getattr(f, name)
        g = f.gains
        assert table[i, A_OUT] == g.a
        assert table[i, A_IN] == g.a_inner
        assert table[i, L_COL] == g.l
        assert table[i, V_COL] == g.V


# --- validation ------------------------------------------------------------------------------


def assert_rejected(field: str, **changes: object) -> None:
    with pytest.raises(ParameterError) as info:
        follower(**changes)
    assert isinstance(info.value, ValueError)
    assert info.value.field == field
    assert str(info.value).startswith(field)
    assert "\n" not in str(info.value)


def test_valid_follower_is_accepted_and_converted_to_float() -> None:
    f = follower(sensing_radius=9, k=np.float64(0.5), sigma=-1)
    assert type(f.sensing_radius) is float and f.sensing_radius == 9.0
    assert type(f.k) is float and f.k == 0.5
    assert f.sigma == -1.0
    assert f.as_dict() == {**VALID, "k": 0.5, "sigma": -1.0}


@pytest.mark.parametrize(
    ("field", "changes"),
    [
        # rho''' < rho''
        ("min_radius", {"min_radius": 4.0}),
        ("min_radius", {"min_radius": 4.5}),
        # rho'' < rho'
        ("inner_radius", {"inner_radius": 7.0}),
        ("inner_radius", {"inner_radius": 8.0}),
        # rho' < rho
        ("outer_radius", {"outer_radius": 9.0}),
        ("outer_radius", {"outer_radius": 9.5}),
        # rho''' > 0
        ("min_radius", {"min_radius": 0.0}),
        ("min_radius", {"min_radius": -1.0}),
        ("max_speed", {"max_speed": 0.0}),
        ("max_speed", {"max_speed": -0.1}),
        ("max_accel", {"max_accel": 0.0}),
        ("max_accel", {"max_accel": -2.0}),
        ("k", {"k": 1.0000001}),
        ("k", {"k": -1.5}),
        ("sigma", {"sigma": 1.0000001}),
        ("sigma", {"sigma": -2.0}),
    ],
)
def test_rule_rejected(field: str, changes: dict[str, float]) -> None:
    assert_rejected(field, **changes)


@pytest.mark.parametrize(
    ("field", "value"),
    [("max_speed", 0.0), ("max_speed", -0.1), ("max_accel", 0.0), ("max_accel", -2.0)],
)
def test_a_speed_or_acceleration_not_above_0_is_refused_for_that(field: str, value: float) -> None:
    # not for the gains it would break further down (V = 0 underflows)
    with pytest.raises(ParameterError) as info:
        follower(**{field: value})
    assert str(info.value) == f"{field}: must be > 0 (got {value:g})"


def test_a_follower_cannot_be_changed_after_it_was_checked() -> None:
    f = follower()
    with pytest.raises(AttributeError):
        f.max_speed = -1.0  # type: ignore[misc]
    assert f.max_speed == VALID["max_speed"]


def test_the_gains_cannot_be_changed_either() -> None:
    gains = follower().gains
    with pytest.raises(AttributeError):
        gains.V = 1.0  # type: ignore[misc]
    assert gains.V == 0.6  # U, below sqrt(A h / 8.3451193) = 0.692 m/s


# U = 0.2 m/s is below sqrt(A h / 8.3451193) (A = 2, h = 0.5 m: 0.346 m/s), so V = 0.2 m/s;
# a = V / (rho - rho'), a' = V / (rho'' - rho''')
OUTER_GAIN_04 = follower(sensing_radius=5.5, outer_radius=5.0, min_radius=2.0, max_speed=0.2)
"""a = 0.2 / 0.5 = 0.4 1/s, a' = 0.2 / 2 = 0.1 1/s."""
INNER_GAIN_04 = follower(sensing_radius=9.0, outer_radius=5.0, min_radius=3.5, max_speed=0.2)
"""a = 0.2 / 4 = 0.05 1/s, a' = 0.2 / 0.5 = 0.4 1/s."""
SLOW = follower(sensing_radius=9.0, outer_radius=5.0, min_radius=2.0, max_speed=0.2)
"""a = 0.2 / 4 = 0.05 1/s, a' = 0.2 / 2 = 0.1 1/s."""


@pytest.mark.parametrize("fast", [OUTER_GAIN_04, INNER_GAIN_04], ids=["a", "a_inner"])
def test_the_max_stable_dt_is_set_by_the_largest_gain_even_of_follower_1(fast) -> None:
    # 1 / max_i max(a_i, a'_i) = 1 / 0.4 = 2.5 s, wherever the fast follower is; 10 s without it
    assert table_max_stable_dt(parameter_table([fast, SLOW])) == pytest.approx(2.5, rel=1e-12)
    assert table_max_stable_dt(parameter_table([SLOW, fast])) == pytest.approx(2.5, rel=1e-12)
    assert table_max_stable_dt(parameter_table([SLOW])) == pytest.approx(10.0, rel=1e-12)


def test_the_tables_theorem_4_supremum_is_each_followers() -> None:
    followers = table_1_followers()
    sup = table_accel_sup(parameter_table(followers))
    assert sup.shape == (len(followers),)
    for i, f in enumerate(followers):
        alone = inner_accel_sup(
            np.array([f.gains.V]), np.array([f.max_accel]), np.array([f.inner_radius]),
            np.array([f.min_radius]),
        )  # fmt: skip
        assert sup[i] == pytest.approx(alone[0], rel=1e-15)


def test_a_band_narrower_than_the_smallest_normal_number_is_fine_while_its_gain_is() -> None:
    # rho' - rho'' = 1e-310 (subnormal) at radii near 1e-300: l = 1.1e-10, and the band gain
    # 2 l / (rho' - rho'') = 2.2e300 is a normal number, as is every other gain
    f = Follower(3e-300, 2e-300 + 1e-310, 2e-300, 1e-300, 1.0, 1.0, 0.5, 1.0)
    assert f.outer_radius - f.inner_radius < np.finfo(float).tiny
    band_gain = parameter_table([f])[1, BAND_GAIN]
    assert band_gain == pytest.approx(2.0 * f.gains.l / (f.outer_radius - f.inner_radius))
    assert np.finfo(float).tiny < band_gain < np.finfo(float).max


def test_boundaries_of_k_and_sigma_accepted() -> None:
    for value in (-1.0, 0.0, 1.0):
        f = follower(k=value, sigma=value)
        assert f.k == value and f.sigma == value


@pytest.mark.parametrize("field", PARAMETER_NAMES)
@pytest.mark.parametrize(
    "bad", [math.nan, math.inf, -math.inf, True, False, "1.0", None, np.nan], ids=repr
)
def test_non_finite_or_non_number_rejected(field: str, bad: object) -> None:
    assert_rejected(field, **{field: bad})


def test_a_subnormal_min_radius_is_refused_by_name():
    # x = (rho'' - rho''')/rho''' of Theorem 4 would overflow; found by the fuzz suite
    with pytest.raises(ParameterError) as caught:
        Follower(**{**table_1_row(1), "min_radius": 5e-324})
    assert caught.value.field == "min_radius"
    assert "x = (rho'' - rho''') / rho''' overflows" in caught.value.rule
    Follower(**{**table_1_row(1), "min_radius": 1e-300})  # small but x stays finite
