"""Every code block of the README, executed: toml files written (and read back), python blocks
run in order in one namespace, and the swarmnav commands of sh blocks run, all in a temporary
folder. The long commands (make, the benchmarks) are listed in NOT_EXECUTED and reported as
skipped, each with its reason."""

from __future__ import annotations

import contextlib
import json
import os
import re
from pathlib import Path

import pytest
from helpers import run_cli

from swarmnav.scenario.scenario import load_scenario
from swarmnav.studies.sweep import load_sweep_file

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)

NOT_EXECUTED = {
    "make paper": "builds a virtual environment and runs the whole paper experiment",
    "make test": "runs this whole test suite",
    "python benchmarks/bench_scale.py": "times swarms of up to 100,000 followers (minutes)",
    "python benchmarks/bench_scale.py --million": "runs a million followers (minutes)",
    "python benchmarks/bench_engine.py": "times the NumPy reference engine (about 30 s)",
    "python benchmarks/bench_metrics.py": "times the swarm metrics on swarms of up to 100,000",
    "python benchmarks/bench_startup.py": "times cold and cached start-up in fresh processes",
    "swarmnav run examples/obstacle_field.toml --out field": "runs from the repository's root "
    "(tests/cli/test_obstacle_field.py runs it)",
    "python examples/avoidance_figures.py docs/figures": "writes the README's figures "
    "(tests/test_examples.py runs it into a temporary folder)",
}
"""Commands of the README's sh blocks that the test does not run, and why."""


def blocks() -> list[tuple[int, str, str]]:
    """(line number, language, text) of every fenced block of the README."""
    text = README.read_text(encoding="utf-8")
    return [
        (text[: m.start()].count("\n") + 1, m.group(1), m.group(2)) for m in BLOCK.finditer(text)
    ]


def commands(text: str) -> list[str]:
    """The commands of an sh block: one per line, without trailing comments."""
    lines = (line.split("#", 1)[0].strip() for line in text.splitlines())
    return [line for line in lines if line]


@contextlib.contextmanager
def inside(folder: Path):
    before = Path.cwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(before)


def test_the_readme_has_the_blocks_this_test_expects():
    kinds = [language for _, language, _ in blocks()]
    assert kinds.count("python") >= 2 and kinds.count("sh") >= 2 and kinds.count("toml") >= 2
    shown = {c for _, language, text in blocks() if language == "sh" for c in commands(text)}
    assert set(NOT_EXECUTED) <= shown  # the list is not stale


def test_every_block_runs(tmp_path):
    namespace: dict = {"__name__": "__readme__"}
    ran = []
    with inside(tmp_path):
        for line, language, text in blocks():
            where = f"README.md line {line}"
            if language == "toml":
                first = text.splitlines()[0]
                named = re.fullmatch(r"# (\S+\.toml)", first.strip())
                path = tmp_path / (named.group(1) if named else f"block{line}.toml")
                path.write_text(text)
                if re.search(r"^base = \"", text, re.M):  # a sweep file
                    sweep = load_sweep_file(path)
                    assert sweep.scenario(sweep.runs()[0]).n > 0, where
                else:
                    assert load_scenario(path).n > 0, where
            elif language == "python":
                exec(compile(text, where, "exec"), namespace)
            elif language == "sh":
                for command in commands(text):
                    if command in NOT_EXECUTED:
                        continue
                    assert command.startswith("swarmnav "), (where, command)
                    done = run_cli(*command.split()[1:], cwd=tmp_path, timeout=120)
                    assert done.returncode == 0, (where, command, done.stderr)
                    ran.append(command)
            else:
                assert language == "", (where, language)  # plain blocks: output and formulas
    assert "swarmnav run two.toml --out out" in ran
    assert (tmp_path / "out" / "report.json").is_file()
    assert namespace["robot"].target == "leader"
    assert "swarmnav run avoid.toml --out avoid" in ran
    avoided = json.loads((tmp_path / "avoid" / "report.json").read_text())
    assert avoided["guarantees"]["collision_free"]["held"]
    assert avoided["avoidance"]["min_pair_distance"] >= avoided["avoidance"]["distance"]
    assert len(avoided["avoidance"]["min_obstacle_distance"]) == 2


@pytest.mark.parametrize("command", sorted(NOT_EXECUTED))
def test_long_commands_are_not_executed(command):
    pytest.skip(f"README command not executed: `{command}` {NOT_EXECUTED[command]}")
