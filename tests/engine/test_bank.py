"""The follower bank agrees with the engine and with the per-robot controller, and refuses bad
input with a ValueError that names it."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import sensed_by, table_1_row

import swarmnav as sn
from swarmnav.engine.bank import bank_tick_exhaustive
from swarmnav.method.controller import FollowerController
from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict

NOISY = {"noise": 0.02, "delay": 0.04, "dropout": 0.05}
"""Sensing of the noisy run: the delay is two ticks at 50 Hz."""


def paper_at_50_hz(
    sensing: dict | None = None, duration: float = 200.0, avoidance: dict | None = None
) -> sn.Scenario:
    """The paper scenario with commands at 50 Hz (dt = 0.01 s: two steps a tick)."""
    data, source = scenario_dict("paper")
    data["simulation"].update(dt=0.01, duration=duration, record_every=2)
    data["control"] = {"rate": 50}
    if sensing:
        data["sensing"] = sensing
    if avoidance:
        data["avoidance"] = avoidance
    return scenario_from_dict(data, source)


def fly_bank(scenario: sn.Scenario, bank: sn.FollowerBank) -> np.ndarray:
    """Explicit Euler on the bank's commands, held between ticks, as the engine integrates;
    returns the positions of the recorded frames (relative to the leader's start)."""
    tick_steps = scenario.imperfections.tick_steps(scenario.dt)
    pos = scenario.positions - scenario.positions[0]
    command = np.zeros((scenario.n, 3))
    recorded = []
    for s in range(scenario.steps + 1):
        if s % tick_steps == 0:
            command = bank.step(pos)
        if s % scenario.record_every == 0:
            recorded.append(pos.copy())
        step = np.vstack([scenario.leader.velocity_at(s * scenario.dt), command])
        pos = pos + scenario.dt * step
    return np.array(recorded)


@pytest.mark.parametrize("sensing", [None, NOISY], ids=["ideal", "noisy-delayed-dropout"])
def test_bank_agrees_with_the_engine_on_the_paper_scenario(sensing):
    scenario = paper_at_50_hz(sensing)
    engine = sn.simulate(scenario)
    bank = sn.FollowerBank.from_scenario(scenario)
    positions = fly_bank(scenario, bank)
    np.testing.assert_array_equal(bank.target, engine.targets)
    assert (bank.target[1:] >= 0).all()  # every follower selected: the comparison has teeth
    np.testing.assert_allclose(bank.t_select, engine.t_select, rtol=0, atol=1e-9)
    np.testing.assert_allclose(positions, engine.positions - scenario.positions[0], atol=1e-9)
    np.testing.assert_allclose(
        bank.max_command_speed_ratio, engine.max_command_speed_ratio, rtol=0, atol=1e-9
    )
    np.testing.assert_allclose(bank.lost_time, engine.lost_target_time, rtol=0, atol=1e-9)
    if sensing:
        assert engine.lost_target_time.max() > 0  # dropout made followers lose their target


def test_bank_with_avoidance_filters_as_the_engine_on_the_paper_scenario():
    scenario = paper_at_50_hz(avoidance={"distance": 0.3})
    engine = sn.simulate(scenario)
    bank = sn.FollowerBank.from_scenario(scenario)
    positions = fly_bank(scenario, bank)
    np.testing.assert_array_equal(bank.target, engine.targets)
    np.testing.assert_allclose(bank.t_select, engine.t_select, rtol=0, atol=1e-9)
    np.testing.assert_allclose(positions, engine.positions - scenario.positions[0], atol=1e-9)
    active = engine.avoidance_followers[1:, 0] > 0  # seconds each filter acted
    assert active.any()  # the filter acted: the comparison has teeth
    plain = scenario.with_changes(avoidance=None)
    unfiltered = fly_bank(plain, sn.FollowerBank.from_scenario(plain))
    assert np.abs(unfiltered - positions).max() > 1e-3
    gaps = np.linalg.norm(positions[:, :, None] - positions[:, None, :], axis=-1)
    gaps[:, np.arange(scenario.n + 1), np.arange(scenario.n + 1)] = np.inf
    assert gaps.min() >= 0.3 * (1 - 1e-6)


def test_bank_keeps_its_followers_out_of_an_obstacle_of_the_scenario_as_the_engine():
    ideal = sn.simulate(paper_at_50_hz(duration=30.0))
    moved = np.linalg.norm(ideal.positions[-1] - ideal.positions[0], axis=1)
    who = int(np.argmax(moved[1:])) + 1  # a ball where this follower is at 20 s
    centre = ideal.positions[np.searchsorted(ideal.times, 20.0), who]
    data, source = scenario_dict("paper")
    data["simulation"].update(dt=0.01, duration=30.0, record_every=2)
    data["control"] = {"rate": 50}
    data["avoidance"] = {"distance": 0.2}
    data["obstacles"] = [{"shape": "sphere", "center": centre.tolist(), "radius": 0.3}]
    scenario = scenario_from_dict(data, source)
    engine = sn.simulate(scenario)
    positions = fly_bank(scenario, sn.FollowerBank.from_scenario(scenario))
    np.testing.assert_allclose(positions, engine.positions - scenario.positions[0], atol=1e-9)
    clearance = np.linalg.norm(positions + scenario.positions[0] - centre, axis=2) - 0.3
    assert clearance[:, 1:].min() >= 0.2 * (1 - 1e-9)
    assert np.linalg.norm(ideal.positions[:, who] - centre, axis=1).min() == 0.0


@pytest.mark.parametrize(
    ("sensing", "lost"), [(None, "stop"), (NOISY, "hold")], ids=["ideal", "noisy-hold"]
)
def test_bank_agrees_robot_by_robot_with_the_follower_controller(sensing, lost):
    data_lost = {"on_lost_target": lost, "lost_timeout": 0.1}
    scenario = paper_at_50_hz(sensing, duration=60.0)
    bank = sn.FollowerBank(scenario.followers, 50.0, seed=3, **(sensing or {}), **data_lost)
    robots = [
        FollowerController(f, robot_id=i, seed=3, **data_lost)
        for i, f in enumerate(scenario.followers, start=1)
    ]
    pos = scenario.positions - scenario.positions[0]
    hist = []
    for tick in range(int(60.0 * 50)):
        t = tick / 50.0
        hist.append(pos.copy())
        commands = bank.step(pos)
        for i, robot in enumerate(robots, start=1):
            sensed = sensed_by(i, hist, tick, bank._sensing, robot.follower.sensing_radius)
            own = robot.step(t, sensed, position=pos[i])
            np.testing.assert_allclose(commands[i - 1], own, rtol=0, atol=1e-9)
        leader = scenario.leader.velocity_at(t)  # constant over a tick on this path
        pos = pos + 0.02 * np.vstack([leader, commands])
    assert [r.target for r in robots] == list(bank.target[1:])
    assert sum(r.target is not None for r in robots) >= 7
    np.testing.assert_allclose(
        [np.nan if r.t_select is None else r.t_select for r in robots],
        bank.t_select[1:],
        rtol=0,
        atol=1e-9,
    )
    if sensing:
        assert bank.lost_time.max() > 0


def test_a_resting_follower_selects_a_resting_robot_that_the_caller_moves():
    # the caller's robots move between ticks as they like: a follower at rest is carried
    # through another's sphere rho' = 7 m, which selects it (the engine's resting robots do
    # not move, so the loop would not test that pair)
    one, two = sn.Follower(**table_1_row(1)), sn.Follower(**table_1_row(2))
    bank = sn.FollowerBank([one, two], 10.0, seed=0)
    far = np.array([[100.0, 0.0, 0.0], [0.0, 0.0, 0.0], [7.5, 0.0, 0.0]])
    bank.step(far)
    near = far.copy()
    near[2, 0] = 6.5
    bank.step(near)
    assert list(bank.target) == [-1, 2, -1]  # follower 2's rho' = 4 m: no crossing for it
    assert bank.t_select[1] == pytest.approx(0.1 * 0.5)


@pytest.mark.parametrize("sensing", [{}, NOISY], ids=["ideal", "noisy"])
def test_travel_budgets_skip_no_crossing_when_the_caller_jostles_every_robot(sensing):
    # every agent, resting followers included, is pushed 0-5 cm at random each tick on top of
    # its command: the bank with travel budgets selects what the bank testing every agent at
    # every tick selects, at the same instants
    scenario = paper_at_50_hz()
    banks = [sn.FollowerBank(scenario.followers, 50.0, seed=2, **sensing) for _ in range(2)]
    banks[1]._advance = bank_tick_exhaustive
    rng = np.random.default_rng(4)
    pos = [scenario.positions - scenario.positions[0]] * 2
    for tick in range(3000):
        push = rng.uniform(-0.05, 0.05, pos[0].shape)
        leader = scenario.leader.velocity_at(tick / 50.0)
        for b, bank in enumerate(banks):
            pos[b] = pos[b] + push + 0.02 * np.vstack([leader, bank.step(pos[b])])
    np.testing.assert_array_equal(banks[0].target, banks[1].target)
    np.testing.assert_array_equal(banks[0].t_select, banks[1].t_select)
    assert (banks[0].target[1:] >= 0).sum() >= 8


def test_bank_commands_move_the_follower_towards_its_band():
    one = sn.Follower(**table_1_row(1))  # rho' = 7, rho'' = 4
    bank = sn.FollowerBank([one], 50.0)
    bank.step([[8.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    command = bank.step([[6.9, 0.0, 0.0], [0.0, 0.0, 0.0]])  # the leader crossed rho'
    assert bank.target[1] == 0
    expected = sn.control_law(one, np.array([6.9, 0.0, 0.0]), 0.0)[0]
    np.testing.assert_allclose(command[0], expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rate": 0.0}, "rate must be a finite number of Hz > 0"),
        ({"rate": float("nan")}, "rate must be"),
        ({"gains": "fast"}, "gains must be one of"),
        ({"noise": -0.1}, "noise of follower 1 must be finite and >= 0"),
        ({"noise": [0.1]}, r"noise must be a number or one per follower \(2\)"),
        ({"delay": [0.0, np.inf]}, "delay of follower 2 must be finite"),
        ({"dropout": 1.0}, r"dropout must be in \[0, 1\)"),
        ({"on_lost_target": "drift"}, "on_lost_target must be 'stop' or 'hold'"),
        ({"lost_timeout": -1.0}, "lost_timeout must be finite and >= 0"),
        ({"seed": -1}, "seed must be an integer"),
        ({"followers": []}, "followers must be a non-empty sequence of Follower"),
    ],
)
def test_bad_bank_parameters_raise_value_errors(kwargs, message):
    arguments = {
        "followers": [sn.Follower(**table_1_row(1)), sn.Follower(**table_1_row(2))],
        "rate": 50.0,
        **kwargs,
    }
    with pytest.raises(ValueError, match=message):
        sn.FollowerBank(arguments.pop("followers"), arguments.pop("rate"), **arguments)


@pytest.mark.parametrize(
    ("positions", "message"),
    [
        (np.zeros((2, 3)), r"positions must have shape \(3, 3\).*got \(2, 3\)"),
        (np.zeros((3, 2)), r"positions must have shape \(3, 3\)"),
        ([[0, 0, 0], [1, 2, np.nan], [0, 0, 1]], "positions of agent 1 must be finite"),
    ],
)
def test_bad_positions_raise_value_errors(positions, message):
    bank = sn.FollowerBank([sn.Follower(**table_1_row(1)), sn.Follower(**table_1_row(2))], 50.0)
    with pytest.raises(ValueError, match=message):
        bank.step(positions)
    assert bank.tick == 0  # nothing was stepped
