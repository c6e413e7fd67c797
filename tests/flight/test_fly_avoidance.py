"""``swarmnav fly`` of a scenario with ``[avoidance]``: the flight filters its commands and
reports the separation monitors of ``run``, measured on the drones' true positions at every
control tick, with exit status 1 when ``collision_free`` breaks."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest
from helpers import SMALL_POSITIONS, run_cli, small_scenario

import swarmnav as sn
from swarmnav.util.toml import dumps

needs_crazyflow = pytest.mark.skipif(
    importlib.util.find_spec("crazyflow") is None,
    reason="the extra swarmnav[flight] is not installed (make test installs it)",
)
D = 0.2
"""m: ``[avoidance] distance``."""


def avoiding_scenario() -> dict:
    """Followers 1-3 of Table 1, 3 s, the leader at 0.5 m/s along -x through a ball of
    0.1 m at x = -1 m (the leader is not filtered: a contact from 1.42 s), and a ball of
    0.2 m 0.26 m behind follower 3, which selects the leader at 1.2 s inside its rho''
    and backs away into it (its filter holds it off). Commands at 50 Hz, a frame a tick."""
    data = small_scenario()
    data["simulation"].update(duration=3.0, record_every=2)
    data["leader"]["segments"] = [{"until": 3.0, "direction": [-1.0, 0.0, 0.0]}]
    data["control"] = {"rate": 50}
    data["avoidance"] = {"distance": D}
    behind = np.array(SMALL_POSITIONS[2]) - [-0.6, 0.0, 0.0]
    centre = SMALL_POSITIONS[2] + behind / np.linalg.norm(behind) * (0.26 + 0.2)
    data["obstacles"] = [
        {"shape": "sphere", "center": [-1.0, 0.0, 0.0], "radius": 0.1},
        {"shape": "sphere", "center": np.round(centre, 3).tolist(), "radius": 0.2},
    ]
    return data


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    if importlib.util.find_spec("crazyflow") is None:
        pytest.skip("the extra swarmnav[flight] is not installed")
    folder = tmp_path_factory.mktemp("avoid")
    path = folder / "avoid.toml"
    data = avoiding_scenario()
    path.write_text(dumps(data))
    done = run_cli("fly", path, "--out", folder / "flight", "--quiet")
    ran = run_cli("run", path, "--out", folder / "run", "--quiet")
    assert ran.returncode == 1, ran.stderr  # the leader's contact
    flight, run = (
        json.loads((folder / name / "report.json").read_text()) for name in ("flight", "run")
    )
    return done, folder / "flight", data, flight, run


@needs_crazyflow
def test_a_flight_with_avoidance_reports_what_run_reports(flown):
    done, _, _, report, run_report = flown
    assert done.returncode == 1, done.stderr  # collision_free broke
    assert set(report["avoidance"]) == set(run_report["avoidance"])
    flight_guarantee = report["guarantees"]["collision_free"]
    assert set(flight_guarantee) == set(run_report["guarantees"]["collision_free"])
    assert not flight_guarantee["held"]
    first = flight_guarantee["first_violation"]
    assert first["agent"] == "leader" and first["other"] == "obstacle 1"
    filtered = {f["follower"]: f for f in report["avoidance"]["filtered_followers"]}
    assert list(filtered) == [3]  # the bank's filter acted on follower 3, as in the run
    assert filtered[3]["active_time"] > 0.1 and 1.2 <= filtered[3]["first_time"] < 3.0
    assert [f["follower"] for f in run_report["avoidance"]["filtered_followers"]] == [3]


def _signed(points: np.ndarray, obstacle: dict) -> np.ndarray:
    """Signed distance (m) of ``points`` from a ball ``obstacle``."""
    return np.linalg.norm(points - np.array(obstacle["center"]), axis=-1) - obstacle["radius"]


@needs_crazyflow
def test_the_flights_separation_monitors_agree_with_its_frames(flown):
    # a frame a tick, every agent: the monitors, which run at every tick, see what a brute
    # force over the written frames sees
    _, out, data, report, _ = flown
    result = sn.load_run(out)
    times, pos = result.times, result.positions
    assert np.allclose(np.diff(times), 0.02)
    gaps = np.linalg.norm(pos[:, :, None] - pos[:, None, :], axis=-1)
    gaps[:, np.arange(4), np.arange(4)] = np.inf
    entry = report["avoidance"]
    closest = np.unravel_index(np.argmin(gaps), gaps.shape)
    assert entry["min_pair_distance"] == pytest.approx(gaps.min(), abs=1e-12)
    assert entry["min_pair_time"] == pytest.approx(times[closest[0]], abs=1e-12)
    signed = np.stack([_signed(pos, o) for o in data["obstacles"]])  # (obstacle, frame, agent)
    for k, least in enumerate(entry["min_obstacle_distance"]):
        frame = np.unravel_index(np.argmin(signed[k]), signed[k].shape)[0]
        assert least["distance"] == pytest.approx(signed[k].min(), abs=1e-12)
        assert least["time"] == pytest.approx(times[frame], abs=1e-12)
    touching = (signed < D * (1 - 1e-9)).any(axis=0)  # (frame, agent) within D of one
    onsets = touching[0].sum() + (touching[1:] & ~touching[:-1]).sum()  # contacts begun
    assert entry["obstacle_contacts"] == onsets >= 1
    assert entry["agent_contacts"] == 0 and gaps.min() > D
    first = np.flatnonzero(touching.any(axis=1))[0]
    violation = report["guarantees"]["collision_free"]["first_violation"]
    assert violation["time"] == pytest.approx(times[first], abs=1e-12)
    assert violation["distance"] == pytest.approx(signed[0, first, 0], abs=1e-12)
