"""Conventions of the command line: ``-h`` and ``--help`` on every command, ``--version``, a bare
``swarmnav`` that prints the help, real metavariables, and ``swarmnav scenarios NAME``."""

from __future__ import annotations

import re

import pytest
from helpers import run_main

import swarmnav
from swarmnav.cli import analysis, run, studies  # noqa: F401  (importing registers the commands)
from swarmnav.cli.app import app
from swarmnav.scenario.scenario import parse_scenario

COMMANDS = sorted(c.name or c.callback.__name__ for c in app.registered_commands)


@pytest.fixture(autouse=True)
def wide_plain_terminal(monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    monkeypatch.setenv("NO_COLOR", "1")
    monkeypatch.setenv("TERM", "dumb")


def test_every_command_is_listed():
    assert set(COMMANDS) >= {"run", "check", "export", "view", "sweep", "scenarios"}


@pytest.mark.parametrize("command", COMMANDS)
def test_short_and_long_help_are_the_same(monkeypatch, capsys, command):
    short = run_main(monkeypatch, capsys, command, "-h")
    long = run_main(monkeypatch, capsys, command, "--help")
    assert short[0] == 0 and short == long
    text = short[1]
    assert f"swarmnav {command} [OPTIONS]" in text
    assert "-h" in text and "--help" in text
    # no type placeholders nor braces: the metavariables are words like DIR, N, FILE
    assert not re.search(r"<(bool|str|int|float|path)>", text), text
    assert "{" not in text and "}" not in text, text


@pytest.mark.parametrize(
    ("command", "words"),
    [
        ("run", ("SCENARIO", "--out", "DIR")),
        ("plot", ("RUN_DIR", "png|svg|pdf", "--dpi", " N ")),
        ("export", ("csv|parquet|mcap", "FILE")),
        ("animate", ("WxH", "--fps", "FILE")),
        ("generate", ("--n", " N ", "NAME=LO,HI")),
        ("sweep", ("SWEEP_FILE", "--workers", "ADDRESS")),
        ("scenarios", ("NAME",)),
    ],
)
def test_help_names_real_metavariables(monkeypatch, capsys, command, words):
    _, text, _ = run_main(monkeypatch, capsys, command, "-h")
    for word in words:
        assert word in text, (word, text)


def test_bare_swarmnav_prints_the_help_once(monkeypatch, capsys):
    code, out, err = run_main(monkeypatch, capsys)
    assert code == 0 and err == ""
    assert out.count("Usage: swarmnav [OPTIONS] COMMAND") == 1
    assert out == run_main(monkeypatch, capsys, "-h")[1]


def test_version(monkeypatch, capsys):
    assert run_main(monkeypatch, capsys, "--version") == (
        0,
        f"swarmnav {swarmnav.__version__}\n",
        "",
    )
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", swarmnav.__version__)


@pytest.mark.parametrize("name", swarmnav.builtin_names())
def test_scenarios_name_prints_a_file_that_loads_as_the_builtin(monkeypatch, capsys, name):
    code, text, err = run_main(monkeypatch, capsys, "scenarios", name)
    assert code == 0 and err == ""
    copied = parse_scenario(text, "copy.toml", check_placement=False)
    builtin = swarmnav.load_scenario(name, check_placement=False)
    assert copied.n == builtin.n and copied.duration == builtin.duration
    assert (copied.table == builtin.table).all()


def test_scenarios_unknown_name_is_one_line(monkeypatch, capsys):
    code, out, err = run_main(monkeypatch, capsys, "scenarios", "papr")
    assert code == 2 and out == ""
    assert err == (
        "swarmnav: error: papr: no such built-in scenario (built-ins: "
        + ", ".join(swarmnav.builtin_names())
        + ")\n"
    )
