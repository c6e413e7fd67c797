"""The per-robot controller, stepped one robot at a time, reproduces the compiled engine."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import changed, sensed_by

import swarmnav as sn
from swarmnav.method.avoidance import Avoidance, Obstacle
from swarmnav.method.controller import FollowerController
from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def fly_controllers(scenario: sn.Scenario, steps: int) -> dict[str, np.ndarray]:
    """Explicit Euler over a swarm of independent controllers, each fed only what it senses."""
    robots = [
        FollowerController(f, robot_id=i, seed=scenario.seed, gains=scenario.gains)
        for i, f in enumerate(scenario.followers, start=1)
    ]
    pos = scenario.positions.copy()
    recorded = []
    for s in range(steps + 1):
        t = s * scenario.dt
        u = np.zeros_like(pos)
        u[0] = scenario.leader.velocity_at(t)
        for i, robot in enumerate(robots, start=1):
            offsets = pos - pos[i]
            within = np.linalg.norm(offsets, axis=1) <= robot.follower.sensing_radius
            sensed = {j: offsets[j] for j in np.flatnonzero(within) if j != i}
            u[i] = robot.step(t, sensed)
        if s % scenario.record_every == 0:
            recorded.append(pos.copy())
        pos = pos + scenario.dt * u
    targets = [-1 if r.target is None else r.target for r in robots]
    t_select = [np.nan if r.t_select is None else r.t_select for r in robots]
    return {
        "positions": np.array(recorded),
        "targets": np.array(targets),
        "t_select": np.array(t_select),
    }


def test_controllers_match_engine_with_the_corrected_gains():
    # the Theorem 4 counterexample, flown with the corrected gains: robot and engine agree
    data, source = scenario_dict(EXAMPLES / "theorem4_counterexample.toml")
    data = changed(data, ("method",), {"gains": "corrected"})
    scenario = scenario_from_dict(data, source)
    assert scenario.gains == "corrected"
    engine = sn.simulate(scenario)
    robots = fly_controllers(scenario, scenario.steps)
    np.testing.assert_allclose(robots["positions"], engine.positions, rtol=0, atol=1e-9)
    assert engine.max_accel_ratio[1] <= 1.0


@pytest.mark.slow
def test_controllers_match_engine_on_paper_first_60_seconds():
    scenario = sn.load_scenario("paper").with_changes(duration=60.0)
    engine = sn.simulate(scenario)
    robots = fly_controllers(scenario, scenario.steps)
    assert robots["positions"].shape == engine.positions.shape
    np.testing.assert_allclose(robots["positions"], engine.positions, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(robots["targets"], engine.targets[1:])
    np.testing.assert_allclose(robots["t_select"], engine.t_select[1:], rtol=0, atol=1e-9)
    assert np.all(robots["targets"] >= 0), "every follower selects a target in 60 s"


def test_resting_robot_commands_zero_until_something_crosses():
    follower = sn.Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, 0.7, 1.0)
    robot = FollowerController(follower, robot_id=1)
    assert np.array_equal(robot.step(0.0, {0: [5.0, 0.0, 0.0]}), np.zeros(3))
    assert np.array_equal(robot.step(0.1, {0: [6.0, 0.0, 0.0]}), np.zeros(3))
    assert robot.target is None
    command = robot.step(0.2, {0: [7.5, 0.0, 0.0]})
    assert robot.target == 0
    # crossing of rho' = 7 at 6 -> 7.5 m: a fraction 2/3 of the tick after t = 0.1 s
    assert robot.t_select == pytest.approx(0.1 + 0.1 * 2.0 / 3.0, abs=1e-12)
    gains = follower.gains
    u_r = gains.a * (7.5 - 7.0)
    assert command[0] == pytest.approx(u_r, rel=1e-12)
    assert robot.u_prime == pytest.approx(u_r, rel=1e-12)


def test_target_out_of_sight_gives_zero_command_and_keeps_target():
    follower = sn.Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, 0.7, 1.0)
    robot = FollowerController(follower, robot_id=1)
    robot.step(0.0, {"alpha": [6.5, 0.0, 0.0]})
    robot.step(0.1, {"alpha": [7.2, 0.0, 0.0]})
    assert robot.target == "alpha"
    assert np.array_equal(robot.step(0.2, {}), np.zeros(3))
    assert robot.target_lost and robot.target == "alpha"


def test_body_frame_up_rotates_the_command():
    follower = sn.Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, 0.7, 1.0)
    world = FollowerController(follower, robot_id=3)
    tilted = FollowerController(follower, robot_id=3)
    angle = 0.4
    rotation = np.array(
        [[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]]
    )
    for t, d in [(0.0, [3.0, 4.5, 1.0]), (0.1, [3.0, 5.5, 1.5]), (0.2, [3.0, 6.5, 2.0])]:
        a = world.step(t, {7: np.array(d)})
        b = tilted.step(t, {7: rotation @ np.array(d)}, up=rotation @ [0.0, 0.0, 1.0])
    assert world.target == tilted.target == 7
    assert np.linalg.norm(a) > 0
    np.testing.assert_allclose(b, rotation @ a, atol=1e-12)


OBSTACLE = {"shape": "sphere", "radius": 0.3, "center": [-7.0057, 10.0557, 18.2627]}
"""Where follower 8 is at 170 s of the paper's run with ``[avoidance] distance = 0.3`` at
50 Hz (pairs of followers come within the filter's reach from 91 s)."""


def paper_avoiding(sensing: dict | None) -> sn.Scenario:
    """The paper scenario at 50 Hz (dt = 0.01 s, a frame a tick) with ``[avoidance] distance
    = 0.3`` and :data:`OBSTACLE`."""
    data, source = scenario_dict("paper")
    data["simulation"].update(dt=0.01, record_every=2)
    data["control"] = {"rate": 50}
    data["avoidance"] = {"distance": 0.3}
    data["obstacles"] = [OBSTACLE]
    if sensing:
        data["sensing"] = sensing
    return scenario_from_dict(data, source)


def fly_filtered_controllers(scenario: sn.Scenario, sensing: tuple) -> tuple[np.ndarray, ...]:
    """A controller with the scenario's safety filter per follower, each stepped at 50 Hz on
    what it senses in the engine's model (:func:`helpers.sensed_by`), its own position, and
    the ids of the followers that had a target at the tick's start; explicit Euler on the
    commands held over the tick. Returns the positions at every tick and the seconds each
    filter acted."""
    robots = [
        FollowerController(f, robot_id=i, seed=scenario.seed, avoidance=scenario.avoidance,
                           speed_bound=scenario.leader_speed_bound)
        for i, f in enumerate(scenario.followers, start=1)
    ]  # fmt: skip
    period, ticks = 0.02, round(scenario.duration * 50)
    pos, hist, active = scenario.positions.copy(), [], np.zeros(scenario.n + 1)
    for tick in range(ticks + 1):  # the engine runs a tick at its last step too
        t = tick * period
        hist.append(pos.copy())
        following = {i for i, robot in enumerate(robots, start=1) if robot.target is not None}
        u = np.zeros_like(pos)
        u[0] = scenario.leader.velocity_at(t)
        for i, robot in enumerate(robots, start=1):
            sensed = sensed_by(i, hist, tick, sensing, robot.follower.sensing_radius)
            u[i] = robot.step(t, sensed, position=pos[i], following=following)
            active[i] += period * robot.filter_active
        if tick < ticks:
            pos = pos + period * u
    return np.array(hist), active


@pytest.mark.parametrize(
    "sensing",
    [pytest.param(None, marks=pytest.mark.slow), {"noise": 0.02, "delay": 0.04}],
    ids=["ideal", "noisy-delayed"],
)
def test_filtered_controllers_match_the_engine_with_avoidance_and_an_obstacle(sensing):
    scenario = paper_avoiding(sensing)
    engine = sn.simulate(scenario)
    n = scenario.n
    noise = (sensing or {}).get("noise", 0.0)
    delay_ticks = round((sensing or {}).get("delay", 0.0) * 50)
    model = (np.r_[0.0, [noise] * n], np.r_[0, [delay_ticks] * n], 0.0, scenario.seed)
    positions, active = fly_filtered_controllers(scenario, model)
    np.testing.assert_allclose(positions, engine.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(active, engine.avoidance_followers[:, 0], rtol=0, atol=1e-9)
    # teeth: the filters acted, pairs came within their reach (D + 2 U horizon = 0.6 m) and
    # so did the obstacle, which the swarm without the filter flies into
    assert (active > 0).sum() >= 4
    report = engine.report["avoidance"]
    assert report["min_pair_distance"] < 0.6
    assert report["min_obstacle_distance"][0]["distance"] < 0.6
    plain = sn.simulate(scenario.with_changes(avoidance=None))
    centre = np.array(OBSTACLE["center"])
    assert (np.linalg.norm(plain.positions - centre, axis=2) - 0.3).min() < 0.3


ROBOT = sn.Follower(9.0, 7.0, 4.0, 2.0, 0.6, 2.0, 0.7, 1.0)
"""Gains a = 0.3: once the leader is 7.5 m away, beyond rho' = 7 m, the law commands
0.15 m/s towards it."""


def filtered_command(neighbour: tuple[float, float], **step) -> np.ndarray:
    """The command of :data:`ROBOT`, D = 0.3 m and horizon 0.25 s (gamma = 4/s), when the
    leader crosses rho' = 7 m along +x between ticks 0 and 0.1 s and agent 3 comes from
    ``neighbour[0]`` to ``neighbour[1]`` m along +x (ahead of it)."""
    robot = FollowerController(
        ROBOT, robot_id=1, avoidance=Avoidance(0.3), speed_bound=0.6, leader="L"
    )
    before, now = neighbour
    robot.step(0.0, {"L": [6.0, 0.0, 0.0], 3: [before, 0.0, 0.0]}, **step)
    command = robot.step(0.1, {"L": [7.5, 0.0, 0.0], 3: [now, 0.0, 0.0]}, **step)
    assert robot.target == "L"
    return command


def test_the_filter_shares_the_avoidance_by_what_the_neighbour_is():
    law = FollowerController(ROBOT, robot_id=1)
    law.step(0.0, {"L": [6.0, 0.0, 0.0]})
    paper = law.step(0.1, {"L": [7.5, 0.0, 0.0]})
    assert paper[0] == pytest.approx(0.15, rel=1e-12)
    # agent 3 ahead at 0.31 m (gap h = 0.01 m), closing in at 0.1 m/s; the robot was still:
    # a . u >= b with a = -x, so the command's x is at most -b, the rest of it unchanged
    expected = {
        "at rest": ({"following": set()}, 4 * 0.01),  # b = -gamma h
        "moving follower": ({"following": {3}}, (4 * 0.01 - 0.1) / 2),  # half
        "not cooperating": ({}, 4 * 0.01 - 0.1),  # all of it, with its velocity
    }
    for step, most in expected.values():
        command = filtered_command((0.32, 0.31), **step)
        assert command[0] == pytest.approx(most, abs=1e-9)
        np.testing.assert_allclose(command[1:], paper[1:], rtol=0, atol=1e-9)
    # beyond the reach D + 2 U horizon = 0.6 m nothing binds: the paper's command, bit for bit
    assert np.array_equal(filtered_command((0.7, 0.7), following=set()), paper)


def test_obstacles_are_avoided_from_the_robots_own_position():
    # a wall whose face is 0.31 m ahead of the robot (x = 10.31): x at most gamma h = 0.04 m/s
    wall = Obstacle("plane", {"point": (10.31, 0.0, 0.0), "normal": (-1.0, 0.0, 0.0)})
    robot = FollowerController(ROBOT, avoidance=Avoidance(0.3, obstacles=(wall,)), speed_bound=0.6)
    robot.step(0.0, {0: [6.0, 0.0, 0.0]}, position=[10.0, 0.0, 0.0])
    command = robot.step(0.1, {0: [7.5, 0.0, 0.0]}, position=[10.0, 0.0, 0.0])
    assert robot.filter_active
    assert command[0] == pytest.approx(0.04, abs=1e-9)
    with pytest.raises(ValueError, match=r"position .* is needed to avoid obstacles"):
        robot.step(0.2, {0: [7.5, 0.0, 0.0]})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"avoidance": Avoidance(0.3)}, "speed_bound must be a finite number of m/s"),
        ({"avoidance": Avoidance(0.3), "speed_bound": 0.0}, "speed_bound must be > 0"),
        ({"avoidance": {"distance": 0.3}}, "avoidance must be an Avoidance or None"),
    ],
)
def test_bad_filter_settings_raise_value_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FollowerController(ROBOT, **kwargs)
