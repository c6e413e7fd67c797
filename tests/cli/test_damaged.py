"""Damaged run and sweep folders: one line naming the damaged file or folder, exit 2."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from helpers import run_cli, table_1_row

from swarmnav.studies.store import parts_folder
from swarmnav.util.toml import dumps as to_toml


def one_line_error(proc, *names: str) -> str:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for name in names:
        assert name in lines[0], (name, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("damaged")
    scenario = {
        "simulation": {"dt": 0.01, "duration": 1.0},
        "leader": {"segments": [{"until": 1.0, "direction": [1.0, 0.0, 0.0]}]},
        "followers": [table_1_row(1)],
    }
    (root / "base.toml").write_text(to_toml(scenario))
    sweep = {"base": "base.toml", "axes": {"followers.*.k": [0.1, 0.2]}}
    (root / "sweep.toml").write_text(to_toml(sweep))
    for args in (
        ("run", "base.toml", "--out", "npz", "--quiet"),
        ("run", "base.toml", "--out", "h5", "--quiet", "--stream"),
        ("sweep", "sweep.toml", "--out", "results", "--workers", "1", "--quiet"),
    ):
        done = run_cli(*args, cwd=root)
        assert done.returncode == 0, done.stderr
    return root


@pytest.mark.parametrize("command", ["view", "plot", "export"])
@pytest.mark.parametrize("kind", ["npz", "h5"])
def test_a_truncated_trajectory(folders: Path, tmp_path: Path, command: str, kind: str) -> None:
    damaged = tmp_path / "run"
    shutil.copytree(folders / kind, damaged)
    trajectory = damaged / f"trajectory.{kind}"
    trajectory.write_bytes(trajectory.read_bytes()[:500])
    line = one_line_error(run_cli(command, damaged), str(damaged))
    assert "not a readable swarmnav run" in line


def test_a_damaged_sweep_part(folders: Path, tmp_path: Path) -> None:
    damaged = tmp_path / "results"
    shutil.copytree(folders / "results", damaged)
    part = next(parts_folder(damaged).glob("part-*.parquet"))
    part.write_bytes(part.read_bytes()[:100])
    for args in (("summarize", damaged), ("sweep", folders / "sweep.toml", "--out", damaged)):
        line = one_line_error(run_cli(*args), str(part))
        assert "delete it and run the sweep again" in line


def test_a_damaged_sweep_manifest(folders: Path, tmp_path: Path) -> None:
    damaged = tmp_path / "results"
    shutil.copytree(folders / "results", damaged)
    (damaged / "sweep.json").write_text("{")
    line = one_line_error(run_cli("summarize", damaged), str(damaged / "sweep.json"))
    assert "not valid JSON" in line
