"""docs/sweep-files.md: every example is a sweep file whose runs make valid scenarios, and every
key of the format is described there."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from swarmnav.studies.sweep import load_sweep_file
from swarmnav.studies.sweep_file import (
    Distribution,
    LeaderPathTable,
    RangeAxis,
    SwarmTable,
    SweepFile,
)

DOC = Path(__file__).resolve().parents[2] / "docs" / "sweep-files.md"
TEXT = DOC.read_text(encoding="utf-8")
EXAMPLES = re.findall(r"```toml\n(.*?)```", TEXT, re.S)


def test_the_reference_has_examples():
    assert len(EXAMPLES) == 11  # one per feature; change with the document


@pytest.mark.parametrize("number", range(len(EXAMPLES)))
def test_every_example_is_a_sweep_whose_runs_are_valid(tmp_path, number):
    path = tmp_path / "study.toml"
    path.write_text(EXAMPLES[number])
    sweep = load_sweep_file(path)
    runs = sweep.runs()
    assert len(runs) == sweep.spec.points * sweep.spec.repeats
    for run in (runs[0], runs[-1]):
        scenario = sweep.scenario(run)
        assert scenario.n >= 1 and scenario.duration > 0


@pytest.mark.parametrize("model", [SweepFile, SwarmTable, LeaderPathTable, RangeAxis, Distribution])
def test_every_key_is_described(model):
    described = ("`{name}", "`[{name}]`")
    missing = [
        n for n in model.model_fields if not any(d.format(name=n) in TEXT for d in described)
    ]
    assert missing == []


def test_the_documented_ids_are_the_ones_given(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(EXAMPLES[1])
    assert [r.run_id for r in load_sweep_file(path).runs()] == ["p000-r0", "p000-r1", "p000-r2"]
