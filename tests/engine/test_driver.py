"""The driver's own decisions: when the update runs on all threads, which loop a scenario
takes, how many frames a chunk holds, the first contact of a run as a violation, where the
obstacles are measured from, and the wall time it reports."""

from __future__ import annotations

import time

import numba
import numpy as np
import pytest
from helpers import changed, small_scenario

from swarmnav.engine import avoidance, driver
from swarmnav.engine.driver import (
    PARALLEL_THRESHOLD,
    _next_chunk,
    collision_violation,
    simulate,
    use_threads,
)
from swarmnav.results.result import Violation
from swarmnav.scenario.scenario import scenario_from_dict


@pytest.fixture
def two_threads():
    before = numba.get_num_threads()
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    yield numba.get_num_threads()
    numba.set_num_threads(before)


def test_threads_from_the_threshold_on_and_only_with_more_than_one(two_threads):
    assert not use_threads(PARALLEL_THRESHOLD - 1)
    assert use_threads(PARALLEL_THRESHOLD) == (two_threads > 1)
    assert use_threads(10 * PARALLEL_THRESHOLD) == (two_threads > 1)
    numba.set_num_threads(1)
    assert not use_threads(10 * PARALLEL_THRESHOLD)


def test_chunks_grow_towards_the_target_wall_time():
    # 1000 steps took 0.05 s: 2000 steps take CHUNK_SECONDS = 0.1 s, within 8-fold growth;
    # a chunk too quick to time grows 4-fold; at least 100 steps, at most 8 times the last
    assert _next_chunk(1000, 1000, 0.05) == 2000
    assert _next_chunk(1000, 1000, 0.0) == 4000
    assert _next_chunk(1000, 1000, 100.0) == 100
    assert _next_chunk(1000, 1000, 1e-6) == 8000


def test_a_run_without_contact_has_no_collision_violation():
    assert collision_violation(avoidance.initial_run_monitors()) is None


def test_the_first_contact_is_the_collision_violation():
    run = avoidance.initial_run_monitors()
    run[avoidance.FIRST_TIME] = 12.5
    run[avoidance.FIRST_AGENT] = 3
    run[avoidance.FIRST_VALUE] = 0.21
    assert collision_violation(run) == Violation(12.5, 3, 0.21)


def test_the_wall_time_is_the_time_the_run_took():
    scenario = scenario_from_dict(small_scenario(), "small.toml")
    before = time.perf_counter()
    result = simulate(scenario)
    took = time.perf_counter() - before
    assert 0.0 < result.wall_time <= took


def small(duration: float = 1.0, **tables) -> dict:
    """:func:`helpers.small_scenario` for ``duration`` seconds, with these tables."""
    data = changed(small_scenario(), ("simulation", "duration"), duration)
    for name, table in tables.items():
        data = changed(data, (name,), table)
    return data


def test_an_imperfect_scenario_takes_the_robot_loop_without_a_collision_guarantee():
    # 1 cm of sensing noise steers follower 1 (8 m from the leader, beyond its rho' = 7, and
    # following it from the start) off the ideal run; without [avoidance] there is no
    # collision guarantee nor filter monitors
    data = changed(small(sensing={"noise": 0.01}), ("followers", 0, "position"), [8.0, 0, 0])
    noisy = scenario_from_dict(data, "noisy.toml", check_placement=False)
    on_leader = np.array([-1, 0, -1, -1])
    default = simulate(noisy, targets=on_leader)
    robots = simulate(noisy, targets=on_leader, robot_loop=True)
    ideal = simulate(noisy, targets=on_leader, robot_loop=False)
    assert np.array_equal(default.positions, robots.positions)
    assert not np.array_equal(default.positions, ideal.positions)
    assert set(default.violations) == {"distance", "speed", "acceleration", "connectivity"}
    assert default.avoidance_run is None and default.avoidance_followers is None


CENTRE, RADIUS = np.array([0.3, 0.0, 0.0]), 0.1
"""A ball on the leader's path (the leader, the user's path, is not filtered: it drives
through the centre at t = 0.6 s)."""


def ball_run(shift: tuple[float, float, float] = (0.0, 0.0, 0.0)):
    """The small scenario with ``[avoidance]`` and the ball, every step a frame, everything
    moved by ``shift`` (m); its run."""
    data = small(
        avoidance={"distance": 0.3},
        obstacles=[{"shape": "sphere", "center": (CENTRE + shift).tolist(), "radius": RADIUS}],
    )
    data["simulation"]["record_every"] = 1
    data["leader"]["position"] = list(shift)
    for f in data["followers"]:
        f["position"] = (np.add(f["position"], shift)).tolist()
    return simulate(scenario_from_dict(data, "ball.toml")), CENTRE + shift


def test_obstacles_are_measured_where_the_frames_put_the_agents():
    result, centre = ball_run()
    clearance = np.linalg.norm(result.positions - centre, axis=2) - RADIUS
    least = result.report["avoidance"]["min_obstacle_distance"][0]
    assert least["distance"] == pytest.approx(clearance.min(), abs=1e-12)
    assert least["distance"] == pytest.approx(-RADIUS, abs=1e-12)  # the leader at the centre
    assert least["time"] == pytest.approx(0.6, abs=1e-12)
    first = result.violations["collision_free"]
    assert first.follower == 0 and first.time == result.times[np.argmax(clearance[:, 0] < 0.3)]


def test_obstacles_stay_where_the_scenario_puts_them_when_the_leader_starts_elsewhere():
    result, centre = ball_run((10.0, 0.0, 0.0))
    clearance = np.linalg.norm(result.positions - centre, axis=2) - RADIUS
    least = result.report["avoidance"]["min_obstacle_distance"][0]
    assert least["distance"] == pytest.approx(clearance.min(), abs=1e-9)


class ChunkSizes(driver.MemoryFrames):
    """Frames kept in memory, with the number of frames of each chunk."""

    def __init__(self, n_frames: int, n_agents: int) -> None:
        super().__init__(n_frames, n_agents)
        self.sizes: list[int] = []

    def append(self, chunk) -> None:
        assert len(chunk[0]) > 0, "a chunk without a frame"
        self.sizes.append(len(chunk[0]))
        super().append(chunk)


def test_a_chunk_holds_one_frame_when_one_frame_is_over_the_budget(monkeypatch):
    # 200 steps, a frame every 7 and at the last: with a budget below one frame's bytes every
    # chunk runs record_every steps and holds one frame (the last, 196 to 200, two)
    data = changed(small(2.0), ("simulation", "record_every"), 7)
    scenario = scenario_from_dict(data)
    whole = simulate(scenario)
    monkeypatch.setattr(driver, "CHUNK_FRAME_BYTES", 1)
    sink, done = ChunkSizes(len(whole.times), scenario.n + 1), []
    chunked = simulate(scenario, progress=lambda steps, total: done.append(steps), frames_to=sink)
    assert sink.sizes == [1] * 28 + [2]
    assert done == [*range(7, 197, 7), 200]
    np.testing.assert_array_equal(whole.positions, chunked.positions)
    np.testing.assert_array_equal(whole.times, chunked.times)


def test_followers_started_on_a_target_are_selected_at_zero_and_the_others_not_yet():
    # follower 1 starts following the leader; 2 and 3, at rest, select nothing in 0.05 s
    scenario = scenario_from_dict(small(0.05))
    result = simulate(scenario, targets=np.array([-1, 0, -1, -1]))
    np.testing.assert_array_equal(result.targets, [-1, 0, -1, -1])
    np.testing.assert_array_equal(result.t_select, [np.nan, 0.0, np.nan, np.nan])
