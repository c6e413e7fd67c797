"""The compiled engine against the NumPy reference on small swarms that start at rest and
follow a leader turning in 3D: every recorded array (positions, velocities, r, theta, the
acceleration peaks), the selections and the monitors agree. The runs are short enough to run
with Numba's JIT off (``make mutate``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import swarmnav as sn
from swarmnav.engine.reference import simulate_reference
from swarmnav.frames.metrics import METRIC_NAMES

HEADINGS = [(1.0, 2.0, 3.0), (-2.0, 0.5, -1.0), (0.0, -1.0, 0.4)]


def small_swarm(seed: int, speed_factor: float = 2.5, ranges=None, **changes) -> sn.Scenario:
    followers = tuple(sn.random_followers(5, seed=seed, **(ranges or {})))
    positions = sn.generate_placement(followers, leader_position=(1.0, -2.0, 0.5), seed=seed)
    speed = speed_factor * sn.leader_speed_bound(followers)
    leader = sn.from_segments(
        positions[0], speed, [(2.5 * (k + 1), h) for k, h in enumerate(HEADINGS)]
    )
    settings = dict(dt=0.02, duration=8.0, seed=seed, record_every=7, allow_unsafe=True)
    return sn.Scenario(
        followers=followers, positions=positions, leader=leader, **{**settings, **changes}
    )


def assert_same(a: sn.SimulationResult, b: sn.SimulationResult) -> None:
    np.testing.assert_array_equal(a.targets, b.targets)
    np.testing.assert_allclose(a.t_select, b.t_select, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.times, b.times, rtol=0, atol=1e-12)
    for name in ("positions", "velocities", "distances", "theta", "accel_peak_ratio"):
        np.testing.assert_allclose(
            getattr(a, name), getattr(b, name), rtol=0, atol=1e-9, err_msg=name
        )
    for name in ("max_distance_ratio", "min_distance", "max_speed_ratio", "max_accel_ratio"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, err_msg=name)
    for name in METRIC_NAMES:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9, err_msg=name)
    for kind, v in a.violations.items():
        w = b.violations[kind]
        assert (v is None) == (w is None), (kind, v, w)
        if v is not None:
            assert (v.time, v.follower) == pytest.approx((w.time, w.follower), abs=1e-12)


@pytest.mark.parametrize("seed", [1, 2])
def test_small_swarm_from_rest_matches_the_reference(seed):
    scenario = small_swarm(seed)
    compiled = sn.simulate(scenario)
    chosen = compiled.t_select[compiled.targets >= 0]
    assert len(chosen) >= 3 and len(set(chosen)) == len(chosen), "selections at distinct times"
    # the leader moves by explicit Euler along its segments
    speed = scenario.leader_speed
    for time, heading in ((1.4, HEADINGS[0]), (4.9, HEADINGS[1]), (7.0, HEADINGS[2])):
        frame = round(time / (scenario.dt * scenario.record_every))
        u = np.asarray(heading) / np.linalg.norm(heading)
        np.testing.assert_allclose(compiled.velocities[frame, 0], speed * u, atol=1e-12)
    assert_same(compiled, simulate_reference(scenario))


def test_swarm_of_sub_metre_radii_matches_the_reference():
    # every rho below 1 m: the selection grid's cells and travel budgets scale with them
    scenario = small_swarm(4, ranges={"sensing_radius": (0.5, 0.9)})
    compiled = sn.simulate(scenario)
    assert scenario.table[1:, 0].max() < 1.0 and np.sum(compiled.targets >= 0) >= 3
    assert_same(compiled, simulate_reference(scenario))


def test_small_swarm_too_fast_leader_matches_the_reference():
    scenario = small_swarm(3, speed_factor=6.0, graph_every=3, metrics_every=2)
    compiled = sn.simulate(scenario)
    assert not compiled.held
    assert_same(compiled, simulate_reference(scenario))


def test_chunks_and_threads_do_not_change_a_small_run(monkeypatch):
    scenario = small_swarm(1, metrics_every=3)
    whole = sn.simulate(scenario, parallel=False)
    threaded = sn.simulate(scenario, parallel=True)
    from swarmnav.engine import driver

    monkeypatch.setattr(driver, "_next_chunk", lambda previous, done, elapsed: 37)
    chunked = sn.simulate(scenario, parallel=False)
    for other in (threaded, chunked):
        for name in ("positions", "velocities", "distances", "theta", "accel_peak_ratio"):
            np.testing.assert_array_equal(getattr(whole, name), getattr(other, name))
        np.testing.assert_array_equal(whole.targets, other.targets)
        for name in METRIC_NAMES:
            np.testing.assert_array_equal(getattr(whole, name), getattr(other, name))
        assert np.isfinite(whole.components[::3]).all() and np.isnan(whole.components[1::3]).all()
        np.testing.assert_array_equal(whole.max_accel_ratio, other.max_accel_ratio)


def one_step_scenario(followers, positions, axis: int) -> sn.Scenario:
    """The leader moves 3 m per step (dt = 1 s) along -``axis``."""
    direction = [0.0, 0.0, 0.0]
    direction[axis] = -1.0
    leader = sn.from_segments(positions[0], 3.0, [(10.0, direction)])
    return sn.Scenario(
        followers=tuple(followers), positions=np.array(positions, dtype=float), leader=leader,
        dt=1.0, duration=3.0, record_every=1, allow_unsafe=True,
    )  # fmt: skip


F9 = sn.Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, 0.5, 1.0)
BEYOND = float(np.nextafter(9.0, 10.0))


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize(("start", "t_select"), [(9.0, 2.0 / 3.0), (BEYOND, 5.0 / 3.0)])
def test_a_mover_exactly_at_rho_before_the_step_is_sensed(axis, start, t_select):
    # The leader moves toward resting follower 1 at the origin from `start` along an axis:
    # exactly at rho = 9 it is sensed and crosses rho' = 7 at 2/3 of the first step; a
    # rounding step beyond rho it is not, and the follower selects it in the second step,
    # when it crosses rho'' = 4 (from 6 m to 3 m: at 2/3 of that step).
    leader = [0.0, 0.0, 0.0]
    leader[axis] = start
    scenario = one_step_scenario([F9], [leader, (0, 0, 0)], axis)
    for result in (sn.simulate(scenario), simulate_reference(scenario)):
        assert result.targets[1] == 0
        assert result.t_select[1] == pytest.approx(t_select, abs=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_mover_of_3_m_a_step_is_tested_within_its_budget(axis):
    # The leader moves 3 m a step towards resting follower 1, 11.5 m away: after the first
    # step (from beyond rho = 9) it is 8.5 m away, 1.5 m from rho' = 7, its travel budget;
    # the second step travels 3 m, so it is tested, and crosses rho' half way: t = 1.5 s.
    # A travel undercounted (say as 1 m a step) would skip that step and select only in
    # the third, across rho'' = 4.
    scenario = one_step_scenario([F9], [(0, 0, 0), tuple(-11.5 * np.eye(3)[axis])], axis)
    for result in (sn.simulate(scenario), simulate_reference(scenario)):
        assert result.targets[1] == 0
        assert result.t_select[1] == pytest.approx(1.5, abs=1e-12)


F2 = sn.Follower(2.0, 1.5, 1.0, 0.5, 0.6, 2.0, 0.5, 1.0)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_mover_ending_the_step_exactly_at_rho_is_sensed(axis):
    # The leader moves away from resting follower 1 from 6 m to exactly rho = 9 m and
    # crosses rho' = 7 a third of the way: it is within rho at both ends, so it is selected
    leader = [0.0, 0.0, 0.0]
    leader[axis] = -6.0
    scenario = one_step_scenario([F9], [leader, (0, 0, 0)], axis)
    for result in (sn.simulate(scenario), simulate_reference(scenario)):
        assert result.targets[1] == 0
        assert result.t_select[1] == pytest.approx(1.0 / 3.0, abs=1e-12)


@pytest.mark.parametrize("first", [F9, F2], ids=["before the step", "after the step"])
def test_a_follower_not_sensed_at_the_start_does_not_hide_the_others(first):
    # Follower 1 has the leader beyond rho before the step (rho = 9: 9.55 m, then 7.6 m) or
    # after it (rho = 2); follower 2, listed after it in the same grid cell, is crossed in
    # the first step and selects then.
    positions = [(9.0, 0, 0), (2.0, 6.5, 0), (0, 0, 0)]
    scenario = one_step_scenario([first, F9], positions, axis=0)
    for result in (sn.simulate(scenario), simulate_reference(scenario)):
        assert result.targets[2] == 0
        assert result.t_select[2] == pytest.approx(2.0 / 3.0, abs=1e-12)


def test_followers_crossed_in_the_same_step_all_follow_as_in_the_reference():
    # The leader moves from x = 8 to 5 towards followers 1 and 2 at y = +-1 and follower 3
    # at z = 1.5: all three are within rho = 9 at both ends and cross rho' = 7 in this step,
    # when (8 - 3 tau)^2 + y^2 = 49; each then follows it from where it rests.
    positions = [(8.0, 0, 0), (0, 1.0, 0), (0, -1.0, 0), (0, 0, 1.5)]
    scenario = one_step_scenario([F9] * 3, positions, axis=0)
    compiled, reference = sn.simulate(scenario), simulate_reference(scenario)
    np.testing.assert_array_equal(compiled.targets, [-1, 0, 0, 0])
    expected = [(8.0 - math.sqrt(49.0 - y * y)) / 3.0 for y in (1.0, 1.0, 1.5)]
    np.testing.assert_allclose(compiled.t_select[1:], expected, rtol=0, atol=1e-12)
    assert (compiled.positions[-1, 1:] != compiled.positions[0, 1:]).any(axis=1).all()  # moved
    assert_same(compiled, reference)


OFFSETS = [
    (x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)
]


FAR = np.array([(-1000.0 - 20.0 * i, 20.0 * j, -1000.0) for i in range(25) for j in range(40)])
"""1000 resting followers far from everything: a selection grid of 2048 buckets, so a
neighbouring cell left out of the search is almost never met through a shared bucket."""


def test_a_mover_far_from_everyone_is_tested_again_within_the_floor_of_its_budget():
    # Cells of rho = 9 m: a follower two cells ahead of the leader (at x = 20.5) is outside
    # the cells searched, so the travel budget is the floor rho - rho' = 2 m, beyond which
    # such a sphere may be met (the 1000 far followers make the grid large enough for its
    # cell not to share a bucket with those searched). The leader, at 1 m a step, crosses
    # rho' = 7 at x = 13.5.
    path = sn.from_segments(np.zeros(3), 2.0, [(10.0, (1, 0, 0))])
    scenario = sn.Scenario(
        followers=(F9,) * (1 + len(FAR)), positions=np.vstack([np.zeros(3), (20.5, 0, 0), FAR]),
        leader=path, dt=0.5, duration=8.0, record_every=1000, allow_unsafe=True,
    )  # fmt: skip
    result = sn.simulate(scenario)
    assert result.targets[1] == 0
    assert result.t_select[1] == pytest.approx(13.5 / 2.0, abs=1e-12)


@pytest.mark.parametrize("offset", OFFSETS)
def test_a_crossing_in_each_neighbouring_cell_of_a_large_grid_is_seen(offset):
    # The grid's cells (9 m) start at the leader's start, where the engine's coordinates do.
    # The leader runs 17.9 m along each axis of `offset` (to 0.1 m inside the face of its
    # cell facing `offset`) and on towards a resting follower 7.02 m further, in the
    # neighbouring cell; it crosses its rho' = 7 after (17.9 |offset| + 0.02) m at 3 m/s.
    o = np.array(offset, dtype=float)
    u = o / np.linalg.norm(o)
    run = 17.9 * np.linalg.norm(o)
    follower = (run + 7.02) * u
    assert tuple(np.floor(run * u / 9.0).astype(int) + o.astype(int)) == tuple(
        np.floor(follower / 9.0).astype(int)
    )
    path = sn.from_segments(np.zeros(3), 3.0, [(20.0, u)])
    duration = 0.1 * math.ceil((run + 0.5) / 0.3)
    scenario = sn.Scenario(
        followers=(F9,) * (1 + len(FAR)), positions=np.vstack([np.zeros(3), follower, FAR]),
        leader=path, dt=0.1, duration=duration, record_every=1000, allow_unsafe=True,
    )  # fmt: skip
    result = sn.simulate(scenario)
    assert result.targets[1] == 0
    assert result.t_select[1] == pytest.approx((run + 0.02) / 3.0, abs=1e-9)
    assert (result.targets[2:] == -1).all()
