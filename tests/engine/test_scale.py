"""Large swarms: grid selection equals all-pairs selection, threads change nothing."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from helpers import grid_selection

import swarmnav as sn
from swarmnav.method import selection_compiled as kernels
from swarmnav.method.parameters import parameter_table


@pytest.mark.parametrize("seed", range(8))
def test_grid_selection_picks_what_all_pairs_picks(seed):
    rng = np.random.default_rng(seed)
    n = 400
    followers = sn.random_followers(n, seed=seed)
    table = parameter_table(followers)
    pos = rng.uniform(-40, 40, size=(n + 1, 3))
    target = np.where(rng.random(n + 1) < 0.3, rng.integers(0, n + 1, n + 1), -1)
    target[0] = -1
    moving = (target >= 0) | (np.arange(n + 1) == 0)
    prev_pos = pos.copy()
    prev_pos[moving] -= rng.normal(scale=1.5, size=(moving.sum(), 3))
    got, t_select = grid_selection(table, prev_pos, pos, target, seed)
    shuffled = grid_selection(table, prev_pos, pos, target, seed, order=rng.permutation)
    np.testing.assert_array_equal(shuffled[0], got)  # the movers' order changes nothing
    np.testing.assert_array_equal(shuffled[1], t_select)
    chosen = 0
    for i in range(1, n + 1):
        if target[i] >= 0:
            assert got[i] == target[i]
            continue
        expected, tau = kernels.select_target(table, prev_pos, pos, i, seed)
        assert got[i] == expected, i
        if expected >= 0:
            chosen += 1
            assert t_select[i] == pytest.approx(tau, abs=1e-12)
    assert chosen > 10, "the configuration should produce crossings"


def test_engine_on_a_grown_swarm_matches_the_reference():
    from swarmnav.engine.reference import simulate_reference

    followers = tuple(sn.random_followers(40, seed=7))
    positions = sn.generate_placement(followers, seed=7)
    leader = sn.from_segments(
        positions[0], sn.leader_speed_bound(followers), [(4.0, [1, 0, 0]), (9.0, [0, -1, 1])]
    )
    scenario = sn.Scenario(followers, positions, leader, dt=0.002, duration=12.0, seed=3)
    compiled, reference = sn.simulate(scenario), simulate_reference(scenario)
    np.testing.assert_array_equal(compiled.targets, reference.targets)
    assert np.count_nonzero(compiled.targets >= 0) > 8
    np.testing.assert_allclose(compiled.positions, reference.positions, rtol=0, atol=1e-9)


def large_scenario(n: int, duration: float) -> sn.Scenario:
    followers = tuple(sn.random_followers(n, seed=5))
    positions = sn.generate_placement(followers, seed=5)
    bound = sn.leader_speed_bound(followers)
    leader = sn.from_segments(
        positions[0], bound, [(3.0, [0, 0, 1]), (6.0, [0, 0, -1]), (20.0, [1, 1, 0])]
    )
    return sn.Scenario(followers, positions, leader, dt=0.005, duration=duration, seed=5)


@pytest.fixture
def restore_threads():
    before = numba.get_num_threads()
    yield
    numba.set_num_threads(before)


def test_results_are_bitwise_identical_whatever_the_number_of_threads(restore_threads):
    scenario = large_scenario(3000, 20.0)
    runs = []
    for threads, parallel in [(1, False), (1, True), (numba.config.NUMBA_NUM_THREADS, True)]:
        numba.set_num_threads(threads)
        runs.append(sn.simulate(scenario, parallel=parallel))
    for other in runs[1:]:
        assert other == runs[0]
    assert np.count_nonzero(runs[0].targets >= 0) > 10


def test_grid_connectivity_check_agrees_with_all_pairs():
    from swarmnav.engine.reference import leader_semi_connected
    from swarmnav.method.connectivity import leader_semi_connected_grid

    rng = np.random.default_rng(11)
    n = 300
    answers = []
    for seed in range(12):
        followers = sn.random_followers(n, seed=seed)
        table = parameter_table(followers)
        visited = np.zeros(n + 1, dtype=np.bool_)
        queue = np.zeros(n + 1, dtype=np.int64)
        spread = rng.uniform(8, 30)
        pos = rng.uniform(-spread, spread, size=(n + 1, 3))
        answer = leader_semi_connected_grid(table, pos, visited, queue)
        assert answer == leader_semi_connected(table[:, 0], pos), seed
        answers.append(answer)
        placed = sn.generate_placement(followers, seed=seed)
        assert leader_semi_connected_grid(table, placed, visited, queue)
    assert True in answers and False in answers, "both outcomes should be exercised"
