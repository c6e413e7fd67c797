"""Sweeps are checked before anything is written: every value against the scenario rules,
the number of runs against its limit, the size of each axis, and ``--workers``."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from helpers import table_1_row

from swarmnav.cli import main
from swarmnav.studies.runner import run_sweep
from swarmnav.studies.sweep import load_sweep_file
from swarmnav.studies.sweep_file import MAX_AXIS_VALUES
from swarmnav.studies.worker import cores
from swarmnav.util.errors import ScenarioError, SweepError
from swarmnav.util.toml import dumps as to_toml

BASE = {
    "simulation": {"dt": 0.01, "duration": 0.5},
    "leader": {"segments": [{"until": 0.5, "direction": [1.0, 0.0, 0.0]}]},
    "followers": [table_1_row(1)],
}


def sweep_file(folder: Path, **tables: object) -> Path:
    (folder / "base.toml").write_text(to_toml(BASE))
    path = folder / "sweep.toml"
    path.write_text(to_toml({"base": "base.toml", **tables}))
    return path


@pytest.mark.parametrize(
    ("tables", "where", "rule"),
    [
        ({"axes": {"followers.*.k": [0.5, 2.0]}}, 'axes."followers.*.k"', "value 2.0: "),
        ({"axes": {"followers.*.k": [0.5, "a"]}}, 'axes."followers.*.k"', "value 'a': "),
        (
            {"random": {"followers.*.sigma": {"uniform": [0.0, 3.0]}}},
            'random."followers.*.sigma"',
            "value 3.0: follower 1: sigma: must satisfy |sigma| <= 1",
        ),
        ({"set": {"followers.1.max_speed": -1.0}}, "set", "follower 1: max_speed: must be > 0"),
    ],
)
def test_a_bad_value_is_refused_before_anything_is_written(tmp_path, tables, where, rule):
    path = sweep_file(tmp_path, **tables)
    with pytest.raises(ScenarioError) as caught:
        run_sweep(path, tmp_path / "out", workers=1)
    assert (caught.value.source, caught.value.field) == (str(path), where)
    assert caught.value.rule.startswith(rule), caught.value.rule
    assert not (tmp_path / "out").exists()


def test_good_values_pass_the_same_check(tmp_path):
    path = sweep_file(
        tmp_path,
        axes={"followers.*.k": [0.5, 1.0]},
        random={"followers.*.sigma": {"uniform": [-1.0, 1.0]}},
    )
    load_sweep_file(path).check_values()


def test_the_run_count_limit(tmp_path):
    path = sweep_file(tmp_path, repeats=3, axes={"followers.*.k": [0.1, 0.2]})  # 6 runs
    with pytest.raises(SweepError, match=r"6 runs \(2 points x 3 repeats\) is more than the limit"):
        run_sweep(path, tmp_path / "out", workers=1, max_runs=5)
    assert not (tmp_path / "out").exists()
    assert run_sweep(path, tmp_path / "out", workers=1, max_runs=6).done == 6


def test_an_axis_has_a_size_limit(tmp_path):
    axis = {"range": [0.0, 1.0], "num": MAX_AXIS_VALUES + 1}
    with pytest.raises(ScenarioError, match="less than or equal to 100000"):
        load_sweep_file(sweep_file(tmp_path, axes={"followers.*.k": axis}))
    step = {"range": [0.0, 1.0], "step": 1e-9}  # refused before a billion values are made
    with pytest.raises(ScenarioError, match="step gives more than 100000 values"):
        load_sweep_file(sweep_file(tmp_path, axes={"followers.*.k": step}))
    step = {"range": [0.0, 1.0], "step": 1.0 / MAX_AXIS_VALUES}  # 100,001 values
    with pytest.raises(ScenarioError, match="has 100001 values, at most 100000"):
        load_sweep_file(sweep_file(tmp_path, axes={"followers.*.k": step}))
    listed = {"followers.*.k": [k / MAX_AXIS_VALUES for k in range(MAX_AXIS_VALUES)]}
    assert load_sweep_file(sweep_file(tmp_path, axes=listed)).spec.points == MAX_AXIS_VALUES


def test_workers_are_bounded_by_the_cores(tmp_path, monkeypatch, capsys):
    path = sweep_file(tmp_path, axes={"followers.*.k": [0.1, 0.2]})
    limit = 4 * cores()
    args = ["sweep", str(path), "-o", str(tmp_path / "out"), "-w", str(limit + 1)]
    monkeypatch.setattr(sys, "argv", ["swarmnav", *args])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.strip() == (
        f"swarmnav: error: --workers: at most 4 per core, {limit} here (got {limit + 1})"
    )
    assert not (tmp_path / "out").exists()
