"""The safety filter's solver on hand-derived cases: the table of at most 24 constraints (the
tightest kept), the nearest point of two constraints at an angle, the speed ball along every
axis, a table reused from follower to follower, and conflicting constraints (scaled towards 0
only for those with ``b <= 0``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmnav.method.avoidance_compiled import CONSTRAINTS, add_constraint, safe_command

KEPT = 24
"""docs/avoidance.md: at most 24 constraints, the tightest kept."""


def _rows(*constraints):
    rows = np.zeros((CONSTRAINTS, 7))  # as the engine and the controller allocate them
    count = 0
    for a, b in constraints:
        count = add_constraint(rows, count, *a, b)
    return rows, count


def test_each_constraint_takes_the_next_row():
    rows, count = _rows(((1.0, 0.0, 0.0), -0.1), ((0.0, 1.0, 0.0), -0.2))
    assert count == 2
    np.testing.assert_array_equal(rows[:2, :4], [[1.0, 0.0, 0.0, -0.1], [0.0, 1.0, 0.0, -0.2]])
    assert not rows[2:].any()


@pytest.mark.parametrize("loosest", [0, 1, 5, KEPT - 1])
def test_a_full_table_replaces_its_loosest_constraint_by_a_tighter_one(loosest):
    bs = [-0.5 - 0.01 * k for k in range(KEPT)]
    bs[loosest] = -1.0
    rows, count = _rows(*[((0.0, 0.0, 1.0), b) for b in bs])
    assert count == KEPT
    count = add_constraint(rows, count, 1.0, 0.0, 0.0, -2.0)  # looser than every kept one
    assert count == KEPT
    np.testing.assert_array_equal(rows[:KEPT, 3], bs)
    count = add_constraint(rows, count, 1.0, 0.0, 0.0, -0.2)  # tighter than the loosest
    assert count == KEPT
    expected = list(bs)
    expected[loosest] = -0.2
    np.testing.assert_array_equal(rows[:KEPT, 3], expected)
    np.testing.assert_array_equal(rows[loosest, :3], [1.0, 0.0, 0.0])


def test_a_full_table_keeps_its_constraints_against_one_only_as_tight():
    # "if tighter": a constraint with the loosest b, in another direction, changes nothing
    bs = [-0.5 - 0.01 * k for k in range(KEPT)]
    rows, count = _rows(*[((0.0, 0.0, 1.0), b) for b in bs])
    kept = rows.copy()
    assert add_constraint(rows, count, 1.0, 0.0, 0.0, min(bs)) == KEPT
    np.testing.assert_array_equal(rows, kept)


def test_of_equally_loose_constraints_the_first_is_replaced():
    # rows 3 and 7 share the loosest b = -1: the tighter newcomer takes row 3, row 7 stays
    bs = [-0.5 - 0.01 * k for k in range(KEPT)]
    bs[3] = bs[7] = -1.0
    rows, count = _rows(*[((0.0, 0.0, 1.0), b) for b in bs])
    add_constraint(rows, count, 1.0, 0.0, 0.0, -0.2)
    np.testing.assert_array_equal(rows[3, :4], [1.0, 0.0, 0.0, -0.2])
    np.testing.assert_array_equal(rows[7, :4], [0.0, 0.0, 1.0, -1.0])


def test_a_twenty_fifth_constraint_drops_the_loosest_even_if_it_binds():
    # ux <= 0.35 binds u0 = (0.5, 0, 0) but is the loosest (b = -0.35); the 24 tighter ones
    # (uz >= -0.1) do not bind, so once it is dropped u0 passes unchanged
    rows, count = _rows(((-1.0, 0.0, 0.0), -0.35), *[((0.0, 0.0, 1.0), -0.1)] * KEPT)
    assert count == KEPT
    assert safe_command(0.5, 0.0, 0.0, rows, count, 0.6) == (0.5, 0.0, 0.0, False)
    rows, count = _rows(((-1.0, 0.0, 0.0), -0.35), *[((0.0, 0.0, 1.0), -0.1)] * (KEPT - 1))
    assert safe_command(0.5, 0.0, 0.0, rows, count, 0.6)[0] == pytest.approx(0.35, abs=1e-12)


A1, A2 = (0.0, 0.6, 0.8), (0.8, 0.0, 0.6)
"""Two unit normals at an angle (a1 . a2 = 0.48)."""


def test_two_constraints_at_an_angle_meet_at_the_nearest_point():
    # from u0 = 0, a1 . u >= 0.1 and a2 . u >= 0.1 both bind: u = l (a1 + a2) with
    # l (1 + 0.48) = 0.1. The first point alternating projections find that meets both,
    # (0.0416, 0.06, 0.1112), is farther from u0.
    rows, count = _rows((A1, 0.1), (A2, 0.1))
    vx, vy, vz, active = safe_command(0.0, 0.0, 0.0, rows, count, 1.0)
    assert active
    lam = 0.1 / 1.48
    expected = [lam * (p + q) for p, q in zip(A1, A2, strict=True)]
    assert (vx, vy, vz) == pytest.approx(expected, abs=1e-9)


def test_a_command_on_a_constraints_plane_or_on_the_ball_is_returned_bit_for_bit():
    # u0 . (1, 0, 0) = 0.2 = b exactly, and |u0| = U exactly: every constraint is met
    rows, count = _rows(((1.0, 0.0, 0.0), 0.2))
    assert safe_command(0.2, 0.1, 0.0, rows, count, 1.0) == (0.2, 0.1, 0.0, False)
    rows, count = _rows()
    assert safe_command(0.0, 0.6, 0.0, rows, count, 0.6) == (0.0, 0.6, 0.0, False)


@pytest.mark.parametrize(("excess", "cut"), [(0.75e-12, False), (1.25e-12, True)])
def test_the_ball_is_met_within_a_relative_two_feasible_of_its_square(excess, cut):
    # |u0|^2 = (1 + excess)^2 U^2 against U^2 (1 + 2e-12): 1.5e-12 is within, 2.5e-12 beyond
    rows, count = _rows()
    v = safe_command(1.0 + excess, 0.0, 0.0, rows, count, 1.0)
    assert v == ((1.0, 0.0, 0.0, True) if cut else (1.0 + excess, 0.0, 0.0, False))


def test_a_command_breaking_a_constraint_off_the_axes_is_moved_onto_it():
    # a = (0.8, 0.6, 0), b = 0.35 and u0 = (0, 0.5, 0): a . u0 = 0.3, short by 0.05 along a
    rows, count = _rows(((0.8, 0.6, 0.0), 0.35))
    v = safe_command(0.0, 0.5, 0.0, rows, count, 1.0)
    assert v[3]
    assert v[:3] == pytest.approx((0.04, 0.53, 0.0), abs=1e-12)


WEDGE = ((3.0 / math.sqrt(10.0), 1.0 / math.sqrt(10.0), 0.0),
         (-3.0 / math.sqrt(10.0), 1.0 / math.sqrt(10.0), 0.0))  # fmt: skip
"""Two planes through the z axis at an angle whose cosine is 0.8: u . a >= 0 for both
keeps a wedge of half-angle atan(1/3) about +y, and each sweep of the projections shrinks
the distance to its edge by about 0.8^2."""


@pytest.mark.parametrize(
    ("back", "solved"), [(0.45, True), (0.75, False)], ids=["60 sweeps", "61 sweeps"]
)
@pytest.mark.parametrize("scale", [1.0, 4.0])
def test_the_projections_give_up_after_60_sweeps(back, solved, scale):
    # from u0 = (0, -back, 0.3) behind the wedge the nearest point is its edge's (0, 0, 0.3);
    # the projections meet the tolerance FEASIBLE max(U, 1) on their 60th sweep from
    # back = 0.45 m/s, on the 61st from 0.75 m/s, which is then the 60th iterate scaled
    # towards 0 until both b = 0 constraints hold: 0. Scaled by 4, command and bound alike,
    # every iterate and the tolerance scale exactly, and so does the answer.
    rows, count = _rows((WEDGE[0], 0.0), (WEDGE[1], 0.0))
    v = safe_command(0.0, -back * scale, 0.3 * scale, rows, count, scale)
    assert v[3]
    assert v[:3] == pytest.approx((0.0, 0.0, 0.3 * scale if solved else 0.0), abs=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("speed", [1.0, 0.6])
def test_a_command_faster_than_the_bound_is_cut_to_the_ball(axis, speed):
    # twice the bound, or just 20 % above it
    u = np.zeros(3)
    u[axis] = speed
    rows, count = _rows()
    vx, vy, vz, active = safe_command(*u, rows, count, 0.5)
    assert active
    assert (vx, vy, vz) == pytest.approx(0.5 * u / speed, abs=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_the_ball_and_a_half_space_along_each_axis_meet_at_the_nearest_point(axis):
    # u . e_axis >= 0.1 and |u| <= 0.5 from u0 = e_next: (sqrt(0.24) e_next + 0.1 e_axis)
    normal, start = np.zeros(3), np.zeros(3)
    normal[axis] = 1.0
    start[(axis + 1) % 3] = 1.0
    rows, count = _rows((tuple(normal), 0.1))
    v = safe_command(*start, rows, count, 0.5)[:3]
    assert v == pytest.approx(math.sqrt(0.24) * start + 0.1 * normal, abs=1e-9)


def test_a_table_reused_for_the_next_follower_gives_what_a_fresh_one_gives():
    rows, count = _rows((A1, 0.1), (A2, 0.1))
    first = safe_command(0.0, 0.0, 0.0, rows, count, 1.0)
    assert rows[:count, 4:].any()  # the projections' work columns
    again = safe_command(0.0, 0.0, 0.0, rows, count, 1.0)
    assert again == first


@pytest.mark.parametrize(
    ("towards", "across"),
    [
        ((0.6, 0.8, 0.0), (0.8, -0.6, 0.0)),
        ((0.8, 0.0, 0.6), (-0.6, 0.0, 0.8)),
        ((0.0, 0.6, 0.8), (0.0, 0.8, -0.6)),
    ],
)
@pytest.mark.parametrize("slack", [False, True], ids=["alone", "with a slack constraint"])
def test_an_agent_at_exactly_the_distance_d_stops_only_the_approach(towards, across, slack):
    # an agent at D along the unit n (b = 0, a = -n): u0 = 0.5 n + 0.3 t loses its part along
    # n and keeps its part 0.3 t across it (the constraint holds with equality, up to
    # rounding); t . u >= -0.1 beside it holds with slack 0.4 and changes nothing
    constraints = [(tuple(-c for c in towards), 0.0)] + [(across, -0.1)] * slack
    rows, count = _rows(*constraints)
    u0 = 0.5 * np.array(towards) + 0.3 * np.array(across)
    v = safe_command(*u0, rows, count, 1.0)
    assert v[3]
    assert v[:3] == pytest.approx(0.3 * np.array(across), abs=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_slow_command_breaking_a_constraint_is_moved_onto_it(axis):
    # u . e_axis >= 0.1 broken by u0 = -0.2 e_axis, well within |u| <= 1: u = 0.1 e_axis
    e = np.eye(3)[axis]
    rows, count = _rows((tuple(e), 0.1))
    v = safe_command(*(-0.2 * e), rows, count, 1.0)
    assert v[3]
    assert v[:3] == pytest.approx(0.1 * e, abs=1e-12)


def test_a_constraint_met_with_slack_stays_untouched_while_the_ball_cuts_the_command():
    # uz >= -0.1 holds at every point of the cut (0.5, 0, 0) of u0 = (1, 0, 0) to |u| <= 0.5
    rows, count = _rows(((0.0, 0.0, 1.0), -0.1))
    v = safe_command(1.0, 0.0, 0.0, rows, count, 0.5)
    assert v[3]
    assert v[:3] == pytest.approx((0.5, 0.0, 0.0), abs=1e-12)


E = (0.0, 0.6, 0.8)


@pytest.mark.parametrize(
    ("e", "across"), [(E, (0.3, 0.0, 0.0)), ((-0.8, 0.0, 0.6), (0.0, 0.3, 0.0))]
)
def test_conflicting_constraints_scale_the_command_until_those_with_b_at_most_0_hold(e, across):
    # e . u <= 0.2 (b = -0.2, kept by scaling) and e . u >= 0.4 (b = 0.4, a leader coming
    # closer) cannot both hold: the projections end on the second, u = 0.4 e + across,
    # which is scaled by 0.2 / 0.4
    minus_e = tuple(-c for c in e)
    rows, count = _rows((minus_e, -0.2), (e, 0.4))
    u0 = np.array(across) + 0.5 * np.array(e)
    v = safe_command(*u0, rows, count, 1.0)
    assert v[3]
    assert v[:3] == pytest.approx(0.5 * (np.array(across) + 0.4 * np.array(e)), abs=1e-9)


def test_conflicting_constraints_with_b_above_0_are_left_unscaled():
    # e . u <= -0.1 (b = 0.1) and e . u >= 0.4 (b = 0.4): nothing with b <= 0 is broken, so
    # the command is the projections' last iterate, on the second half-space, inside the ball
    minus_e = tuple(-c for c in E)
    rows, count = _rows((minus_e, 0.1), (E, 0.4))
    v = safe_command(0.0, 0.0, 1.0, rows, count, 1.0)
    assert v[3]
    # u0 = (0, 0, 1) = 0.8 e + (0, -0.48, 0.36): its part across e is kept
    assert v[:3] == pytest.approx((0.0, -0.48 + 0.24, 0.36 + 0.32), abs=1e-9)
