"""The README's "Before you fly" findings, reproduced as a user reproduces them: the paper
scenario printed by ``swarmnav scenarios paper``, imperfections appended, ``swarmnav run``."""

from __future__ import annotations

import json

import pytest
from helpers import run_cli

NOISE_50HZ = "\n[sensing]\nnoise = {noise}\n\n[control]\nrate = 50.0\n"
DROPOUT = '\n[sensing]\ndropout = 0.01\n\n[control]\nrate = 50.0\non_lost_target = "{mode}"\n'


def paper_with(tmp_path, name: str, tables: str, margin: float | None = None):
    printed = run_cli("scenarios", "paper", cwd=tmp_path)
    assert printed.returncode == 0, printed.stderr
    text = printed.stdout
    if margin is not None:
        assert "\nspeed = 0.6\n" in text
        text = text.replace("\nspeed = 0.6\n", f"\nmargin = {margin}\n")
    path = tmp_path / f"{name}.toml"
    path.write_text(text + tables)
    done = run_cli("run", path.name, "--out", name, "--quiet", cwd=tmp_path, timeout=300)
    report = json.loads((tmp_path / name / "report.json").read_text())
    return done.returncode, report


def broke(report, name):
    return report["guarantees"][name]["first_violation"]


@pytest.mark.parametrize(
    ("noise", "first", "worst"), [(0.003, 115.55, 1.3592), (0.01, 102.379, 2.2270)]
)
def test_noise_breaks_the_distance_guarantee_with_the_leader_at_the_bound(
    tmp_path, noise, first, worst
):
    code, report = paper_with(tmp_path, "bound", NOISE_50HZ.format(noise=noise))
    assert code == 1
    assert report["guarantees_apply"] is False
    distance = report["guarantees"]["distance"]
    assert distance["max_ratio"] == pytest.approx(worst, abs=1e-4)
    assert broke(report, "distance")["time"] == pytest.approx(first, abs=1e-9)
    assert broke(report, "distance")["follower"] == 10  # one of the three with V_i = U_leader


@pytest.mark.parametrize("noise", [0.003, 0.01])
def test_a_margin_of_20_cm_keeps_every_guarantee_under_noise(tmp_path, noise):
    code, report = paper_with(tmp_path, "margin", NOISE_50HZ.format(noise=noise), margin=0.2)
    assert code == 0
    assert report["leader_speed"] == pytest.approx(0.52)  # min_i V_i (1 - 0.2 / h_i)
    assert all(g["held"] for g in report["guarantees"].values())
    assert report["guarantees"]["distance"]["max_ratio"] < 0.978


def test_at_5_cm_of_noise_the_margin_keeps_distance_and_connectivity_not_acceleration(tmp_path):
    code, report = paper_with(tmp_path, "margin", NOISE_50HZ.format(noise=0.05), margin=0.2)
    assert code == 1
    held = {name: g["held"] for name, g in report["guarantees"].items()}
    assert held == {"distance": True, "speed": True, "acceleration": False, "connectivity": True}
    assert report["guarantees"]["acceleration"]["max_ratio"] == pytest.approx(4.007, abs=1e-3)


def test_one_percent_dropout_stops_robots_for_good_unless_they_hold(tmp_path):
    code, stopped = paper_with(tmp_path, "stop", DROPOUT.format(mode="stop"))
    assert code == 1
    assert broke(stopped, "distance")["time"] == pytest.approx(105.362, abs=1e-9)
    assert broke(stopped, "connectivity")["time"] == pytest.approx(122.727, abs=1e-9)
    code, held = paper_with(tmp_path, "hold", DROPOUT.format(mode="hold"))
    assert code == 1  # speed only: 1.00014 at 108.04 s
    assert held["guarantees"]["distance"]["held"] and held["guarantees"]["connectivity"]["held"]
    assert held["guarantees"]["speed"]["max_ratio"] == pytest.approx(1.00014, abs=1e-5)


def test_the_envelope_of_the_paper_swarm_has_the_edges_the_readme_gives(tmp_path):
    done = run_cli("envelope", "paper", "--out", "env", "--runs", "3", cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr
    envelope = json.loads((tmp_path / "env" / "envelope.json").read_text())
    edges = {name: axis.get("safe_max") for name, axis in envelope["axes"].items()}
    assert edges["sensing.noise"] == 0.0
    assert edges["sensing.dropout"] == 0.0
    assert edges["sensing.delay"] == 0.2
    assert edges["actuation.time_constant"] == 0.5
    assert edges["leader.speed_factor"] == 1.0
    assert envelope["axes"]["control.rate"]["safe_min"] == 5.0
    grid = envelope["grid"]
    assert grid["noise"] == [0.0, 0.001, 0.003, 0.01, 0.03, 0.05]
    assert grid["safe_max"] == [1.0, 0.9, 0.9, 0.9, None, None]
