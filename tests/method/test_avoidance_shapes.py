"""The signed distance and outward normal of every obstacle shape, off the axes and off the
origin: a tilted plane, a sphere, a box with unequal sides from each side, its corner and
its centre, and a cylinder through its side, caps and axis, upright and tilted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmnav.method.avoidance import Obstacle, obstacle_row
from swarmnav.method.avoidance_compiled import obstacle_distance


def _distance(shape: str, at, **values):
    return obstacle_distance(obstacle_row(Obstacle(shape, values)), *at)


def test_a_tilted_plane_off_the_origin():
    # unit normal (1, 2, 2) / 3; (2, 4, 6) - (1, 2, 3) = (1, 2, 3) lies (1 + 4 + 6) / 3 above
    got = _distance("plane", (2.0, 4.0, 6.0), point=(1.0, 2.0, 3.0), normal=(1.0, 2.0, 2.0))
    assert got == pytest.approx((11.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0))


@pytest.mark.parametrize("direction", [(0.6, 0.0, 0.8), (0.48, 0.6, 0.64), (0.0, -0.6, 0.8)])
def test_a_sphere_off_the_origin(direction):
    # 2 m from the centre along a unit direction: 1.5 m outside, the normal that direction
    centre = np.array([1.0, -2.0, 3.0])
    got = _distance("sphere", centre + 2.0 * np.array(direction), center=tuple(centre),
                    radius=0.5)  # fmt: skip
    assert got == pytest.approx((1.5, *direction))


def test_at_a_spheres_centre_the_normal_is_up():
    # no direction from the centre: the distance is minus the radius and the normal +z
    got = _distance("sphere", (1.0, -2.0, 3.0), center=(1.0, -2.0, 3.0), radius=0.5)
    assert got == (-0.5, 0.0, 0.0, 1.0)


BOX = {"min": (0.0, 0.0, 0.0), "max": (1.0, 2.0, 3.0)}


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((1.5, 1.0, 1.5), (0.5, 1.0, 0.0, 0.0)),
        ((-0.5, 1.0, 1.5), (0.5, -1.0, 0.0, 0.0)),
        ((0.5, 2.5, 1.5), (0.5, 0.0, 1.0, 0.0)),
        ((0.5, -0.5, 1.5), (0.5, 0.0, -1.0, 0.0)),
        ((0.5, 1.0, 3.5), (0.5, 0.0, 0.0, 1.0)),
        ((0.5, 1.0, -0.5), (0.5, 0.0, 0.0, -1.0)),
        ((2.0, 3.0, 4.0), (math.sqrt(3.0), *[1.0 / math.sqrt(3.0)] * 3)),  # off a corner
        ((1.5, 2.5, 1.5), (math.sqrt(0.5), *[1.0 / math.sqrt(2.0)] * 2, 0.0)),  # off an edge
        ((0.5, 1.9, 1.5), (-0.1, 0.0, 1.0, 0.0)),  # inside, nearest the +y face
        ((0.5, 1.0, 0.2), (-0.2, 0.0, 0.0, -1.0)),  # inside, nearest the bottom
    ],
    ids=["+x", "-x", "+y", "-y", "+z", "-z", "corner", "edge", "inside +y", "inside -z"],
)
def test_a_box_from_each_side(point, expected):
    assert _distance("box", point, **BOX) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((1.5, -2.5, 3.5), (0.5, 0.0, -1.0, 0.0)),
        ((1.5, 1.25, 3.5), (0.25, 0.0, 1.0, 0.0)),
        ((0.5, -1.0, 3.5), (0.5, -1.0, 0.0, 0.0)),
        ((1.5, -1.0, 4.75), (0.75, 0.0, 0.0, 1.0)),
    ],
    ids=["-y", "+y", "-x", "+z"],
)
def test_a_box_off_the_origin(point, expected):
    # every corner of min (1, -2, 3), max (2, 1, 4) differs in each coordinate
    assert _distance("box", point, min=(1.0, -2.0, 3.0), max=(2.0, 1.0, 4.0)) == pytest.approx(
        expected
    )


def test_at_the_centre_of_a_cube_the_first_axis_gives_the_normal():
    # every face is 1 m away: on ties the x slab, then the y slab, is the nearest face
    assert _distance("box", (1.0, 1.0, 1.0), min=(0.0, 0.0, 0.0), max=(2.0, 2.0, 2.0)) == (
        -1.0, 1.0, 0.0, 0.0,
    )  # fmt: skip
    assert _distance("box", (2.0, 1.0, 1.0), min=(0.0, 0.0, 0.0), max=(4.0, 2.0, 2.0)) == (
        -1.0, 0.0, 1.0, 0.0,
    )  # fmt: skip


CYLINDER = {"base": (1.0, 2.0, 3.0), "axis": (0.0, 0.0, 1.0), "radius": 1.0, "height": 2.0}


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((3.0, 2.0, 4.0), (1.0, 1.0, 0.0, 0.0)),  # beside, along +x from the axis
        ((1.0, 0.5, 4.0), (0.5, 0.0, -1.0, 0.0)),  # beside, along -y
        ((1.0, 2.0, 5.5), (0.5, 0.0, 0.0, 1.0)),  # above the top cap, on the axis
        ((1.0, 2.5, 2.0), (1.0, 0.0, 0.0, -1.0)),  # below the base, within the radius
        ((3.0, 2.0, 6.0), (math.sqrt(2.0), *[1.0 / math.sqrt(2.0), 0.0, 1.0 / math.sqrt(2.0)])),
        ((1.6, 2.0, 4.0), (-0.4, 1.0, 0.0, 0.0)),  # inside, nearest the side
    ],
    ids=["side +x", "side -y", "top", "base", "rim", "inside"],
)
def test_a_cylinder_off_the_origin(point, expected):
    assert _distance("cylinder", point, **CYLINDER) == pytest.approx(expected)


def test_a_tilted_cylinder():
    # axis (0, 0.6, 0.8) from the origin: 5 m up the axis and 2 m across it along +x
    got = _distance("cylinder", (2.0, 3.0, 4.0), base=(0.0, 0.0, 0.0), axis=(0.0, 0.6, 0.8),
                    radius=1.0, height=10.0)  # fmt: skip
    assert got == pytest.approx((1.0, 1.0, 0.0, 0.0))
    # 5 m up the axis and 2 m across it along (0, 0.8, -0.6)
    got = _distance("cylinder", (0.0, 4.6, 2.8), base=(0.0, 0.0, 0.0), axis=(0.0, 0.6, 0.8),
                    radius=1.0, height=10.0)  # fmt: skip
    assert got == pytest.approx((1.0, 0.0, 0.8, -0.6))
    # 12 m up the axis, 2 m beyond the top cap: the normal is the axis itself
    got = _distance("cylinder", (0.0, 7.2, 9.6), base=(0.0, 0.0, 0.0), axis=(0.0, 0.6, 0.8),
                    radius=1.0, height=10.0)  # fmt: skip
    assert got == pytest.approx((2.0, 0.0, 0.6, 0.8))
    # 1 m below the base of a cylinder lying along -x, within its radius: the normal is +x
    got = _distance("cylinder", (1.0, 0.5, 0.0), base=(0.0, 0.0, 0.0), axis=(-1.0, 0.0, 0.0),
                    radius=1.0, height=10.0)  # fmt: skip
    assert got == pytest.approx((1.0, 1.0, 0.0, 0.0))


@pytest.mark.parametrize(
    "axis",
    [
        (0.0, 0.0, 1.0),
        (0.0, 1.0, 0.0),
        (0.0, 0.6, 0.8),
        (0.6, 0.0, 0.8),
        (0.96, 0.28, 0.0),
        (-1.0, 0.0, 0.0),
        (12.0 / 13.0, 4.0 / 13.0, 3.0 / 13.0),  # mostly along x, and off every plane of axes
    ],
)
def test_on_the_axis_the_normal_is_a_unit_vector_across_it(axis):
    # halfway up a thin cylinder the side (0.5 m away) is nearer than either cap (5 m)
    mid = 5.0 * np.array(axis)
    signed, *normal = _distance("cylinder", tuple(mid), base=(0.0, 0.0, 0.0), axis=axis,
                                radius=0.5, height=10.0)  # fmt: skip
    assert signed == pytest.approx(-0.5)
    assert np.linalg.norm(normal) == pytest.approx(1.0)
    assert np.dot(normal, axis) == pytest.approx(0.0, abs=1e-12)
