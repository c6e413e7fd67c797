"""The driver's own decisions: when the update runs on all threads, the first contact of a
run as a violation, and the wall time it reports."""

from __future__ import annotations

import time

import numba
import pytest
from helpers import small_scenario

from swarmnav.engine import avoidance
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
