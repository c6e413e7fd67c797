"""The per-robot controller, stepped one robot at a time, reproduces the compiled engine."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import changed

import swarmnav as sn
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
