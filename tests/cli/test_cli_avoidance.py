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
