"""``swarmnav fly`` on a swarm no other test flies: six random followers (``[followers]
random``, placed from the seed), the leader turning and climbing, flown for 5 s at 50 Hz and
held to its ideal run at the same rate."""

from __future__ import annotations

import importlib.util
import json

import pytest
from helpers import run_cli

SCENARIO = """\
[simulation]
dt = 0.01
duration = 5.0
seed = 3
record_every = 10

[control]
rate = 50

[leader]
position = [0.0, 0.0, 0.0]
segments = [
    { until = 2.5, direction = [1.0, 0.0, 0.0] },
    { until = 5.0, direction = [0.0, 0.6, 0.8] },
]

[followers]
random = { n = 6, seed = 3 }
"""


@pytest.mark.skipif(
    importlib.util.find_spec("crazyflow") is None,
    reason="the extra swarmnav[flight] is not installed (make test installs it)",
)
def test_a_random_swarm_flies_as_its_ideal_run(tmp_path):
    (tmp_path / "random.toml").write_text(SCENARIO)
    done = run_cli("fly", "random.toml", "--out", "flight", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "flight" / "report.json").read_text())
    assert report["n_followers"] == 6 and report["flight"]["rate_hz"] == 50.0
    ideal = report["flight"]["ideal_run"]
    followers = ideal["followers"]
    selected = [f for f in followers if f["ideal_target"] is not None]
    assert len(selected) >= 2  # followers 2 and 4 select the leader at 0.96 s and 3.0 s
    assert ideal["targets_agree"]
    for entry in followers:
        assert entry["target"] == entry["ideal_target"]
        if entry["ideal_target"] is not None:
            assert abs(entry["t_select"] - entry["ideal_t_select"]) < 0.05
        else:
            assert entry["t_select"] is None
    assert ideal["max_t_select_difference_s"] < 0.05
    assert report["connected_always"] and ideal["ideal_connected_always"]
    # the drones moved as the ideal robots did, not exactly so
    assert ideal["max_speed_ratio"] == pytest.approx(ideal["ideal_max_speed_ratio"], rel=0.2)
    assert ideal["max_speed_ratio"] != ideal["ideal_max_speed_ratio"]
