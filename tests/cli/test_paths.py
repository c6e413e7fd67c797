"""Every documented input path, end to end through the command line as a user runs it.

Swarm tables in CSV and Parquet (as ``swarmnav generate`` writes them), streamed runs read
back by ``load_run``, ``view``, ``plot``, ``export`` and ``animate`` on them, ``[followers]
random``, ``graph_every`` and ``metrics_every``, built-in names beside files and folders,
and every example and study file. Each command must exit 0 with no traceback and no warning.
"""

from __future__ import annotations

import json
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from helpers import run_cli, table_1_row

import swarmnav
from swarmnav.util.toml import dumps as to_toml
from swarmnav.viz.figures import FIGURES

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE_SCENARIOS = sorted((ROOT / "examples").glob("*.toml"))
STUDY_FILES = sorted((ROOT / "examples" / "studies").glob("*.toml"))

LEADER = {"segments": [{"until": 4.0, "direction": [1.0, 0.0, 0.0]}]}


def scenario_file(path: Path, followers: Any, **simulation: Any) -> Path:
    data = {
        "simulation": {"dt": 0.01, "duration": 4.0, "seed": 3, **simulation},
        "leader": LEADER,
        "followers": followers,
    }
    path.write_text(to_toml(data))
    return path


def parallel(commands: dict[str, list[Any]], cwd: Path) -> dict[str, subprocess.CompletedProcess]:
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {k: pool.submit(run_cli, *args, cwd=cwd) for k, args in commands.items()}
        return {name: future.result() for name, future in futures.items()}


def assert_clean(proc: subprocess.CompletedProcess, status: int = 0) -> None:
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert "Warning" not in proc.stderr + proc.stdout


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("paths")
    generated = parallel(
        {
            "csv": ["generate", "--n", "40", "--seed", "1", "--out", "swarm.csv"],
            "parquet": ["generate", "--n", "12", "--seed", "2", "--out", "swarm.parquet"],
        },
        root,
    )
    files = {
        "csv": scenario_file(root / "csv.toml", {"file": "swarm.csv"}),
        "parquet": scenario_file(root / "parquet.toml", {"file": "swarm.parquet"}),
        "random": scenario_file(root / "random.toml", {"random": {"n": 15, "seed": 4}}),
        "every": scenario_file(
            root / "every.toml",
            [{**table_1_row(n)} for n in (1, 2, 3)],
            record_every=10,
            graph_every=7,
            metrics_every=3,
        ),
    }
    runs = parallel(
        {
            "csv": ["run", files["csv"], "--out", "out_csv", "--quiet"],
            "parquet": ["run", files["parquet"], "--out", "out_parquet", "--quiet"],
            "streamed": ["run", files["csv"], "--out", "out_streamed", "--stream", "--quiet"],
            "random": ["run", files["random"], "--out", "out_random", "--quiet"],
            "every": ["run", files["every"], "--out", "out_every", "--quiet"],
        },
        root,
    )
    return {"root": root, "generated": generated, "files": files, "runs": runs}


def test_generated_tables_are_written(work: dict[str, Any]) -> None:
    for proc in work["generated"].values():
        assert_clean(proc)
    csv = pd.read_csv(work["root"] / "swarm.csv")
    parquet = pd.read_parquet(work["root"] / "swarm.parquet")
    assert (len(csv), len(parquet)) == (40, 12)
    assert list(csv.columns) == [*swarmnav.Follower.__dataclass_fields__, "x", "y", "z"]


@pytest.mark.parametrize(
    ("name", "table", "n"), [("csv", "swarm.csv", 40), ("parquet", "swarm.parquet", 12)]
)
def test_a_swarm_table_runs_with_its_positions(work: dict[str, Any], name: str, table: str, n: int):
    assert_clean(work["runs"][name])
    assert work["runs"][name].stdout == ""  # --quiet
    root = work["root"]
    result = swarmnav.load_run(root / f"out_{name}")
    frame = pd.read_csv(root / table) if table.endswith(".csv") else pd.read_parquet(root / table)
    assert result.scenario.n == n
    np.testing.assert_array_equal(result.positions[0, 1:], frame[["x", "y", "z"]].to_numpy())
    parameters = np.array([list(f.as_dict().values()) for f in result.scenario.followers])
    np.testing.assert_array_equal(parameters, frame.iloc[:, :8].to_numpy())


def test_a_streamed_run_reads_back_equal_to_the_same_run_in_memory(work: dict[str, Any]):
    root = work["root"]
    assert_clean(work["runs"]["streamed"])
    assert sorted(p.name for p in (root / "out_streamed").glob("trajectory.*")) == ["trajectory.h5"]
    streamed = swarmnav.load_run(root / "out_streamed")
    in_memory = swarmnav.load_run(root / "out_csv")
    for name in ("times", "positions", "velocities", "distances", "theta"):
        np.testing.assert_array_equal(np.asarray(getattr(streamed, name)), getattr(in_memory, name))


def test_view_plot_export_and_animate_a_streamed_run(work: dict[str, Any]) -> None:
    root, out = work["root"], work["root"] / "out_streamed"
    procs = parallel(
        {
            "view": ["view", out],
            "plot": ["plot", out, "--format", "svg"],
            "export": ["export", out, "--format", "parquet"],
            "animate": ["animate", out, "--out", out / "a.gif", "--fps", "4", "--duration", "1"],
        },
        root,
    )
    for proc in procs.values():
        assert_clean(proc)
    assert "swarm-data" in (out / "viewer.html").read_text(encoding="utf-8")
    assert len(list(out.glob("fig*.svg"))) == len(FIGURES)
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []  # nothing staged
    frames = pd.read_parquet(out / "frames.parquet")
    result = swarmnav.load_run(out)
    assert len(frames) == len(result.times) * (result.scenario.n + 1)
    assert (out / "a.gif").read_bytes()[:4] == b"GIF8"


def test_a_later_in_memory_run_leaves_no_stale_trajectory(work: dict[str, Any]) -> None:
    root = work["root"]
    folder = root / "reused"
    csv = work["files"]["csv"]
    assert_clean(run_cli("run", csv, "--out", folder, "--stream", "--quiet", cwd=root))
    assert (folder / "trajectory.h5").is_file()
    assert_clean(run_cli("view", folder, cwd=root))
    assert_clean(run_cli("run", csv, "--out", folder, "--no-stream", "--quiet", cwd=root))
    assert sorted(p.name for p in folder.glob("trajectory.*")) == ["trajectory.npz"]
    assert not (folder / "viewer.html").exists()  # the earlier run's files are all gone
    assert not [p.name for p in root.iterdir() if p.name.startswith(".reused")]


def test_random_followers_run(work: dict[str, Any]) -> None:
    assert_clean(work["runs"]["random"])
    report = json.loads((work["root"] / "out_random" / "report.json").read_text())
    assert report["n_followers"] == 15


def test_graph_every_and_metrics_every_are_kept(work: dict[str, Any]) -> None:
    assert_clean(work["runs"]["every"])
    out = work["root"] / "out_every"
    report = json.loads((out / "report.json").read_text())
    assert (report["record_every"], report["graph_every"]) == (10, 7)
    result = swarmnav.load_run(out)
    assert result.scenario.metrics_every == 3
    evaluated = np.isfinite(np.asarray(result.algebraic_connectivity, dtype=float))
    assert evaluated.sum() == len(range(0, len(result.times), 3)), evaluated


def test_a_folder_named_like_a_built_in_does_not_hide_it(tmp_path: Path) -> None:
    (tmp_path / "paper").mkdir()
    proc = run_cli("check", "paper", "--json", cwd=tmp_path)
    assert_clean(proc)
    assert json.loads(proc.stdout)["n_followers"] == 10


def test_a_file_named_like_a_built_in_is_that_file(tmp_path: Path) -> None:
    scenario_file(tmp_path / "paper", [table_1_row(1)])
    proc = run_cli("check", "paper", "--json", cwd=tmp_path)
    assert_clean(proc)
    assert json.loads(proc.stdout)["n_followers"] == 1


def test_anything_else_lists_the_built_ins(tmp_path: Path) -> None:
    (tmp_path / "folder").mkdir()
    for name in ("folder", "papr", "nowhere/x.toml"):
        proc = run_cli("check", name, cwd=tmp_path)
        assert proc.returncode == 2
        assert proc.stderr.count("\n") == 1
        assert "built-ins: paper, swarm100k, swarm1k" in proc.stderr, proc.stderr


@pytest.mark.parametrize("path", EXAMPLE_SCENARIOS, ids=lambda p: p.name)
def test_every_example_scenario_checks(path: Path) -> None:
    proc = run_cli("check", path, "--json")
    assert_clean(proc)
    assert json.loads(proc.stdout)["assumption1"]["ok"] is True


@pytest.mark.parametrize("path", STUDY_FILES, ids=lambda p: p.name)
def test_every_study_file_loads_and_its_values_pass(path: Path) -> None:
    sweep = swarmnav.load_sweep_file(path)
    sweep.check_values()
    runs = sweep.runs()
    assert len(runs) == sweep.spec.points * sweep.spec.repeats > 1
    proc = run_cli("sweep-point", path, runs[-1].run_id)
    assert_clean(proc)
    assert "[simulation]" in proc.stdout


def test_there_are_examples_and_studies() -> None:
    assert EXAMPLE_SCENARIOS and len(STUDY_FILES) >= 2
