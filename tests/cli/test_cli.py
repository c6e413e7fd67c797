"""The ``swarmnav`` command line, run as a real process (``python -m swarmnav``).

Exit status: 0 every guarantee held, 1 a guarantee broke, 2 bad input. Bad input gives exactly
one line on stderr naming the file, the field and the rule, no traceback, and writes nothing.
Independent commands of a group run in parallel to keep the file fast.
"""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import DELETE, SMALL_BOUND, changed, run_cli, small_scenario

import swarmnav
from swarmnav.util.toml import dumps as to_toml

TIMEOUT = 600  # the first run may compile the engine

FIGURES = ("fig5a", "fig5b", "fig5c", "fig5d", "fig5e", "fig6", "fig7")
FRAME_ARRAYS = ("positions", "velocities", "distances", "theta", "accel_peak_ratio")
FOLLOWER_REPORT_KEYS = {
    "number",
    "target",
    "t_select",
    "max_distance_ratio",
    "min_distance",
    "max_speed_ratio",
    "max_accel_ratio",
}

BASE = small_scenario()
BOUND = SMALL_BOUND

_DELETE = DELETE


def scenario(*changes: tuple[tuple[Any, ...], Any]) -> dict[str, Any]:
    """``BASE`` with each ``(path, value)`` set (``_DELETE`` removes the key)."""
    data = BASE
    for path, value in changes:
        data = changed(data, path, value)
    return copy.deepcopy(data)


def write(path: Path, data: dict[str, Any] | str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(data if isinstance(data, str) else to_toml(data))
    return path


def swarmnav_cli(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return run_cli(*args, cwd=cwd, timeout=TIMEOUT)


def run_all(commands: dict[str, list[str | Path]]) -> dict[str, subprocess.CompletedProcess[str]]:
    """Run every command at once; results by name."""
    with ThreadPoolExecutor(max_workers=max(2, min(len(commands), os.cpu_count() or 2))) as pool:
        futures = {name: pool.submit(swarmnav_cli, *args) for name, args in commands.items()}
        return {name: future.result() for name, future in futures.items()}


def assert_one_line_error(proc: subprocess.CompletedProcess[str], *names: str) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for name in names:
        assert name in lines[0], (name, lines[0])
    return lines[0]


# --- simulated runs ------------------------------------------------------------------------


def paper_text(duration: float) -> str:
    text = (resources.files("swarmnav.scenario") / "builtin" / "paper.toml").read_text()
    assert "duration = 200.0" in text
    return text.replace("duration = 200.0", f"duration = {duration}")


@pytest.fixture(scope="module")
def sims(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The simulated runs of this file, run in parallel: name -> (process, out folder)."""
    root = tmp_path_factory.mktemp("sims")
    unsafe = scenario((("leader", "speed"), 0.7), (("simulation", "allow_unsafe"), True))
    # three times the bound, then a reversal through the swarm: targets are lost
    broken = scenario(
        (("leader", "speed"), 3 * BOUND),
        (("simulation", "duration"), 20.0),
        (
            ("leader", "segments"),
            [
                {"until": 10.0, "direction": [1.0, 0.0, 0.0]},
                {"until": 20.0, "direction": [-1.0, 0.0, 0.0]},
            ],
        ),
    )
    broken["allow_unsafe"] = True
    files = {
        "paper": write(root / "paper_short.toml", paper_text(20.0)),
        "quiet": write(root / "quiet.toml", BASE),
        "unsafe": write(root / "unsafe.toml", unsafe),
        "broken": write(root / "broken.toml", broken),
    }
    outs = {name: root / f"out_{name}" for name in files}
    commands: dict[str, list[str | Path]] = {
        name: ["run", path, "--out", outs[name]] for name, path in files.items()
    }
    commands["quiet"].append("--quiet")
    procs = run_all(commands)
    return {name: (procs[name], outs[name]) for name in files}


def load_report(out: Path) -> dict[str, Any]:
    return json.loads((out / "report.json").read_text())


def test_run_paper_short_exits_0(sims: dict[str, Any]) -> None:
    proc, _ = sims["paper"]
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "held" in proc.stdout  # the summary


def test_run_writes_every_file_and_no_leftovers(sims: dict[str, Any]) -> None:
    _, out = sims["paper"]
    names = sorted(p.name for p in out.iterdir())
    assert "report.json" in names
    assert "trajectory.npz" in names
    for prefix in FIGURES:
        pngs = [n for n in names if n.startswith(prefix) and n.endswith(".png")]
        assert len(pngs) == 1, (prefix, names)
        assert (out / pngs[0]).read_bytes().startswith(b"\x89PNG")
    assert not [n for n in names if n.startswith(".")], names
    assert len(names) == len(FIGURES) + 2, names


def test_report_json(sims: dict[str, Any]) -> None:
    _, out = sims["paper"]
    report = load_report(out)
    assert report["leader_speed_bound"] == pytest.approx(0.6, abs=5e-5)
    assert report["leader_speed"] == pytest.approx(report["leader_speed_bound"])
    assert report["guarantees_apply"] is True
    assert report["dt"] == 0.001
    assert report["duration"] == 20.0
    assert report["steps"] == 20_000
    assert report["connected_always"] is True
    assert report["first_disconnection_time"] is None
    for name in ("distance", "speed", "acceleration"):
        entry = report["guarantees"][name]
        assert entry["held"] is True, (name, entry)
        assert "first_violation" in entry and entry["first_violation"] is None
    followers = report["followers"]
    assert len(followers) == 10
    for number, entry in enumerate(followers, start=1):
        assert set(entry) >= FOLLOWER_REPORT_KEYS, entry
        assert entry["number"] == number
        assert entry["target"] in ("leader", None, *range(1, 11))
        assert entry["target"] != number
        if entry["target"] is None:
            assert entry["t_select"] is None
        else:
            assert 0.0 < entry["t_select"] <= 20.0
            assert 0.0 < entry["max_distance_ratio"] <= 1.0
            assert entry["min_distance"] >= swarmnav.load_scenario("paper").followers[
                number - 1
            ].min_radius * (1 - 1e-9)
        assert 0.0 <= entry["max_speed_ratio"] <= 1.0
        assert 0.0 <= entry["max_accel_ratio"] <= 1.0
    # the leader meets somebody's sphere within 20 s
    assert any(entry["target"] == "leader" for entry in followers)


def test_trajectory_npz(sims: dict[str, Any]) -> None:
    _, out = sims["paper"]
    report = load_report(out)
    with np.load(out / "trajectory.npz") as data:
        arrays = {name: data[name] for name in data.files}
    times = arrays["times"]
    n_frames = len(times)
    assert n_frames == 20_000 // 100 + 1  # every record_every steps, and the end
    assert times[0] == 0.0
    assert times[-1] == pytest.approx(20.0)
    assert np.all(np.diff(times) > 0)
    assert arrays["positions"].shape == (n_frames, 11, 3)
    assert arrays["velocities"].shape == (n_frames, 11, 3)
    for name in ("distances", "theta", "accel_peak_ratio"):
        assert arrays[name].shape == (n_frames, 11), name
    assert arrays["targets"].shape == (11,)
    assert arrays["t_select"].shape == (11,)
    assert arrays["parameters"].shape == (10, 8)
    assert arrays["gains"].shape == (10, 5)
    assert arrays["initial_positions"].shape == (11, 3)
    np.testing.assert_allclose(arrays["positions"][0], arrays["initial_positions"])
    np.testing.assert_allclose(arrays["positions"][0], swarmnav.load_scenario("paper").positions)
    # the leader goes along +x at 0.6 m/s for the first 20 s
    np.testing.assert_allclose(arrays["positions"][-1, 0], [12.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(arrays["velocities"][1:-1, 0], [[0.6, 0.0, 0.0]] * (n_frames - 2))
    # the targets agree with the report
    targets = [None if t < 0 else ("leader" if t == 0 else int(t)) for t in arrays["targets"][1:]]
    assert targets == [entry["target"] for entry in report["followers"]]
    assert float(arrays["leader_speed_bound"]) == pytest.approx(report["leader_speed_bound"])
    assert float(arrays["dt"]) == report["dt"]


def test_quiet_prints_nothing(sims: dict[str, Any]) -> None:
    proc, out = sims["quiet"]
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""
    assert (out / "report.json").is_file()
    assert (out / "trajectory.npz").is_file()
    assert load_report(out)["n_followers"] == 3


def test_unsafe_leader_runs_without_guarantees(sims: dict[str, Any]) -> None:
    proc, out = sims["unsafe"]
    # outside the bound nothing is promised, but this short run keeps every bound (exit 0)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    report = load_report(out)
    assert report["guarantees_apply"] is False
    assert report["leader_speed"] == pytest.approx(0.7)
    assert report["leader_speed_bound"] == pytest.approx(BOUND)
    assert "do not apply" in proc.stdout


def test_broken_guarantee_exits_1_and_is_named(sims: dict[str, Any]) -> None:
    proc, out = sims["broken"]
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    report = load_report(out)
    assert report["guarantees_apply"] is False
    broken = {name: g for name, g in report["guarantees"].items() if not g["held"]}
    assert broken, report["guarantees"]
    for name in broken.keys() & {"distance", "speed", "acceleration"}:
        violation = broken[name]["first_violation"]
        assert 0.0 < violation["time"] <= 20.0, violation
        assert violation["follower"] in (1, 2, 3), violation
    # the leader runs away at three times the bound: some follower loses its target
    assert not report["guarantees"]["distance"]["held"]
    distance = report["guarantees"]["distance"]["first_violation"]
    assert "limit" in distance and "distance" in distance
    assert "broke" in proc.stdout
    if not report["connected_always"]:
        assert 0.0 < report["first_disconnection_time"] <= 20.0


# --- check, scenarios, help ----------------------------------------------------------------


@pytest.fixture(scope="module")
def checks(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("checks")
    bad_placement = scenario((("followers", 2, "position"), [0.5, 0.0, 0.0]))
    files = {
        "good": write(root / "good.toml", BASE),
        "placement": write(root / "placement.toml", bad_placement),
    }
    return run_all(
        {
            "json": ["check", files["good"], "--json"],
            "text": ["check", files["good"]],
            "paper": ["check", "paper", "--json"],
            "placement_json": ["check", files["placement"], "--json"],
            "placement_text": ["check", files["placement"]],
            "bad_k": ["check", write(root / "bad_k.toml", scenario((("followers", 1, "k"), 2.0)))],
            "scenarios": ["scenarios"],
            "help": ["--help"],
            "run_help": ["run", "--help"],
            "check_help": ["check", "--help"],
            "scenarios_help": ["scenarios", "--help"],
            "run_without_out": ["run", files["good"]],
        }
    ) | {"files": files}


def test_check_json(checks: dict[str, Any]) -> None:
    proc = checks["json"]
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["leader_speed_bound"] == pytest.approx(BOUND)
    followers = summary["followers"]
    assert len(followers) == 3
    for number, (entry, table) in enumerate(zip(followers, BASE["followers"], strict=True), 1):
        gains = swarmnav.Follower(**{k: v for k, v in table.items() if k != "position"}).gains
        assert entry["number"] == number
        for key in ("h", "V", "a", "a_inner", "l"):
            assert entry[key] == pytest.approx(getattr(gains, key)), key
    assert summary["assumption1"] == {
        "ok": True,
        "problems": [],
        "reachable": True,
        "unreachable": [],
    }


def test_check_text(checks: dict[str, Any]) -> None:
    proc = checks["text"]
    assert proc.returncode == 0, proc.stderr
    assert "Assumption 1" in proc.stdout
    assert "0.6" in proc.stdout


def test_check_paper(checks: dict[str, Any]) -> None:
    proc = checks["paper"]
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["leader_speed_bound"] == pytest.approx(0.6, abs=5e-5)
    assert len(summary["followers"]) == 10
    assert summary["assumption1"]["ok"] is True


def test_check_lists_assumption1_problems(checks: dict[str, Any]) -> None:
    proc = checks["placement_json"]
    path = str(checks["files"]["placement"])
    assert_one_line_error(proc, path, "followers", "Assumption 1")
    summary = json.loads(proc.stdout)
    assert summary["assumption1"]["ok"] is False
    assert any("follower 3" in p for p in summary["assumption1"]["problems"])
    text = checks["placement_text"]
    assert_one_line_error(text, path, "Assumption 1")
    assert "follower 3" in text.stdout


def test_check_bad_parameter(checks: dict[str, Any]) -> None:
    line = assert_one_line_error(checks["bad_k"], "bad_k.toml", "follower 2", "k")
    assert "|k| <= 1" in line
    assert checks["bad_k"].stdout == ""


def test_scenarios_lists_paper(checks: dict[str, Any]) -> None:
    proc = checks["scenarios"]
    assert proc.returncode == 0, proc.stderr
    names = [line.split()[0] for line in proc.stdout.splitlines() if line.strip()]
    assert "paper" in names
    assert set(swarmnav.builtin_names()) == set(names)


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("help", ("run", "check", "scenarios", "--help")),
        ("run_help", ("--out", "--quiet", "SCENARIO")),
        ("check_help", ("--json", "SCENARIO")),
        ("scenarios_help", ("built-in",)),
    ],
)
def test_help(checks: dict[str, Any], name: str, expected: tuple[str, ...]) -> None:
    proc = checks[name]
    assert proc.returncode == 0, proc.stderr
    for word in expected:
        assert word in proc.stdout, (word, proc.stdout)


def test_run_without_out_is_a_usage_error(checks: dict[str, Any]) -> None:
    proc = checks["run_without_out"]
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "--out" in proc.stderr


# --- bad input through run -----------------------------------------------------------------

# (id, changes to BASE, field named in the message)
BAD_RUNS: list[tuple[str, list[tuple[tuple[Any, ...], Any]], str]] = [
    ("dt_zero", [(("simulation", "dt"), 0.0)], "simulation.dt"),
    ("duration_zero", [(("simulation", "duration"), 0.0)], "simulation.duration"),
    ("dt_nan", [(("simulation", "dt"), math.nan)], "simulation.dt"),
    ("duration_inf", [(("simulation", "duration"), math.inf)], "simulation.duration"),
    ("dt_string", [(("simulation", "dt"), "fast")], "simulation.dt"),
    ("dt_missing", [(("simulation", "dt"), _DELETE)], "simulation.dt"),
    ("unknown_key", [(("simulation", "colour"), "red")], "simulation.colour"),
    ("unknown_follower_key", [(("followers", 1, "radius"), 1.0)], "follower 2: radius"),
    ("follower_key_missing", [(("followers", 2, "k"), _DELETE)], "follower 3: k"),
    ("follower_nan", [(("followers", 0, "max_accel"), math.nan)], "follower 1: max_accel"),
    ("radius_order", [(("followers", 1, "inner_radius"), 4.5)], "follower 2: inner_radius"),
    ("k_too_big", [(("followers", 2, "k"), 1.5)], "follower 3: k"),
    ("sigma_too_big", [(("followers", 0, "sigma"), -2.0)], "follower 1: sigma"),
    ("leader_too_fast", [(("leader", "speed"), 0.7)], "leader.speed"),
    ("until_decreasing", [(("leader", "segments", 1, "until"), 0.5)], "leader.segments[2].until"),
    ("assumption1", [(("followers", 2, "position"), [0.5, 0.0, 0.0])], "Assumption 1"),
    ("partial_positions", [(("followers", 1, "position"), _DELETE)], "follower 2: position"),
    ("position_short", [(("followers", 0, "position"), [1.0, 2.0])], "follower 1: position"),
]
# (id, file contents, text named in the message)
BAD_TEXTS = [
    ("not_toml", "this is = = not [toml", "not valid TOML"),
    ("empty", "", "simulation"),
]


@pytest.fixture(scope="module")
def bad(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Every bad-input run, in parallel: name -> (process, scenario path, out folder)."""
    root = tmp_path_factory.mktemp("bad")
    cases: dict[str, tuple[Path, Path]] = {}
    for name, changes, _ in BAD_RUNS:
        cases[name] = (write(root / name / f"{name}.toml", scenario(*changes)), root / name / "out")
    for name, text, _ in BAD_TEXTS:
        cases[name] = (write(root / name / f"{name}.toml", text), root / name / "out")
    binary = root / "binary" / "binary.toml"
    binary.parent.mkdir()
    binary.write_bytes(b"\xff\xfe\x00\x01[simulation]")
    cases["binary"] = (binary, root / "binary" / "out")
    cases["missing_file"] = (root / "missing" / "nowhere.toml", root / "missing" / "out")
    # an existing empty --out folder must stay empty
    empty_out = root / "empty_out" / "out"
    empty_out.mkdir(parents=True)
    cases["into_empty_folder"] = (
        write(root / "empty_out" / "k.toml", scenario((("followers", 0, "k"), 9.0))),
        empty_out,
    )
    # a file where --out should be
    in_the_way = root / "file_out" / "out"
    write(in_the_way, "keep me")
    cases["out_is_a_file"] = (write(root / "file_out" / "good.toml", BASE), in_the_way)
    # a key whose name holds a newline (quoted TOML key)
    cases["newline_key"] = (
        write(root / "newline" / "newline.toml", to_toml(BASE) + '\n"x\\ny" = 1\n'),
        root / "newline" / "out",
    )
    # no waypoints at all
    no_waypoints = scenario((("leader", "segments"), _DELETE), (("leader", "waypoints"), []))
    cases["empty_waypoints"] = (
        write(root / "waypoints" / "waypoints.toml", no_waypoints),
        root / "waypoints" / "out",
    )
    procs = run_all({name: ["run", path, "--out", out] for name, (path, out) in cases.items()})
    return {name: (procs[name], *cases[name]) for name in cases}


def assert_nothing_written(out: Path) -> None:
    assert not out.exists() or (out.is_dir() and not any(out.iterdir())), list(out.iterdir())


@pytest.mark.parametrize(
    ("name", "field"),
    [(c[0], c[2]) for c in BAD_RUNS + BAD_TEXTS],
    ids=[c[0] for c in BAD_RUNS] + [c[0] for c in BAD_TEXTS],
)
def test_bad_input_exits_2_with_one_line(bad: dict[str, Any], name: str, field: str) -> None:
    proc, path, out = bad[name]
    assert_one_line_error(proc, str(path), field)
    assert proc.stdout == ""
    assert not out.exists()


def test_leader_too_fast_message(bad: dict[str, Any]) -> None:
    line = assert_one_line_error(bad["leader_too_fast"][0], "leader.speed")
    assert "allow_unsafe" in line


def test_bad_follower_message_has_rule(bad: dict[str, Any]) -> None:
    assert "|k| <= 1" in bad["k_too_big"][0].stderr
    assert "|sigma| <= 1" in bad["sigma_too_big"][0].stderr
    assert "smaller than outer_radius" in bad["radius_order"][0].stderr
    assert "finite" in bad["dt_nan"][0].stderr
    assert "unknown key" in bad["unknown_key"][0].stderr


def test_unreadable_file(bad: dict[str, Any]) -> None:
    proc, path, out = bad["binary"]
    assert_one_line_error(proc, str(path))
    assert not out.exists()


def test_missing_file(bad: dict[str, Any]) -> None:
    proc, path, out = bad["missing_file"]
    line = assert_one_line_error(proc, str(path))
    assert "no such file" in line
    assert not out.exists()


def test_bad_input_leaves_existing_out_folder_empty(bad: dict[str, Any]) -> None:
    proc, path, out = bad["into_empty_folder"]
    assert_one_line_error(proc, str(path), "follower 1: k")
    assert out.is_dir()
    assert_nothing_written(out)


def test_out_is_a_file(bad: dict[str, Any]) -> None:
    proc, _, out = bad["out_is_a_file"]
    assert_one_line_error(proc, str(out), "--out")
    assert out.read_text() == "keep me"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


def test_key_with_newline_is_still_one_line(bad: dict[str, Any]) -> None:
    proc, path, out = bad["newline_key"]
    assert_one_line_error(proc, str(path), "unknown key")
    assert not out.exists()


def test_empty_waypoints_are_refused(bad: dict[str, Any]) -> None:
    """``waypoints = []`` would leave the leader standing still: bad input."""
    proc, path, out = bad["empty_waypoints"]
    line = assert_one_line_error(proc, str(path), "leader.waypoints")
    assert line.endswith("leader.waypoints: must have at least 1 item (got [])")
    assert not out.exists()


@pytest.mark.parametrize(
    "args, expected",
    [
        (["run"], "Missing argument"),
        (["run", "paper"], "Missing option '--out'"),
        (["frob"], "No such command"),
        (["check", "paper", "--jsn"], "No such option"),
    ],
)
def test_usage_errors_are_one_line_with_exit_2(args: list[str], expected: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "swarmnav", *args], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0] and "--help" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
