"""Every example script runs to completion, with plots off."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarmnav.scenario.scenario import load_scenario

EXAMPLES = sorted((Path(__file__).parents[1] / "examples").glob("*.py"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 2


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs(script, tmp_path):
    done = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env={**os.environ, "MPLBACKEND": "Agg"},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip()


SCENARIOS = sorted((Path(__file__).parents[1] / "examples").glob("*.toml"))


def test_there_are_example_scenarios():
    names = {p.name for p in SCENARIOS}
    assert {"theorem4_counterexample.toml", "unreachable_followers.toml"} <= names


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_example_scenario_loads(path):
    sc = load_scenario(path)
    assert sc.n >= 1
    assert sc.unsafe == bool(sc.unsafe_reasons)
