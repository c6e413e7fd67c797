"""Runs with ``[avoidance]``: the paper run keeps every pair apart, a filter that never acts
changes nothing (bit for bit), an obstacle in the way is not entered, and the monitors see
what the frames show."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import changed, small_scenario

from swarmnav.engine.driver import simulate
from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict

pytestmark = pytest.mark.filterwarnings("error")


def _min_pair(positions: np.ndarray) -> float:
    """The least distance between two agents over the frames (m), by brute force."""
    least, mine = math.inf, np.eye(positions.shape[1], dtype=bool)
    for frame in positions:  # one frame's pairs at a time: a few MB, not GB, of distances
        gaps = np.linalg.norm(frame[:, None] - frame[None], axis=2)
        least = min(least, float(gaps[~mine].min()))
    return least


def test_the_paper_run_with_avoidance_keeps_every_pair_apart_and_connected():
    data, source = scenario_dict("paper")
    ideal = simulate(scenario_from_dict(data, source))
    data["avoidance"] = {"distance": 0.3}
    result = simulate(scenario_from_dict(data, source))
    assert _min_pair(ideal.positions) < 0.03  # the paper's law alone: 0.023 m at 120.2 s
    run = result.report["avoidance"]
    assert run["min_pair_distance"] >= 0.3 * (1 - 1e-9)
    assert _min_pair(result.positions) >= 0.3 * (1 - 1e-9)
    assert run["agent_contacts"] == 0
    assert result.violations["collision_free"] is None
    assert result.violations["connectivity"] is None
    assert run["filtered_followers"]  # the filter did act, near the reversal
    assert result.report["guarantees_apply"] is False  # measured, not proven


def _paper(duration: float) -> dict:
    data, _ = scenario_dict("paper")
    data["simulation"]["duration"] = duration
    return data


def test_a_filter_that_never_acts_changes_nothing():
    data = _paper(30.0)
    ideal = simulate(scenario_from_dict(data))
    data["avoidance"] = {"distance": 0.01}
    filtered = simulate(scenario_from_dict(data))
    assert filtered.report["avoidance"]["filtered_followers"] == []
    assert (filtered.targets[1:] >= 0).sum() >= 5  # followers moved
    for name in ("positions", "velocities", "distances"):
        assert np.array_equal(getattr(ideal, name), getattr(filtered, name), equal_nan=True)
    assert filtered.report["avoidance"]["min_pair_distance"] <= _min_pair(filtered.positions)


def test_a_sphere_on_the_path_of_a_follower_is_not_entered_by_it():
    data = _paper(30.0)
    ideal = simulate(scenario_from_dict(data))
    # a ball 0.6 m across where the follower that travelled farthest is at 20 s: on the
    # leader's path too, and the leader (the user's path) is not filtered
    moved = np.linalg.norm(ideal.positions[-1] - ideal.positions[0], axis=1)
    who = int(np.argmax(moved[1:])) + 1
    centre = ideal.positions[np.searchsorted(ideal.times, 20.0), who]
    data["avoidance"] = {"distance": 0.2}
    data["obstacles"] = [{"shape": "sphere", "center": centre.tolist(), "radius": 0.3}]
    data["simulation"]["record_every"] = 1  # every step the monitors see
    assert np.linalg.norm(ideal.positions[:, 1:] - centre, axis=2)[0].min() > 1.0
    assert np.linalg.norm(ideal.positions[:, who] - centre, axis=1).min() == 0.0
    result = simulate(scenario_from_dict(data))
    frames = np.linalg.norm(result.positions - centre, axis=2) - 0.3
    assert frames[:, 1:].min() >= 0.2 * (1 - 1e-9)  # no follower came within D of it
    assert any(f["follower"] == who for f in result.report["avoidance"]["filtered_followers"])
    run = result.report["avoidance"]
    assert run["leader_too_close"] == [1]
    assert run["leader_clearance"][0]["distance"] == pytest.approx(frames[:, 0].min(), abs=1e-3)
    broken = result.report["guarantees"]["collision_free"]
    assert not broken["held"] and broken["first_violation"]["agent"] == "leader"
    assert broken["first_violation"]["other"] == "obstacle 1"
    least = run["min_obstacle_distance"][0]
    assert least["distance"] == pytest.approx(frames.min(), rel=1e-12, abs=1e-12)
    assert least["time"] == result.times[np.unravel_index(frames.argmin(), frames.shape)[0]]
    # a contact begins each time an agent comes within D of it, counted from the frames
    inside = frames < 0.2 * (1 - 1e-9)
    assert run["obstacle_contacts"] == (inside[1:] & ~inside[:-1]).sum() + inside[0].sum() == 1


def test_in_a_sparse_swarm_the_closest_pair_is_the_true_one():
    """No two of these followers come within the monitor's grid cell, where it does not see
    them: the reported least distance is then that of the frames, by brute force (it once
    came from agents that merely shared a hash bucket)."""
    data, source = scenario_dict("paper")
    data["simulation"].update(duration=1.0, dt=0.01)
    data["followers"] = {"random": {"n": 150, "seed": 2}}
    data["leader"].pop("speed", None)
    data["avoidance"] = {"distance": 0.3}
    result = simulate(scenario_from_dict(data, source))
    truth = _min_pair(result.positions)
    assert truth > 1.0  # sparse: farther apart than any cell of the monitor's grid
    assert result.report["avoidance"]["min_pair_distance"] == pytest.approx(truth, rel=1e-12)


def _dense_swarm(tables: dict) -> dict:
    data, _ = scenario_dict("paper")
    data["simulation"].update(duration=30.0, dt=0.01, record_every=1)
    data["followers"] = {"random": {"n": 300, "seed": 4}}
    data["leader"].pop("speed", None)
    data["avoidance"] = {"distance": 2.5, "horizon": 2.0}  # the filter acts in this sparse swarm
    return {**data, **tables}


@pytest.mark.parametrize(
    "tables",
    [
        {"obstacles": "near a mover"},
        {"sensing": {"noise": 0.02, "delay": 0.03}, "control": {"rate": 50.0}},
        {
            "faults": [
                {"follower": k, "time": 8.0 + k / 10, "mode": m}
                for k, m in zip(range(1, 301, 15), ["stop", "vanish"] * 10, strict=True)
            ]
        },
    ],
    ids=["obstacle", "noisy-delayed", "faults"],
)
def test_monitoring_the_agents_near_movers_sees_what_monitoring_every_agent_sees(
    monkeypatch, tables
):
    """The separation monitors look only at what the movers changed, on a grid kept while
    the agents move less than its slack; the exhaustive loop rebuilds the grid and monitors
    every agent at every step. Both report the same, bit for bit, serial and threaded."""
    from swarmnav.engine import robot_loop

    if tables.get("obstacles") == "near a mover":  # a ball where a follower is at 15 s
        ideal = simulate(scenario_from_dict(_dense_swarm({}), "paper"), parallel=False)
        moved = np.linalg.norm(ideal.positions[-1] - ideal.positions[0], axis=1)
        who = int(np.argmax(moved[1:])) + 1
        centre = ideal.positions[np.searchsorted(ideal.times, 15.0), who]
        tables = {"obstacles": [{"shape": "sphere", "center": centre.tolist(), "radius": 0.2}]}
    scenario = scenario_from_dict(_dense_swarm(tables), "paper", check_placement=False)
    fast = simulate(scenario, parallel=False)
    threaded = simulate(scenario, parallel=True)
    monkeypatch.setattr(robot_loop, "advance_serial", robot_loop.advance_exhaustive)
    exhaustive = simulate(scenario, parallel=False)
    assert (fast.targets[1:] >= 0).sum() > 30  # a selection wave happened
    assert fast.report["avoidance"]["filtered_followers"]  # and the filter acted
    for other in (threaded, exhaustive):
        for name in ("positions", "velocities", "targets", "t_select"):
            assert np.array_equal(getattr(fast, name), getattr(other, name), equal_nan=True)
        assert fast.report["avoidance"] == other.report["avoidance"]
        assert fast.violations == other.violations
    assert fast.report["avoidance"]["min_pair_distance"] == _min_pair(fast.positions)


def test_a_resting_follower_the_leader_runs_into_is_in_contact_too(monkeypatch):
    """The leader (not filtered) drives within D of a follower at rest, which does not move:
    both are in contact, once each (two contacts), whether the monitors look at the agents
    at what the movers changed or at every agent."""
    from swarmnav.engine import robot_loop

    data = changed(small_scenario(), ("followers", 2, "position"), [2.2, 0.0, 0.0])
    data = changed(data, ("avoidance",), {"distance": 2.0, "horizon": 0.5})
    data = changed(data, ("allow_unsafe",), True)
    scenario = scenario_from_dict(data, "resting", check_placement=False)
    fast = simulate(scenario, parallel=False)
    monkeypatch.setattr(robot_loop, "advance_serial", robot_loop.advance_exhaustive)
    exhaustive = simulate(scenario, parallel=False)
    run = fast.report["avoidance"]
    assert fast.targets[3] == -1  # follower 3 stays at rest
    assert run["agent_contacts"] == 2
    assert run == exhaustive.report["avoidance"]
    gap = np.linalg.norm(fast.positions[:, 0] - fast.positions[:, 3], axis=1)
    assert run["min_pair_distance"] == pytest.approx(gap.min(), abs=0.01)
