"""The loop of imperfect robots (engine/robot_loop.py): the ideal loop when nothing is
imperfect, robots flown one by one reproduce it, faults, lag, and thread independence."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from helpers import DELETE, changed, small_scenario

from swarmnav.engine.driver import simulate
from swarmnav.method.controller import FollowerController
from swarmnav.method.guarantees import LIMIT
from swarmnav.method.imperfections import ACTUATION_MODELS, steps_of
from swarmnav.method.sensing_noise import missed, noisy
from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict

ARRAYS = (
    "times",
    "positions",
    "velocities",
    "distances",
    "theta",
    "accel_peak_ratio",
    "targets",
    "t_select",
    "max_distance_ratio",
    "min_distance",
    "max_speed_ratio",
    "max_accel_ratio",
)


def paper_variant(duration: float, dt: float = 0.001, record_every: int = 100, **tables):
    data, _ = scenario_dict("paper")
    data = changed(data, ("simulation", "duration"), duration)
    data = changed(data, ("simulation", "dt"), dt)
    data = changed(data, ("simulation", "record_every"), record_every)
    for name, table in tables.items():
        data = changed(data, (name,), table)
    return scenario_from_dict(data, "paper")


def assert_same(a, b):
    for name in ARRAYS:
        assert np.array_equal(
            np.asarray(getattr(a, name)), np.asarray(getattr(b, name)), equal_nan=True
        ), name
    assert a.violations == b.violations


def test_without_imperfections_the_robot_loop_is_the_ideal_loop_bit_for_bit():
    scenario = paper_variant(130.0)  # selection, four turns and the reversal at 120 s
    assert scenario.imperfections.ideal
    assert_same(simulate(scenario), simulate(scenario, robot_loop=True))


def test_beyond_its_sensing_radius_a_robot_stops_where_the_ideal_engine_still_steers():
    """The ideal engine keeps steering on a target beyond ``rho`` (only a broken run gets
    there); a robot does not sense it and stops. Up to that step both agree bit for bit."""
    data, _ = scenario_dict("paper")
    data = changed(data, ("simulation", "duration"), 60.0)
    data = changed(data, ("simulation", "record_every"), 1)
    data = changed(data, ("leader", "speed"), 0.9)
    data = changed(data, ("allow_unsafe",), True)
    scenario = scenario_from_dict(data, "paper")
    ideal, robots = simulate(scenario), simulate(scenario, robot_loop=True)
    out = np.nanmax(np.nan_to_num(ideal.distance_ratio[:, 1:]), axis=1) > LIMIT
    first = int(np.argmax(out))
    assert 0 < first < len(out) - 1
    before = slice(0, first + 1)  # the step that left rho moved on commands computed inside it
    assert np.array_equal(ideal.positions[before], robots.positions[before])
    assert not np.array_equal(ideal.positions[first + 1], robots.positions[first + 1])
    assert robots.lost_target_time[1:].sum() > 0.0
    assert ideal.lost_target_time[1:].sum() == 0.0


IMPERFECT = {
    "sensing": {"noise": 0.02, "delay": 0.03, "dropout": 0.05},
    "control": {"rate": 50.0, "on_lost_target": "hold", "lost_timeout": 0.5},
    "actuation": {"model": "first_order", "time_constant": 0.1},
    "faults": [{"follower": 4, "time": 25.0, "mode": "stop"}],
}


def test_imperfect_runs_are_bitwise_the_same_on_one_and_two_threads():
    scenario = paper_variant(60.0, **IMPERFECT)
    serial = simulate(scenario, parallel=False)
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        threaded = simulate(scenario, parallel=True)
    finally:
        numba.set_num_threads(threads)
    assert_same(serial, threaded)
    assert np.array_equal(serial.lost_target_time, threaded.lost_target_time)
    assert np.array_equal(serial.max_command_accel_ratio, threaded.max_command_accel_ratio)


def test_the_same_seed_gives_the_same_run_and_another_seed_another():
    scenario = paper_variant(30.0, **IMPERFECT)
    again = simulate(scenario)
    assert_same(simulate(scenario), again)
    other = simulate(scenario.with_changes(seed=1))
    assert not np.array_equal(other.positions, again.positions)


def fly_one_by_one(scenario):
    """The scenario flown with one FollowerController per robot, fed the displacements the
    engine's sensing model gives (delayed, noisy, dropped), ideal actuation, Euler."""
    imp = scenario.imperfections
    dt, seed = scenario.dt, scenario.seed
    tick_steps = imp.tick_steps(dt)
    delay = int(steps_of(imp.delay, dt))
    robots = [
        FollowerController(
            f,
            robot_id=i,
            seed=seed,
            gains=scenario.gains,
            on_lost_target=imp.on_lost_target,
            lost_timeout=imp.lost_timeout,
        )
        for i, f in enumerate(scenario.followers, start=1)
    ]
    history = [scenario.positions - scenario.positions[0]]
    commands = np.zeros_like(history[0])
    frames = [history[0].copy()]
    for s in range(scenario.steps):
        t = s * dt
        now = history[-1]
        if s % tick_steps == 0:
            tick = s // tick_steps
            seen = history[max(0, s - delay)]
            for i, robot in enumerate(robots, start=1):
                sensed = {}
                for j in range(len(now)):
                    if j == i or missed(seed, tick, i, j, imp.dropout):
                        continue
                    d = noisy(seed, tick, i, j, *(seen[j] - seen[i]), imp.noise)
                    if np.dot(d, d) <= (robot.follower.sensing_radius * LIMIT) ** 2:
                        sensed[j] = np.array(d)
                commands[i] = robot.step(t, sensed, position=now[i])
        commands[0] = scenario.leader.velocity_at(t)
        history.append(now + dt * commands)
        frames.append(history[-1].copy())
    return np.array(frames), robots


def test_robots_flown_one_by_one_on_noisy_delayed_displacements_reproduce_the_engine():
    tables = {
        "sensing": {"noise": 0.01, "delay": 0.04, "dropout": 0.03},
        "control": {"rate": 50.0, "on_lost_target": "hold", "lost_timeout": 0.3},
    }
    scenario = paper_variant(30.0, dt=0.01, record_every=1, **tables)
    engine = simulate(scenario)
    flown, robots = fly_one_by_one(scenario)
    assert np.all(engine.targets[1:] >= 0)
    assert [r.target for r in robots] == engine.targets[1:].tolist()
    selected = np.array([r.t_select for r in robots])
    assert np.allclose(selected, engine.t_select[1:], rtol=0, atol=1e-9)
    assert np.abs(flown - (engine.positions - scenario.positions[0])).max() < 1e-9
    assert engine.lost_target_time[1:].sum() > 0  # the dropouts made some robot hold


def test_a_stopped_robot_halts_where_it_is_and_is_still_sensed():
    scenario = paper_variant(60.0, faults=[{"follower": 3, "time": 30.0, "mode": "stop"}])
    result = simulate(scenario)
    after = result.times >= 30.0
    held = result.positions[after, 3]
    assert np.array_equal(held, np.repeat(held[:1], len(held), axis=0))
    assert np.all(np.linalg.norm(result.velocities[after, 3], axis=1) == 0.0)
    moving = np.linalg.norm(np.diff(result.positions[~after, 3], axis=0), axis=1)
    assert moving[-1] > 0.0
    assert np.all(np.isfinite(result.distances[after, 3]))


def test_a_vanished_robot_leaves_the_graph_and_its_followers_lose_their_target():
    base = simulate(paper_variant(60.0))
    parents = base.targets[1:]
    parent = int(np.bincount(parents[parents > 0]).argmax())  # the most followed follower
    faults = [{"follower": parent, "time": 30.0, "mode": "vanish"}]
    result = simulate(paper_variant(100.0, faults=faults))
    after = result.times >= 30.0
    assert np.all(np.isnan(result.distances[after, parent]))
    orphans = np.flatnonzero(result.targets == parent)
    assert len(orphans) > 0
    assert np.allclose(result.lost_target_time[orphans], 70.0, atol=0.01)
    assert np.all(np.isnan(result.distances[after][:, orphans]))
    assert result.violations["connectivity"] is not None
    assert result.violations["connectivity"].time >= 30.0


def test_a_vanished_leaf_does_not_disconnect_the_others():
    base = simulate(paper_variant(60.0))
    leaves = sorted(set(range(1, 11)) - set(base.targets[1:].tolist()))
    faults = [{"follower": leaves[0], "time": 10.0, "mode": "vanish"}]
    result = simulate(paper_variant(60.0, faults=faults))
    assert result.violations["connectivity"] is None
    assert result.held


def test_a_first_order_lag_never_exceeds_the_acceleration_limit_and_lags_the_command():
    tables = {"actuation": {"model": "first_order", "time_constant": 0.5}}
    result = simulate(paper_variant(130.0, **tables))
    assert np.all(result.max_accel_ratio[1:] <= 1.0 + 1e-12)
    # the first-order loop moves v towards u by a share <= 1: |v| never exceeds max |u|
    assert np.all(result.max_speed_ratio[1:] <= result.max_command_speed_ratio[1:] + 1e-12)
    assert result.max_command_accel_ratio[1:].max() > result.max_accel_ratio[1:].max()


@pytest.mark.parametrize("model", ["first_order", "second_order"])
def test_the_velocity_loop_of_each_model_matches_its_hand_solution(model):
    from swarmnav.engine.robot_loop import _actuate, lag_rate

    tau, dt, a_max = 0.2, 0.001, 100.0
    code = ACTUATION_MODELS[model]
    rate = lag_rate(code, tau, dt)
    v, a = np.zeros(3), np.zeros(3)
    steps = 400  # 0.4 s = 2 tau of a unit step command along x
    for _ in range(steps):
        a = np.array(_actuate(code, rate, dt, a_max, 1.0, 0.0, 0.0, *v, *a))
        v = v + dt * a
    t = steps * dt
    if model == "first_order":  # exact at every step
        assert v[0] == pytest.approx(1 - np.exp(-t / tau), abs=1e-12)
    else:  # explicit Euler of 1 - (1 + t / tau) exp(-t / tau)
        assert v[0] == pytest.approx(1 - (1 + t / tau) * np.exp(-t / tau), abs=2e-3)
    assert v[1] == v[2] == 0.0


def test_the_acceleration_limit_cuts_the_velocity_loop():
    from swarmnav.engine.robot_loop import _actuate, lag_rate

    code = ACTUATION_MODELS["first_order"]
    rate = lag_rate(code, 0.01, 0.001)
    a = _actuate(code, rate, 0.001, 2.0, 3.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert np.hypot(a[0], a[1]) == pytest.approx(2.0)
    assert a[0] / a[1] == pytest.approx(0.75)
    assert a[2] == 0.0


@pytest.mark.parametrize(
    "tables",
    [
        {"sensing": {"delay": 0.05}, "control": {"rate": 20.0}},
        {"sensing": {"noise": 0.03, "dropout": 0.02}, "control": {"rate": 50.0}},
        {"sensing": {"noise": 0.01, "delay": 0.03}, "control": {"rate": 25.0}},
    ],
    ids=["delayed", "noisy", "noisy-delayed"],
)
def test_shortcuts_skip_no_crossing(monkeypatch, tables):
    """Pairs skipped until their mover has travelled its budget, or while their noise is
    certainly too small, select exactly what every pair drawn in full at every tick selects
    (each mover here has more resting followers near it than it keeps pairs for)."""
    from swarmnav.engine import robot_loop

    data, _ = scenario_dict("paper")
    data = changed(data, ("simulation", "duration"), 40.0)
    data = changed(data, ("simulation", "dt"), 0.01)
    data = changed(data, ("followers",), {"random": {"n": 300, "seed": 4}})
    data = changed(data, ("leader", "speed"), DELETE)
    for name, table in tables.items():
        data = changed(data, (name,), table)
    scenario = scenario_from_dict(data, "paper")
    budgeted = simulate(scenario, parallel=False)
    monkeypatch.setattr(robot_loop, "advance_serial", robot_loop.advance_exhaustive)
    exhaustive = simulate(scenario, parallel=False)
    assert (budgeted.targets[1:] >= 0).sum() > 30  # a selection wave happened
    assert_same(budgeted, exhaustive)


def test_with_noise_a_resting_follower_can_select_a_resting_neighbour_near_its_sphere():
    """The jitter of a sensed displacement across a sphere looks like a crossing: follower 1
    selects follower 2, at rest 1 mm outside its sphere rho' = 7 m, within a second."""
    data = small_scenario()
    data = changed(data, ("simulation", "duration"), 1.0)
    data = changed(data, ("leader", "speed"), 0.01)  # crosses nobody's sphere within 1 s
    data = changed(data, ("followers", 0, "position"), [0.0, 0.0, 5.5])
    data = changed(data, ("followers", 1, "position"), [0.0, 7.001, 5.5])
    data = changed(data, ("followers", 2, "position"), [-3.92, 0.48, 2.18])
    data = changed(data, ("allow_unsafe",), True)
    quiet = scenario_from_dict(data, "near", check_placement=False)
    assert simulate(quiet, robot_loop=True).targets[1] == -1
    noisy_data = changed(data, ("sensing",), {"noise": 0.01})
    assert simulate(scenario_from_dict(noisy_data, "near", check_placement=False)).targets[1] == 2
