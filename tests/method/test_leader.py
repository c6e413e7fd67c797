"""Leader paths: segments and waypoints, their velocities over time, and their rules."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import swarmnav as sn
from swarmnav.method.leader import leader_velocity


def test_segments_hold_each_velocity_until_its_time_then_stop():
    path = sn.from_segments(
        (1.0, 2.0, 3.0), 2.0, [(1.5, (3, 0, 4)), (4.0, (0, 0, 0)), (5.0, (0, -1, 0))]
    )
    np.testing.assert_array_equal(path.position, [1.0, 2.0, 3.0])
    expected = {
        0.0: (1.2, 0, 1.6),
        1.49: (1.2, 0, 1.6),
        1.5: (0, 0, 0),
        4.5: (0, -2, 0),
        5.0: (0, 0, 0),
    }
    for t, v in expected.items():
        np.testing.assert_allclose(path.velocity_at(t), v, atol=1e-15)
        np.testing.assert_allclose(leader_velocity(path.until, path.velocity, t), v, atol=1e-15)
    assert path.max_speed == pytest.approx(2.0)
    assert sn.from_segments((0, 0, 0), 1.0, []).max_speed == 0.0


def test_a_leader_path_cannot_be_changed_once_made():
    path = sn.from_segments((1.0, 2.0, 3.0), 2.0, [(1.5, (3, 0, 4))])
    with pytest.raises(dataclasses.FrozenInstanceError):
        path.position = np.zeros(3)


def test_waypoints_become_segments_at_the_given_speed():
    path = sn.from_waypoints((1.0, -1.0, 2.0), 0.5, [(4, 3, 2), (4, 3, 2), (4, 3, 4)])
    np.testing.assert_array_equal(path.position, [1.0, -1.0, 2.0])  # it starts at the start
    np.testing.assert_allclose(path.until, [10.0, 14.0])
    np.testing.assert_allclose(path.velocity, [[0.3, 0.4, 0.0], [0.0, 0.0, 0.5]])
    short = sn.from_waypoints((0.0, 0.0, 0.0), 0.5, [(0.3, 0.4, 0.0)])  # a leg of 0.5 m
    np.testing.assert_allclose(short.until, [1.0])
    np.testing.assert_allclose(short.velocity, [[0.3, 0.4, 0.0]])
    still = sn.from_waypoints((1, 1, 1), 1.0, [])
    assert still.until.shape == (0,) and still.velocity.shape == (0, 3)
    np.testing.assert_array_equal(still.velocity_at(0.0), [0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("segments", "field", "message"),
    [
        ([(-1.0, (1, 0, 0)), (2.0, (1, 0, 0))], "segments[1].until", "must be > 0 (got -1)"),
        ([(0.0, (1, 0, 0))], "segments[1].until", "must be > 0 (got 0)"),
        (
            [(1.0, (1, 0, 0)), (3.0, (0, 1, 0)), (3.0, (0, 0, 1))],
            "segments[3].until",
            "must be later than the previous segment's (3 <= 3)",
        ),
        (
            [(2.0, (1, 0, 0)), (1.5, (0, 1, 0))],
            "segments[2].until",
            "must be later than the previous segment's (1.5 <= 2)",
        ),
    ],
)
def test_segment_times_must_increase_from_zero(segments, field, message):
    with pytest.raises(sn.ParameterError) as error:
        sn.from_segments((0, 0, 0), 1.0, segments)
    assert error.value.field == field and message in str(error.value)


def test_waypoints_need_a_positive_speed():
    with pytest.raises(sn.ParameterError, match="must be > 0 to follow waypoints"):
        sn.from_waypoints((0, 0, 0), 0.0, [(1, 0, 0)])
