"""``swarmnav fly`` end to end: short flights on crazyflow through the command line, what they
write (read back by view, plot and export), bad input, and the message without the extra."""

from __future__ import annotations

import importlib.util
import json

import pytest
from helpers import run_cli, small_scenario

from swarmnav.util.toml import dumps

needs_crazyflow = pytest.mark.skipif(
    importlib.util.find_spec("crazyflow") is None,
    reason="the extra swarmnav[flight] is not installed (make test installs it)",
)


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    """Followers 1-3 of Table 1, 3 s, frames every 0.1 s, commands at 50 Hz, sensing noise
    of 1 cm."""
    data = small_scenario()
    data["simulation"].update(duration=3.0, record_every=10)
    data["leader"]["segments"][-1]["until"] = 3.0
    data["control"] = {"rate": 50}
    data["sensing"] = {"noise": 0.01}
    path = tmp_path_factory.mktemp("scenario") / "three.toml"
    path.write_text(dumps(data))
    return path


@pytest.fixture(scope="module")
def flown(scenario_file, tmp_path_factory):
    if importlib.util.find_spec("crazyflow") is None:
        pytest.skip("the extra swarmnav[flight] is not installed")
    out = tmp_path_factory.mktemp("flight") / "three"
    done = run_cli("fly", scenario_file, "--out", out, cwd=out.parent)
    ran = tmp_path_factory.mktemp("run") / "three"
    assert run_cli("run", scenario_file, "--out", ran).returncode == 0
    return done, out, json.loads((ran / "report.json").read_text())


@needs_crazyflow
def test_fly_writes_what_run_writes_and_the_comparison(flown):
    done, out, run_report = flown
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""  # crazyflow's and MuJoCo's notes do not reach the user
    report = json.loads((out / "report.json").read_text())
    assert set(run_report) <= set(report)
    assert report["dt"] == 0.02 and report["steps"] == 150  # one frame of monitors a tick
    assert report["imperfections"]["sensing"]["noise"] == 0.01
    assert report["connected_always"]
    assert sum(f["target"] is not None for f in report["followers"]) >= 1
    flight = report["flight"]
    assert flight["backend"] == "crazyflow" and flight["drone"] == "cf21B_500"
    assert flight["rate_hz"] == 50.0 and flight["leader"] == "path"
    ideal = flight["ideal_run"]
    assert ideal["targets_agree"]
    assert ideal["max_t_select_difference_s"] < 0.1
    for entry in ideal["followers"]:
        assert entry["target"] == entry["ideal_target"]
        # a quadrotor tracks its commands with some overshoot, not ten times more
        assert entry["max_speed_ratio"] < 1.2 * entry["ideal_max_speed_ratio"] + 0.05
    assert flight["real_time_factor"] > 0 and flight["start_s"] > 0
    assert "targets the same as the ideal run's" in done.stdout
    assert (out / "trajectory.npz").is_file() and (out / "fig5a_trajectories.png").is_file()
    assert sorted(p.name for p in out.parent.iterdir()) == ["three"]  # no MUJOCO_LOG.TXT


@needs_crazyflow
def test_view_plot_and_export_read_a_flight(flown):
    _, out, _ = flown
    viewed = run_cli("view", out)
    assert viewed.returncode == 0, viewed.stderr
    assert "swarm-data" in (out / "viewer.html").read_text(encoding="utf-8")
    plotted = run_cli("plot", out, "--format", "svg")
    assert plotted.returncode == 0, plotted.stderr
    assert (out / "fig5c_speed_ratio.svg").read_bytes().startswith(b"<?xml")
    exported = run_cli("export", out, "--format", "csv")
    assert exported.returncode == 0, exported.stderr
    rows = (out / "frames.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 * 31  # header, then 4 agents at 31 frames (every 0.1 s, 3 s)


@needs_crazyflow
def test_a_flight_with_the_leader_on_a_drone(scenario_file, tmp_path):
    out = tmp_path / "led"
    done = run_cli(
        "fly", scenario_file, "--out", out, "--leader", "drone", "--duration", "1", "--quiet"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""
    report = json.loads((out / "report.json").read_text())
    assert report["flight"]["leader"] == "drone" and report["duration"] == 1.0
    with __import__("numpy").load(out / "trajectory.npz") as data:
        leader_x = data["positions"][:, 0, 0]
    # the leader's drone flew its path (0.5 m/s along +x) within 10 cm
    assert abs(leader_x[-1] - leader_x[0] - 0.5) < 0.1


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--rate", "0"), "fly: --rate must be a number of Hz in (0, 500] (got 0)"),
        (("--drone", "cf3"), "fly: --drone must be one of cf21B_500"),
        (("--dynamics", "magic"), "fly: --dynamics must be one of first_principles"),
        (("--leader", "walk"), "fly: --leader must be one of path, drone"),
        (("--duration", "0.001"), "fly: --duration must be at least one tick"),
    ],
)
def test_bad_fly_options_exit_2_and_write_nothing(scenario_file, tmp_path, args, message):
    done = run_cli("fly", scenario_file, "--out", tmp_path / "out", *args)
    assert done.returncode == 2
    assert message in done.stderr and len(done.stderr.splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_fly_without_the_extra_says_how_to_install_it(scenario_file, tmp_path):
    # a crazyflow that cannot be imported, first on the path: as if the extra were missing
    fake = tmp_path / "site" / "crazyflow"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named crazyflow')\n")
    env = {"PYTHONPATH": f"{tmp_path / 'site'}:{__import__('os').environ.get('PYTHONPATH', '')}"}
    done = run_cli("fly", scenario_file, "--out", tmp_path / "out", env=env)
    assert done.returncode == 2
    assert "pip install 'swarmnav[flight]'" in done.stderr
    assert len(done.stderr.splitlines()) == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "out").exists()
