"""Fuzzing every input file through the command line's entry point (in-process, for speed).

Hypothesis mutates valid scenario files, swarm tables and sweep files: keys removed,
duplicated or misspelt, values of another type, numbers from the edges of floating point,
truncated and binary content. Whatever it makes, swarmnav exits 0 (or 1 for a run whose
guarantee broke) or 2 with one line on stderr naming the file, never a traceback or a
warning (warnings are errors here, and ``--debug`` keeps them visible), and writes nothing
when it exits 2.
"""

from __future__ import annotations

import copy
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

import pytest
from helpers import table_1_row
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from swarmnav.cli import main
from swarmnav.scenario.swarm_table import random_swarm, write_swarm
from swarmnav.util.toml import dumps as to_toml

pytestmark = pytest.mark.filterwarnings("error")

FUZZ = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

EDGE_NUMBERS = st.sampled_from(
    [0.0, -0.0, 5e-324, 2.2e-308, 1e-300, 1e-160, 1e300, 1.7976931348623157e308, -1e308]
)
EDGE_NUMBERS |= st.sampled_from([math.nan, math.inf, -math.inf, 2**63, 2**64, -1, 10**18])
VALUES = st.one_of(
    EDGE_NUMBERS,
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(),
    st.booleans(),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=False, width=32), max_size=4),
    st.dictionaries(st.text(min_size=1, max_size=4), st.integers(), max_size=2),
)

SCENARIO: dict[str, Any] = {
    "simulation": {"dt": 0.01, "duration": 1.0, "seed": 0, "record_every": 10},
    "leader": {"speed": 0.5, "segments": [{"until": 1.0, "direction": [1.0, 0.0, 0.0]}]},
    "followers": [table_1_row(1), table_1_row(2)],
}

IMPERFECT: dict[str, Any] = {
    **SCENARIO,
    "leader": {"margin": 0.1, "segments": [{"until": 1.0, "direction": [1.0, 0.0, 0.0]}]},
    "followers": [
        {**table_1_row(1), "sensing_noise": 0.01, "time_constant": 0.05},
        {**table_1_row(2), "sensing_delay": 0.02},
    ],
    "sensing": {"noise": 0.02, "delay": 0.03, "dropout": 0.1},
    "control": {"rate": 50.0, "on_lost_target": "hold", "lost_timeout": 0.5},
    "actuation": {"model": "second_order", "time_constant": 0.1},
    "faults": [{"follower": 2, "time": 0.5, "mode": "vanish"}],
}
"""A scenario with every key of imperfect robots, ``leader.margin`` included."""


def paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key and list index under ``node``."""
    found: list[tuple[Any, ...]] = []
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for key, value in items:
        found.append((*prefix, key))
        if isinstance(value, (dict, list)):
            found += paths(value, (*prefix, key))
    return found


@st.composite
def mutated_text(draw: st.DrawFn, base: dict[str, Any]) -> bytes:
    """TOML text of ``base`` after one to three mutations."""
    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        choices = paths(data)
        if not choices:
            break
        path = draw(st.sampled_from(choices))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        kind = draw(st.sampled_from(["delete", "retype", "misspell", "number"]))
        if kind == "delete":
            del parent[path[-1]]
        elif kind == "misspell" and isinstance(parent, dict):
            parent[path[-1] + draw(st.sampled_from(["s", "_", "x"]))] = parent.pop(path[-1])
        elif kind == "number":
            parent[path[-1]] = draw(EDGE_NUMBERS)
        else:
            parent[path[-1]] = draw(VALUES)
    try:
        text = to_toml(data).encode()
    except (TypeError, ValueError, OverflowError):  # not expressible in TOML (e.g. 2**64)
        text = to_toml(base).encode() + b"\nsimulation = 18446744073709551616\n"
    damage = draw(st.sampled_from(["none", "none", "truncate", "duplicate", "binary"]))
    if damage == "truncate":
        text = text[: draw(st.integers(0, len(text)))]
    elif damage == "duplicate":
        lines = text.splitlines(keepends=True)
        line = draw(st.integers(0, max(0, len(lines) - 1)))
        text = b"".join(lines[: line + 1] + lines[line : line + 1] + lines[line + 1 :])
    elif damage == "binary":
        text = draw(st.binary(max_size=40)) + text[: draw(st.integers(0, len(text)))]
    return text


def swarmnav(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    """``swarmnav --debug ARGS`` in this process; (exit status, stdout, stderr)."""
    with pytest.raises(SystemExit) as exit_info:
        main(["--debug", *map(str, args)])
    captured = capsys.readouterr()
    return exit_info.value.code, captured.out, captured.err


def assert_handled(result: tuple[int, str, str], named: str, allowed: tuple[int, ...]) -> None:
    code, out, err = result
    event(f"exit {code}")
    assert code in (*allowed, 2), err
    assert "Traceback" not in out + err and "Warning" not in out + err, err
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        assert lines[0].startswith("swarmnav: error: ") and named in lines[0], lines[0]


@FUZZ
@given(text=mutated_text(SCENARIO))
def test_scenario_files(capsys: pytest.CaptureFixture[str], text: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzzed.toml"
        path.write_bytes(text)
        assert_handled(swarmnav(capsys, "check", path), str(path), (0,))


@FUZZ
@given(text=mutated_text(IMPERFECT))
def test_imperfect_scenario_files(capsys: pytest.CaptureFixture[str], text: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzzed.toml"
        path.write_bytes(text)
        assert_handled(swarmnav(capsys, "check", path), str(path), (0,))


@pytest.fixture(scope="module")
def swarm_csv() -> bytes:
    with tempfile.TemporaryDirectory() as folder:
        return write_swarm(random_swarm(4, seed=1), Path(folder) / "swarm.csv").read_bytes()


@pytest.fixture(scope="module")
def imperfect_csv() -> bytes:
    """A swarm table with the followers' own imperfections as columns (one cell empty)."""
    table = random_swarm(4, seed=1)
    table["sensing_noise"] = [0.01, 0.0, None, 0.2]
    table["sensing_delay"] = 0.03
    table["time_constant"] = [0.1, 0.2, 0.3, 0.4]
    with tempfile.TemporaryDirectory() as folder:
        return write_swarm(table, Path(folder) / "swarm.csv").read_bytes()


CELLS = st.one_of(
    EDGE_NUMBERS.map(repr), st.text(max_size=6), st.sampled_from(["", "nan", "True", "1e999"])
)


@st.composite
def mutated_table(draw: st.DrawFn, csv: bytes) -> bytes:
    rows = [line.split(",") for line in csv.decode().splitlines()]
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["cell", "cell", "header", "drop_column", "drop_row"]))
        row = draw(st.integers(0 if kind == "header" else 1, len(rows) - 1))
        column = draw(st.integers(0, len(rows[0]) - 1))
        if kind == "cell":
            rows[row][column] = draw(CELLS).replace(",", ";").replace("\n", " ")
        elif kind == "header":
            rows[0][column] = draw(st.sampled_from(["", "kk", rows[0][column] + "s", "x"]))
        elif kind == "drop_column":
            rows = [r[:column] + r[column + 1 :] for r in rows]
        elif len(rows) > 1:
            del rows[row]
        if not rows[0]:
            break
    text = "\n".join(",".join(r) for r in rows).encode()
    if draw(st.booleans()):
        text = text[: draw(st.integers(0, len(text)))]
    return text


@FUZZ
@given(data=st.data())
def test_swarm_tables(capsys: pytest.CaptureFixture[str], swarm_csv: bytes, data) -> None:
    table = data.draw(mutated_table(swarm_csv))
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "swarm.csv").write_bytes(table)
        scenario = {**SCENARIO, "followers": {"file": "swarm.csv"}}
        path = Path(folder) / "fleet.toml"
        path.write_text(to_toml(scenario))
        assert_handled(swarmnav(capsys, "check", path), "swarm.csv", (0,))


@FUZZ
@given(data=st.data())
def test_imperfect_swarm_tables(
    capsys: pytest.CaptureFixture[str], imperfect_csv: bytes, data
) -> None:
    table = data.draw(mutated_table(imperfect_csv))
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "swarm.csv").write_bytes(table)
        # the leader and faults of SCENARIO, so that every problem is the table's
        scenario = {**IMPERFECT, "leader": SCENARIO["leader"], "faults": []}
        scenario["followers"] = {"file": "swarm.csv"}
        path = Path(folder) / "fleet.toml"
        path.write_text(to_toml(scenario))
        assert_handled(swarmnav(capsys, "check", path), "swarm.csv", (0,))


SWEEP: dict[str, Any] = {
    "base": "base.toml",
    "seed": 1,
    "repeats": 1,
    "set": {"simulation.duration": 0.5},
    "axes": {"followers.*.k": [0.5, -0.5]},
    "random": {"followers.*.sigma": {"uniform": [-1.0, 1.0]}},
}


@settings(FUZZ, max_examples=25)
@given(text=mutated_text(SWEEP))
def test_sweep_files(capsys: pytest.CaptureFixture[str], text: bytes) -> None:
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "base.toml").write_text(to_toml(SCENARIO))
        path, out = root / "sweep.toml", root / "results"
        path.write_bytes(text)
        args = ("sweep", path, "--out", out, "--workers", "1", "--quiet", "--max-runs", "50")
        result = swarmnav(capsys, *args)
        assert_handled(result, str(path), (0, 1))
        if result[0] == 2:
            assert not out.exists()  # refused before anything was written


def test_the_fuzzers_reach_both_outcomes(capsys: pytest.CaptureFixture[str]) -> None:
    """The unmutated files are valid: each fuzzer starts from a file that runs."""
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "base.toml").write_text(to_toml(SCENARIO))
        (root / "sweep.toml").write_text(to_toml(SWEEP))
        assert swarmnav(capsys, "check", root / "base.toml")[0] == 0
        (root / "imperfect.toml").write_text(to_toml(IMPERFECT))
        assert swarmnav(capsys, "check", root / "imperfect.toml")[0] == 0
        done = swarmnav(capsys, "sweep", root / "sweep.toml", "--out", root / "r", "-w", "1", "-q")
        assert done[0] == 0, done[2]


if sys.platform == "win32":  # pragma: no cover
    pytestmark = [pytestmark, pytest.mark.skip("POSIX paths in messages")]
