"""Monitors made exact: connectivity breaks timed to the step, no false alarm at r = rho, and
translation changes no report; the two counterexamples in the engine and the reference, and
the corrected gains on runs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import changed, table_1_row

import swarmnav as sn
from swarmnav.engine.reference import leader_semi_connected, simulate_reference
from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict

EXAMPLES = Path(__file__).parents[2] / "examples"


def _example(name: str, **edits) -> sn.Scenario:
    data, source = scenario_dict(EXAMPLES / name)
    for path, value in edits.items():
        data = changed(data, tuple(path.split(".")), value)
    return scenario_from_dict(data, source)


def test_unreachable_followers_cut_at_the_exact_step():
    """Follower 2 (rho = 9) at -8 m never moves; the leader at 0.6 m/s leaves its sensing
    range, with the common tolerance, at the first step s with 8 + 0.6 s dt > 9 (1 + 1e-9)."""
    sc = _example("unreachable_followers.toml")
    first = math.floor((9.0 * (1 + 1e-9) - 8.0) / (0.6 * sc.dt)) + 1
    for result in (sn.simulate(sc), simulate_reference(sc, steps=2000)):
        cut = result.violations["connectivity"]
        assert cut is not None
        assert cut.time == pytest.approx(first * sc.dt, abs=1e-12)
        assert cut.time == pytest.approx(1.667)
        assert list(result.targets[2:]) == [-1, -1]


def test_break_time_does_not_depend_on_the_check_interval():
    base = _example("unreachable_followers.toml")
    times = {
        every: sn.simulate(base.with_changes(record_every=every)).violations["connectivity"].time
        for every in (1, 7, 100, 1000)
    }
    assert len(set(times.values())) == 1, times


@pytest.mark.parametrize("dt", [0.001, 0.003, 0.01])
def test_trailing_at_the_sensing_radius_is_no_false_alarm(dt):
    """Table 1's first follower chasing the leader at the bound trails at r -> rho' + V/a =
    rho = 9 m, which Theorem 1 allows: neither distance nor connectivity breaks."""
    follower = sn.Follower(**table_1_row(1))
    leader = sn.from_segments([0.0, 0.0, 0.0], 0.6, [(150.0, [1.0, 0.0, 0.0])])
    sc = sn.Scenario(
        followers=(follower,),
        positions=np.array([[0.0, 0.0, 0.0], [-5.0, 0.0, 0.0]]),
        leader=leader,
        dt=dt,
        duration=150.0,
    )
    result = sn.simulate(sc)
    assert result.max_distance_ratio[1] > 1 - 1e-9
    assert result.held, result.violations
    if dt == 0.01:
        assert simulate_reference(sc).held


def _paper(duration: float, shift: float) -> sn.Scenario:
    sc = sn.load_scenario("paper")
    offset = np.array([shift, -shift, 0.5 * shift])
    leader = sn.from_segments(
        sc.leader.position + offset,
        sc.leader_speed,
        [
            (float(u), v / np.linalg.norm(v))
            for u, v in zip(sc.leader.until, sc.leader.velocity, strict=True)
        ],
    )
    return sc.with_changes(positions=sc.positions + offset, leader=leader, duration=duration)


def test_translated_paper_reports_what_the_original_does():
    original = sn.simulate(_paper(130.0, 0.0))
    moved = sn.simulate(_paper(130.0, 9e8))
    assert original.held and moved.held, moved.violations
    for name in ("max_distance_ratio", "min_distance", "max_speed_ratio", "max_accel_ratio"):
        np.testing.assert_allclose(
            getattr(moved, name), getattr(original, name), rtol=1e-6, equal_nan=True
        )
    np.testing.assert_array_equal(moved.targets, original.targets)
    np.testing.assert_allclose(moved.t_select, original.t_select, atol=1e-6, equal_nan=True)
    assert moved.positions[0, 0, 0] == pytest.approx(9e8)


def test_theorem4_counterexample_breaks_in_the_engine_and_the_reference():
    sc = _example("theorem4_counterexample.toml")
    engine = sn.simulate(sc)
    ref = simulate_reference(sc)
    for result in (engine, ref):
        broke = result.violations["acceleration"]
        assert broke is not None and broke.time == pytest.approx(55.001)
        assert broke.value > 3.7
        assert result.violations["distance"] is None
    assert engine.max_accel_ratio[1] == pytest.approx(ref.max_accel_ratio[1], rel=1e-9)
    # and the closed form bounds what the run saw
    assert engine.max_accel_ratio[1] < sc.theorem4_sup[0]


LEADER_PATHS = {
    "head-on, then a turn": [
        {"until": 30.0, "direction": [1.0, 0.0, 0.0]},
        {"until": 55.0, "direction": [-1.0, 0.0, 0.0]},
        {"until": 60.0, "direction": [0.0, 1.0, 0.0]},
    ],
    "climb, then dive back": [
        {"until": 30.0, "direction": [0.0, 0.0, 1.0]},
        {"until": 60.0, "direction": [0.0, 0.0, -1.0]},
    ],
    "reversals": [
        {"until": 10.0 * (k + 1), "direction": [(-1.0) ** k, 0.3 * k, 0.0]} for k in range(6)
    ],
}


@pytest.mark.parametrize("path", sorted(LEADER_PATHS))
def test_corrected_gains_keep_every_guarantee_on_runs(path):
    sc = _example(
        "theorem4_counterexample.toml",
        **{"method.gains": "corrected", "leader.segments": LEADER_PATHS[path]},
        allow_unsafe=False,
    )
    assert not sc.unsafe
    result = sn.simulate(sc)
    assert result.held, result.violations
    assert result.max_accel_ratio[1] < 1


def test_corrected_engine_and_reference_agree():
    sc = _example("theorem4_counterexample.toml", **{"method.gains": "corrected"})
    engine, ref = sn.simulate(sc), simulate_reference(sc)
    np.testing.assert_allclose(engine.positions, ref.positions, atol=1e-9)
    assert engine.max_accel_ratio[1] == pytest.approx(ref.max_accel_ratio[1], rel=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_break_is_the_first_step_an_all_pairs_search_sees(seed):
    """A leader ten times too fast cuts a random swarm: the engine's break time is the first
    step at which the reference's all-pairs search finds the graph not leader semi-connected
    (frames at every step, so the search sees every step), whatever the frame interval."""
    followers = tuple(sn.random_followers(12, seed=seed))
    positions = sn.generate_placement(followers, seed=seed)
    bound = sn.leader_speed_bound(followers)
    leader = sn.from_segments(positions[0], 10 * bound, [(20.0, [1.0, 0.2, 0.0])])
    sc = sn.Scenario(
        followers=followers,
        positions=positions,
        leader=leader,
        dt=0.01,
        duration=20.0,
        seed=seed,
        record_every=1,
        allow_unsafe=True,
    )
    result = sn.simulate(sc)
    rho = np.array([np.nan] + [f.sensing_radius for f in followers])
    cut = [
        t for t, p in zip(result.times, result.positions, strict=True)
        if not leader_semi_connected(rho, p)
    ]  # fmt: skip
    assert cut, "the fast leader should cut the swarm"
    assert result.violations["connectivity"].time == pytest.approx(cut[0], abs=1e-12)
    sparse = sn.simulate(sc.with_changes(record_every=97))  # the same run, fewer frames
    assert sparse.violations["connectivity"].time == pytest.approx(cut[0], abs=1e-12)
    assert round(cut[0] / sc.dt) % 97 != 0


@pytest.mark.parametrize("gains", ["paper", "corrected"])
def test_worst_leader_path_approaches_the_supremum(gains):
    """The leader drives straight at the counterexample's follower until it is backed into
    r = rho''' (exponentially, at rate a'), then turns to cos(phi) = 1/(x^2 - 1) off e_r: the
    run's |du/dt|/A comes within 2 % of the closed form, 4.763 with the paper's gains and 1
    with the corrected ones, which it never exceeds."""
    follower = sn.Follower(10.0, 6.0, 4.1, 0.1, 1.0, 2.1, 0.0, 0.0)
    x = 40.0
    phi = math.acos(1.0 / (x * x - 1.0))
    turn = [math.cos(phi), math.sin(phi), 0.0]
    probe = sn.Scenario(
        followers=(follower,),
        positions=np.array([[0.0, 0.0, 0.0], [-5.0, 0.0, 0.0]]),
        leader=sn.from_segments([0.0, 0.0, 0.0], 1.0, [(1.0, [-1.0, 0.0, 0.0])]),
        dt=0.001,
        duration=1.0,
        gains=gains,
        allow_unsafe=True,
    )
    speed = probe.leader_speed_bound
    leader = sn.from_segments([0.0, 0.0, 0.0], speed, [(120.0, [-1, 0, 0]), (122.0, turn)])
    sc = probe.with_changes(leader=leader, duration=122.0)
    result = sn.simulate(sc)
    assert result.min_distance[1] == pytest.approx(follower.min_radius, rel=1e-3)
    sup = float(sc.theorem4_sup[0])
    assert 0.98 * sup < result.max_accel_ratio[1] <= sup
    assert (result.violations["acceleration"] is None) == (gains == "corrected")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_corrected_gains_on_random_swarms_with_small_min_radius(seed):
    """Random swarms whose min_radius is 2-10 % of inner_radius (x = 9 to 49): the paper's
    gains break Theorem 4 for some of them, the corrected gains keep every guarantee through
    reversals, a climb and a dive."""
    followers = tuple(sn.random_followers(8, seed=seed, min_radius=(0.02, 0.1)))
    positions = sn.generate_placement(followers, seed=seed)
    directions = [[1, 0, 0], [-1, 0.5, 0], [0, 0, 1], [1, -0.5, 0], [0, 0, -1]]
    base = sn.Scenario(
        followers=followers,
        positions=positions,
        leader=sn.from_segments(positions[0], 1.0, [(1.0, [1, 0, 0])]),
        dt=0.002,
        duration=100.0,
        seed=seed,
        gains="corrected",
    )
    bound = base.leader_speed_bound
    leader = sn.from_segments(
        positions[0], bound, [(20.0 * (k + 1), d) for k, d in enumerate(directions)]
    )
    sc = base.with_changes(leader=leader)
    assert not sc.unsafe
    paper = sc.with_changes(gains="paper")
    assert np.any(paper.theorem4_sup > 1)
    result = sn.simulate(sc)
    assert result.held, result.violations
    assert np.nanmax(result.max_accel_ratio[1:]) < 1
