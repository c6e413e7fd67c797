"""The safety filter on hand-derived cases: a head-on pair, a follower heading into a plane,
a safe command left bit for bit, the signed distance of every shape, and obstacles sensed
only within the sensing radius."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmnav.engine import avoidance, robot_loop
from swarmnav.method.avoidance import Obstacle, obstacle_row
from swarmnav.method.avoidance_compiled import (
    AT_REST,
    CONSTRAINTS,
    FULL_SHARE,
    HALF_SHARE,
    add_constraint,
    add_obstacle_constraints,
    agent_constraint,
    in_reach,
    obstacle_distance,
    safe_command,
)
from swarmnav.method.parameters import Follower, parameter_table
from swarmnav.util import grid


def _rows(*constraints):
    rows = np.zeros((CONSTRAINTS, 7))
    count = 0
    for a, b in constraints:
        count = add_constraint(rows, count, *a, b)
    return rows, count


def test_a_head_on_pair_each_slows_to_its_half_of_the_gap():
    # i at 0 and j at 1 m move towards each other at 0.5 m/s; D = 0.3 m, gamma = 1/s, both
    # moving, last velocities +0.5 and -0.5 along x: a = (-1, 0, 0) and
    # b = (-gamma (1 - 0.3) + a . (v_i + v_j)) / 2 = -0.35 (the velocities cancel)
    rows, count = _rows(((-1.0, 0.0, 0.0), -0.35))
    vx, vy, vz, active = safe_command(0.5, 0.0, 0.0, rows, count, 0.6)
    assert active
    assert (vx, vy, vz) == pytest.approx((0.35, 0.0, 0.0), abs=1e-12)


def test_a_follower_heading_into_a_plane_keeps_its_sideways_motion():
    # 0.5 m above the plane z = 0, D = 0.3 m, gamma = 1/s: uz >= -(0.5 - 0.3) = -0.2
    row = obstacle_row(Obstacle("plane", {"point": (0.0, 0.0, 0.0), "normal": (0.0, 0.0, 2.0)}))
    signed, nx, ny, nz = obstacle_distance(row, 0.1, 0.2, 0.5)
    assert (signed, nx, ny, nz) == (0.5, 0.0, 0.0, 1.0)
    rows, count = _rows(((nx, ny, nz), -(signed - 0.3)))
    vx, vy, vz, active = safe_command(0.3, 0.0, -0.4, rows, count, 0.6)
    assert active
    assert (vx, vy, vz) == pytest.approx((0.3, 0.0, -0.2), abs=1e-12)


def test_a_safe_command_is_returned_bit_for_bit():
    u = (0.123456789, -0.2718281828, 0.0314159)
    rows, count = _rows(((-1.0, 0.0, 0.0), -0.35), ((0.0, 0.0, 1.0), -0.2))
    vx, vy, vz, active = safe_command(*u, rows, count, 0.6)
    assert not active
    assert (vx, vy, vz) == u


def test_the_speed_ball_and_a_half_space_meet_at_the_nearest_point():
    # uz >= 0.1 and |u| <= 0.5 from u0 = (1, 0, 0): the nearest point is (sqrt(0.24), 0, 0.1)
    rows, count = _rows(((0.0, 0.0, 1.0), 0.1))
    vx, vy, vz, _ = safe_command(1.0, 0.0, 0.0, rows, count, 0.5)
    assert (vx, vy, vz) == pytest.approx((math.sqrt(0.24), 0.0, 0.1), abs=1e-9)


@pytest.mark.parametrize(
    ("share", "b"),
    [(AT_REST, -5.0), (FULL_SHARE, -5.0 - 1.1), (HALF_SHARE, 0.5 * (-5.0 - 1.3))],
    ids=["at rest", "full share", "half share"],
)
def test_an_agent_constraint_in_three_dimensions_by_hand(share, b):
    # d = (1, 2, 2), r = 3: a = -d / r; D = 0.5 m, gamma = 2/s: -gamma h = -2 (3 - 0.5) = -5;
    # v = (0.3, 0.6, 0.9): a . v = -3.3 / 3; o + v = (0.9, 0.3, 1.2): a . (o + v) = -3.9 / 3
    got = agent_constraint(1.0, 2.0, 2.0, 3.0, 0.5, 2.0, share, 0.6, -0.3, 0.3, 0.3, 0.6, 0.9)
    assert got == pytest.approx((-1.0 / 3.0, -2.0 / 3.0, -2.0 / 3.0, b), abs=1e-15)


def test_an_agent_or_obstacle_at_exactly_the_reach_constrains_nothing():
    # the reach D + 2 U horizon is the distance from which no |u| <= U can be bound
    assert in_reach(1.25, 1.5) and not in_reach(1.5, 1.5) and not in_reach(0.0, 1.5)
    plane = obstacle_row(Obstacle("plane", {"point": (0.0, 0.0, 0.0), "normal": (0.0, 0.0, 1.0)}))
    rows = np.zeros((CONSTRAINTS, 7))
    assert add_obstacle_constraints(rows, 0, plane[None], 0.0, 0.0, 1.5, 2.0, 1.5, 0.5, 2.0) == 0
    assert add_obstacle_constraints(rows, 0, plane[None], 0.0, 0.0, 1.25, 2.0, 1.5, 0.5, 2.0) == 1
    assert tuple(rows[0, :4]) == (0.0, 0.0, 1.0, -2.0 * (1.25 - 0.5))


def test_an_obstacle_at_exactly_the_sensing_radius_is_sensed():
    # the plane z = 0 is 1.25 m below the follower: sensed within rho = 1.25 m, not 1.2 m
    plane = obstacle_row(Obstacle("plane", {"point": (0.0, 0.0, 0.0), "normal": (0.0, 0.0, 1.0)}))
    rows = np.zeros((CONSTRAINTS, 7))
    assert add_obstacle_constraints(rows, 0, plane[None], 0.0, 0.0, 1.25, 1.2, 1.5, 0.5, 2.0) == 0
    assert add_obstacle_constraints(rows, 0, plane[None], 0.0, 0.0, 1.25, 1.25, 1.5, 0.5, 2.0) == 1
    assert tuple(rows[0, :4]) == (0.0, 0.0, 1.0, -2.0 * (1.25 - 0.5))


def test_an_obstacle_out_of_sight_does_not_hide_the_ones_after_it():
    # a sphere 5 m away (beyond rho = 2 m) listed before the plane 1.25 m below
    far = obstacle_row(Obstacle("sphere", {"center": (6.0, 0.0, 1.25), "radius": 1.0}))
    plane = obstacle_row(Obstacle("plane", {"point": (0.0, 0.0, 0.0), "normal": (0.0, 0.0, 1.0)}))
    rows = np.zeros((CONSTRAINTS, 7))
    count = add_obstacle_constraints(rows, 0, np.stack([far, plane]), 0.0, 0.0, 1.25, 2.0, 1.5,
                                     0.5, 2.0)  # fmt: skip
    assert count == 1
    assert tuple(rows[0, :4]) == (0.0, 0.0, 1.0, -2.0 * (1.25 - 0.5))


SHAPES = {
    "plane": {"point": (0.0, 0.0, -1.0), "normal": (0.0, 0.0, 1.0)},
    "sphere": {"center": (0.0, 0.0, -3.0), "radius": 2.0},
    "box": {"min": (-1.0, -1.0, -4.0), "max": (1.0, 1.0, -1.0)},
    "cylinder": {"base": (0.0, 0.0, -1.0), "axis": (0.0, 0.0, -3.0), "radius": 1.0, "height": 2.0},
}
"""Every shape with its top face (or point) 1 m below the origin, under the origin."""


@pytest.mark.parametrize("shape", list(SHAPES))
def test_every_shape_is_one_metre_below_the_origin(shape):
    row = obstacle_row(Obstacle(shape, SHAPES[shape]))
    assert obstacle_distance(row, 0.0, 0.0, 0.0) == pytest.approx((1.0, 0.0, 0.0, 1.0))
    inside, *_ = obstacle_distance(row, 0.0, 0.0, -1.5)
    assert inside == pytest.approx(-0.5)


def _filtered(shape: str, height: float) -> tuple[tuple[float, float, float], bool]:
    """Follower 1 (sensing radius 2 m) ``height`` m above a shape's top, commanded straight
    down at 0.5 m/s, with D = 0.3 m and gamma = 0.01/s (so that a constraint 2 m away binds)."""
    follower = Follower(
        sensing_radius=2.0, outer_radius=1.5, inner_radius=1.0, min_radius=0.5,
        max_speed=0.6, max_accel=2.0, k=0.5, sigma=1.0,
    )  # fmt: skip
    table = parameter_table([follower])
    pos = np.array([[1000.0, 0.0, 0.0], [0.0, 0.0, height - 1.0]])
    exists = np.ones(2, dtype=np.bool_)
    sensing = (np.zeros(2), np.zeros(2, dtype=np.int64), 0.0, 0)
    inv_cell = 1.0 / 2.0
    starts, items, mask, item_cells = grid.build_keyed(pos, np.array([1]), inv_cell)
    cells = (starts, items, mask, inv_cell, 2.0, item_cells)
    params = np.array([0.3, 0.01, 100.0, 0.6])
    rows = np.zeros((CONSTRAINTS, 7))
    obstacles = obstacle_row(Obstacle(shape, SHAPES[shape]))[None]
    vx, vy, vz, active = robot_loop.filter_follower(
        table, sensing, pos[None], 0, 0, 1, 0.01, 1, 0.0, 0.0, -0.5, pos, exists,
        np.zeros(2, dtype=np.bool_), cells, params, obstacles, rows, True,
    )  # fmt: skip
    return (vx, vy, vz), active


@pytest.mark.parametrize("shape", list(SHAPES))
def test_an_obstacle_is_sensed_only_within_the_sensing_radius(shape):
    beyond, active = _filtered(shape, 2.01)
    assert not active and beyond == (0.0, 0.0, -0.5)
    within, active = _filtered(shape, 1.99)
    # uz >= -gamma (1.99 - 0.3)
    assert active and within == pytest.approx((0.0, 0.0, -0.01 * 1.69), abs=1e-12)


def test_the_run_monitors_start_with_nothing_seen():
    run = avoidance.initial_run_monitors()
    assert math.isinf(run[avoidance.MIN_PAIR]) and math.isinf(run[avoidance.FIRST_TIME])
