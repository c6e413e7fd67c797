"""The compiled engine: agreement with the NumPy reference, and the theorems on random swarms."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import swarmnav as sn
from swarmnav.engine.reference import simulate_reference
from swarmnav.engine.storage import frames_between

AXES = [np.array(v, dtype=float) for v in ([1, 0, 0], [0, 1, 0], [0, 0, 1])]


def swarm_scenario(
    n: int,
    seed: int,
    directions: list[np.ndarray],
    segment_time: float,
    speed_factor: float = 1.0,
    dt: float = 0.001,
    planar: bool = False,
    **ranges: tuple[float, float],
) -> sn.Scenario:
    followers = tuple(sn.random_followers(n, seed=seed, **ranges))
    positions = sn.generate_placement(followers, seed=seed, planar=planar)
    speed = speed_factor * sn.leader_speed_bound(followers)
    segments = [(segment_time * (k + 1), d) for k, d in enumerate(directions)]
    leader = sn.from_segments(positions[0], speed, segments)
    return sn.Scenario(
        followers=followers,
        positions=positions,
        leader=leader,
        dt=dt,
        duration=segment_time * (len(directions) + 0.5),
        seed=seed,
        record_every=50,
        allow_unsafe=speed_factor > 1,
    )


def assert_same_run(a: sn.SimulationResult, b: sn.SimulationResult, atol: float) -> None:
    np.testing.assert_array_equal(a.targets, b.targets)
    np.testing.assert_allclose(a.t_select, b.t_select, rtol=0, atol=atol)
    np.testing.assert_allclose(a.times, b.times, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.positions, b.positions, rtol=0, atol=atol)
    np.testing.assert_allclose(a.velocities, b.velocities, rtol=0, atol=atol)
    for name in ("max_distance_ratio", "min_distance", "max_speed_ratio", "max_accel_ratio"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=atol)
    assert a.violations.keys() == b.violations.keys()
    for kind in a.violations:
        va, vb = a.violations[kind], b.violations[kind]
        assert (va is None) == (vb is None), kind
        if va is not None:
            assert va.time == pytest.approx(vb.time) and va.follower == vb.follower


def test_engine_matches_reference_on_paper_first_20_seconds():
    scenario = sn.load_scenario("paper").with_changes(duration=20.0)
    assert_same_run(sn.simulate(scenario), simulate_reference(scenario), atol=1e-9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_engine_matches_reference_on_random_swarms(seed):
    directions = [AXES[0], -AXES[0], AXES[2], -AXES[1] - AXES[2]]
    scenario = swarm_scenario(6, seed, directions, segment_time=3.0)
    assert_same_run(sn.simulate(scenario), simulate_reference(scenario), atol=1e-9)


def test_engine_matches_reference_when_guarantees_break():
    directions = [AXES[0], -AXES[0], AXES[1]]
    scenario = swarm_scenario(5, 4, directions, segment_time=4.0, speed_factor=4.0)
    compiled = sn.simulate(scenario)
    assert not compiled.held, "a leader at 4x the bound should break something"
    assert_same_run(compiled, simulate_reference(scenario), atol=1e-9)


direction = st.one_of(
    st.sampled_from([AXES[2], -AXES[2], AXES[0], -AXES[0]]),
    st.tuples(*[st.floats(-1, 1)] * 3).map(np.array).filter(lambda v: np.linalg.norm(v) > 0.1),
)


@st.composite
def leader_headings(draw):
    """Random headings; each may be an instant reversal of the previous one."""
    headings = [draw(direction)]
    for _ in range(draw(st.integers(1, 4))):
        headings.append(-headings[-1] if draw(st.booleans()) else draw(direction))
    return headings


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(2, 8),
    seed=st.integers(0, 10_000),
    headings=leader_headings(),
    segment_time=st.floats(2.0, 8.0),
    speed_factor=st.floats(0.2, 1.0),
)
def test_theorems_hold_on_random_swarms_and_leader_paths(
    n, seed, headings, segment_time, speed_factor
):
    scenario = swarm_scenario(n, seed, headings, segment_time, speed_factor)
    result = sn.simulate(scenario)
    assert result.held, result.report["guarantees"]
    leader_speed = scenario.leader_speed
    for i, f in enumerate(scenario.followers, start=1):
        if result.targets[i] < 0:
            continue
        g = f.gains
        # Theorem 1, with the leader's actual speed as U_{n+1}; Theorem 2 likewise
        slack = 1e-6
        assert result.min_distance[i] >= f.inner_radius - leader_speed / g.a_inner - slack
        assert result.max_distance_ratio[i] * f.sensing_radius <= (
            f.outer_radius + leader_speed / g.a + slack
        )
        assert result.max_speed_ratio[i] * scenario.leader_speed_bound <= leader_speed + slack
        assert result.max_accel_ratio[i] < 1.0


def test_paper_run_keeps_every_guarantee_with_paper_margins():
    result = sn.simulate(sn.load_scenario("paper"))
    report = result.report
    assert report["connected_always"] and report["first_disconnection_time"] is None
    assert all(entry["held"] for entry in report["guarantees"].values())
    assert report["all_followers_selected"]
    # METHOD.md: speed and distance ratios come within ~1e-5 of 1, acceleration well under 1
    assert 0.9999 < report["guarantees"]["speed"]["max_ratio"] < 1.0
    assert report["guarantees"]["distance"]["max_ratio"] < 1.0
    assert report["guarantees"]["acceleration"]["max_ratio"] < 0.9


def test_planar_swarm_with_k_zero_stays_in_its_plane():
    directions = [AXES[0], AXES[1] - AXES[0], -AXES[0], -AXES[1]]
    scenario = swarm_scenario(6, 11, directions, segment_time=5.0, planar=True, k=(0.0, 0.0))
    assert np.all(scenario.positions[:, 2] == 0.0)
    result = sn.simulate(scenario)
    assert np.count_nonzero(result.targets[1:] >= 0) >= 3
    assert np.max(np.abs(result.positions[:, :, 2])) == 0.0
    assert np.max(np.abs(result.velocities[:, :, 2])) == 0.0
    assert result.held


def test_planar_swarm_with_k_nonzero_leaves_its_plane():
    directions = [AXES[0], AXES[1] - AXES[0], -AXES[0]]
    scenario = swarm_scenario(
        6, 11, directions, segment_time=5.0, planar=True, k=(0.5, 0.9), sigma=(0.5, 1.0)
    )
    result = sn.simulate(scenario)
    assert np.max(np.abs(result.positions[:, :, 2])) > 1e-3


def test_frames_every_record_every_steps_and_at_the_end():
    scenario = sn.load_scenario("paper").with_changes(duration=1.2345, record_every=100)
    result = sn.simulate(scenario)
    assert scenario.steps == 1235
    expected = [s * scenario.dt for s in range(0, 1235, 100)] + [1235 * scenario.dt]
    np.testing.assert_allclose(result.times, expected)
    assert frames_between(0, 1236, 1235, 100) == len(expected)


def test_leader_follows_its_segments():
    scenario = sn.load_scenario("paper").with_changes(duration=60.0, record_every=1000)
    result = sn.simulate(scenario)
    at = {round(t): result.positions[k, 0] for k, t in enumerate(result.times)}
    np.testing.assert_allclose(at[20], [12.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(at[50], [12.0, 0.0, 18.0], atol=1e-9)
    heading = np.array([-1.0, 0.5, 0.0]) / np.linalg.norm([-1.0, 0.5, 0.0])
    np.testing.assert_allclose(at[60], [12.0, 0.0, 18.0] + 6.0 * heading, atol=1e-9)


def test_chunked_run_equals_one_chunk(monkeypatch):
    scenario = sn.load_scenario("paper").with_changes(duration=10.0)
    whole = sn.simulate(scenario)
    monkeypatch.setattr("swarmnav.engine.driver.CHUNK_SECONDS", 1e-6)
    chunked = sn.simulate(scenario)
    np.testing.assert_array_equal(whole.positions, chunked.positions)
    np.testing.assert_array_equal(whole.accel_peak_ratio, chunked.accel_peak_ratio)
    np.testing.assert_array_equal(whole.t_select, chunked.t_select)


def test_one_frame_a_chunk_equals_one_chunk(monkeypatch):
    """The frame budget of a chunk (a million followers hold 3 frames) changes nothing: here
    every chunk holds one frame, ``record_every`` steps."""
    scenario = sn.load_scenario("swarm1k").with_changes(duration=30.0)
    whole = sn.simulate(scenario)
    monkeypatch.setattr("swarmnav.engine.driver.CHUNK_FRAME_BYTES", 1)
    chunked = sn.simulate(scenario)
    assert np.any(whole.targets[1:] >= 0)
    for name in ("positions", "velocities", "accel_peak_ratio", "t_select", "targets"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(chunked, name), name)
    for name in ("components", "min_pair_distance", "algebraic_connectivity"):
        np.testing.assert_array_equal(getattr(whole, name), getattr(chunked, name), name)
    assert whole.violations == chunked.violations


def test_leader_too_fast_breaks_a_guarantee_and_says_when():
    directions = [AXES[0], -AXES[0]]
    scenario = swarm_scenario(4, 5, directions, segment_time=10.0, speed_factor=3.0)
    result = sn.simulate(scenario)
    report = result.report
    assert not report["guarantees_apply"]
    broken = [name for name, g in report["guarantees"].items() if not g["held"]]
    assert broken
    for name in broken:
        first = report["guarantees"][name]["first_violation"]
        assert 0.0 < first["time"] <= scenario.duration


def test_lambda_2_on_its_own_schedule(monkeypatch):
    """Where ``connectivity_period`` is a multiple of ``metrics_period``, ``lambda_2`` is
    evaluated at every such frame only, equal there to the metrics computed from scratch, and
    the report says how often each metric was evaluated."""
    from swarmnav.frames.metrics import frame_metrics
    from swarmnav.results.report import build_report

    every_third = property(lambda s: 3 * s.metrics_period)
    monkeypatch.setattr(sn.Scenario, "connectivity_period", every_third)
    followers = tuple(sn.random_followers(60, seed=4))
    positions = sn.generate_placement(followers, seed=4)
    leader = sn.from_segments(positions[0], sn.leader_speed_bound(followers), [(6.0, [1, 0, 0])])
    scenario = sn.Scenario(followers, positions, leader, dt=0.01, duration=6.0, record_every=10)
    scenario = scenario.with_changes(metrics_every=2)
    result = sn.simulate(scenario)
    frames = np.arange(len(result.times))
    evaluated = np.isfinite(result.min_pair_distance)
    np.testing.assert_array_equal(evaluated, frames % 2 == 0)
    np.testing.assert_array_equal(np.isfinite(result.algebraic_connectivity), frames % 6 == 0)
    rho = scenario.table[:, 0]
    fresh = frame_metrics(result.times, result.positions, rho, result.targets, result.t_select)
    for name in ("components", "tree_depth", "min_pair_distance"):
        np.testing.assert_allclose(getattr(result, name)[evaluated], fresh[name][evaluated])
    lam = frames % 6 == 0
    np.testing.assert_allclose(
        result.algebraic_connectivity[lam], fresh["algebraic_connectivity"][lam], rtol=1e-3
    )
    entry = build_report(result)["metrics"]["evaluated"]
    assert entry["algebraic_connectivity"] == {"frames": int(lam.sum()), "every_frames": 6}
    assert entry["components"] == {"frames": int(evaluated.sum()), "every_frames": 2}
