"""examples/obstacle_field.toml end to end, as the README runs it: ``check`` finds the leader's
path clear of every obstacle, ``run`` keeps every agent D from every other agent and from
every obstacle (measured by the report, and here again from the saved frames with each
shape's signed distance written out), and writes the figure of the field; ``plot`` redraws
it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import run_cli

import swarmnav as sn
from swarmnav.scenario.scenario import scenario_dict
from swarmnav.util.toml import dumps

FIELD = Path(__file__).resolve().parents[2] / "examples" / "obstacle_field.toml"
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def field(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("field")
    out = folder / "field"
    done = run_cli("run", FIELD, "--out", out, "--quiet", cwd=folder)
    report = json.loads((out / "report.json").read_text())
    return {"folder": folder, "out": out, "done": done, "report": report}


def test_check_finds_the_leaders_path_clear_of_the_obstacles():
    done = run_cli("check", FIELD)
    assert done.returncode == 0, done.stderr
    assert "warning" not in done.stderr


def test_check_warns_of_a_pillar_on_the_leaders_path(tmp_path):
    data, _ = scenario_dict(FIELD)
    data["obstacles"][4]["base"] = [11.0, 0.0, -3.0]  # obstacle 5, onto the first leg
    path = tmp_path / "blocked.toml"
    path.write_text(dumps(data))
    done = run_cli("check", path)
    found = re.search(r"obstacles\[5\]: the leader's path passes (\S+) m from it", done.stderr)
    assert found and len(done.stderr.splitlines()) == 1, done.stderr
    # through the pillar's axis, sampled every 1/20 m: within 2.5 cm of -radius
    assert -0.5 <= float(found.group(1)) <= -0.5 + 0.025


def test_the_run_holds_every_guarantee_and_keeps_every_distance(field):
    assert field["done"].returncode == 0, field["done"].stderr
    report = field["report"]
    assert all(entry["held"] for entry in report["guarantees"].values())
    assert report["guarantees"]["collision_free"]["held"]
    avoidance = report["avoidance"]
    distance = avoidance["distance"]
    assert distance == 0.3 and len(avoidance["obstacles"]) == 13
    assert avoidance["min_pair_distance"] >= distance * (1 - 1e-9)
    nearest = [entry["distance"] for entry in avoidance["min_obstacle_distance"]]
    assert len(nearest) == 13 and min(nearest) >= distance * (1 - 1e-9)
    assert min(nearest) < distance + 0.01  # a follower was held at D from an obstacle
    assert (avoidance["agent_contacts"], avoidance["obstacle_contacts"]) == (0, 0)
    assert avoidance["filtered_followers"] and avoidance["leader_too_close"] == []
    assert min(c["distance"] for c in avoidance["leader_clearance"]) >= 1.0 - 1e-3


def signed_distance(shape: dict, points: np.ndarray) -> np.ndarray:
    """Signed distance (m, negative inside) of ``points`` (..., 3) to one obstacle of the
    field: a plane, a sphere, a box, or a cylinder standing on its base along +z."""
    if shape["shape"] == "plane":
        return (points - shape["point"]) @ np.asarray(shape["normal"], dtype=float)
    if shape["shape"] == "sphere":
        return np.linalg.norm(points - shape["center"], axis=-1) - shape["radius"]
    if shape["shape"] == "box":
        gaps = np.maximum(np.asarray(shape["min"]) - points, points - shape["max"])
    else:
        assert shape["axis"] == [0.0, 0.0, 1.0]
        base = np.asarray(shape["base"], dtype=float)
        radial = np.linalg.norm(points[..., :2] - base[:2], axis=-1) - shape["radius"]
        height = points[..., 2] - base[2]
        gaps = np.stack([radial, np.maximum(-height, height - shape["height"])], axis=-1)
    outside = np.linalg.norm(np.maximum(gaps, 0.0), axis=-1)
    return outside + np.minimum(gaps.max(axis=-1), 0.0)


def test_no_agent_comes_within_the_distance_of_an_obstacle_at_any_frame(field):
    positions = sn.load_run(field["out"]).positions
    obstacles = field["report"]["avoidance"]["obstacles"]
    nearest = np.min([signed_distance(shape, positions) for shape in obstacles], axis=0)
    assert nearest.min() >= 0.3 * (1 - 1e-9)
    assert nearest[:, 1:].min() < 0.31  # and the followers went close: the filter was needed
    gaps = np.linalg.norm(positions[:, :, None] - positions[:, None], axis=-1)
    gaps[:, np.arange(gaps.shape[1]), np.arange(gaps.shape[1])] = np.inf
    assert gaps.min() >= 0.3 * (1 - 1e-9)


def test_the_figure_of_the_field_is_written_and_redrawn(field):
    out = field["out"]
    for name in ("fig9_obstacles.png", "fig8_min_pair_distance.png"):
        assert (out / name).read_bytes()[:8] == PNG
    (out / "fig9_obstacles.png").unlink()
    done = run_cli("plot", out)
    assert done.returncode == 0, done.stderr
    assert f"wrote {out / 'fig9_obstacles.png'}" in done.stdout
    assert (out / "fig9_obstacles.png").read_bytes()[:8] == PNG
