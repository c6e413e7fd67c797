"""``swarmnav run`` of a scenario with ``[avoidance]``: the figure of the least pair distance
is written beside the paper's figures, and only for such a scenario."""

from __future__ import annotations

from pathlib import Path

from helpers import run_cli, small_scenario

from swarmnav.util.toml import dumps as to_toml

FIGURE = "fig8_min_pair_distance.png"


def _run(tmp_path: Path, name: str, data: dict) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(to_toml(data))
    out = tmp_path / name
    proc = run_cli("run", path, "--out", out, "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_run_with_avoidance_writes_the_least_pair_distance_figure(tmp_path: Path) -> None:
    avoided = _run(tmp_path, "avoid", {**small_scenario(), "avoidance": {"distance": 0.2}})
    assert (avoided / FIGURE).read_bytes().startswith(b"\x89PNG")
    plain = _run(tmp_path, "plain", small_scenario())
    assert (plain / "fig5a_trajectories.png").is_file()
    assert not (plain / FIGURE).exists()


def test_agents_and_an_obstacle_within_the_distance_at_the_start_are_warned_of(
    tmp_path: Path,
) -> None:
    """With ``distance = 4`` the leader and follower 2 start 3.54 m apart (every other pair
    is farther than 4 m), and follower 3 starts 0.18 m from a ball that the leader is 3.72 m
    from: both are contacts from t = 0, which ``check`` and ``run`` say (and the run's
    ``collision_free`` breaks at 0 s: exit 1)."""
    data = {**small_scenario(), "avoidance": {"distance": 4.0}}
    data["obstacles"] = [{"shape": "sphere", "center": [-3.92, 0.48, 1.5], "radius": 0.5}]
    path = tmp_path / "close.toml"
    path.write_text(to_toml(data))
    check = run_cli("check", path)
    assert check.returncode == 0, check.stderr
    lines = [line for line in check.stderr.splitlines() if "from t = 0" in line]
    assert len(lines) == 2, check.stderr
    assert "1 pair(s) of agents" in lines[0]
    assert "the leader and follower 2, 3.54 m apart" in lines[0]
    assert "obstacles[1]: 2 agent(s)" in lines[1] and "follower 3, 0.18 m" in lines[1]
    proc = run_cli("run", path, "--out", tmp_path / "out", "--quiet")
    assert proc.returncode == 1
    assert sum("from t = 0" in line for line in proc.stderr.splitlines()) == 2
