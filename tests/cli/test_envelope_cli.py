"""``swarmnav envelope`` end to end, as a user runs it: envelope.json against runs made by hand
with ``swarmnav run`` (same scenario, value and seed), the table and figures, resuming,
interrupting, refusing another envelope's folder, and bad input (exit 2, nothing written).

The scenario is tests.helpers.small_scenario (three followers of Table 1, 2 s at dt = 0.01 s),
on reduced axes; at 5 cm of noise some seeds keep every guarantee and some do not."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
from pathlib import Path

import pytest
from helpers import COMMAND, ENV, run_cli, run_main, small_scenario

from swarmnav.cli import envelope as envelope_cli
from swarmnav.studies import envelope as envelope_study
from swarmnav.studies.envelope_result import safe_edge
from swarmnav.studies.store import RESULTS, part_files
from swarmnav.util.toml import dumps

NOISE = [0.0, 0.05, 0.1]
SPEED = [0.5, 1.0]
RATES = [5.0, 100.0]
RUNS = 3


def envelope_args(scenario: Path, out: Path, runs: int = RUNS) -> list[str]:
    return [
        "envelope",
        str(scenario),
        "--out",
        str(out),
        "--runs",
        str(runs),
        "--only",
        "sensing.noise,control.rate,grid",
        "--axis",
        "sensing.noise=" + ",".join(map(str, NOISE)),
        "--axis",
        "control.rate=" + ",".join(map(str, RATES)),
        "--axis",
        "leader.speed_factor=" + ",".join(map(str, SPEED)),
        "--workers",
        "2",
    ]


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("envelope")
    scenario = folder / "small.toml"
    scenario.write_text(dumps(small_scenario()))
    out = folder / "env"
    done = run_cli(*envelope_args(scenario, out), cwd=folder)
    assert done.returncode == 0, done.stderr
    result = json.loads((out / "envelope.json").read_text())
    return {"folder": folder, "scenario": scenario, "out": out, "done": done, "result": result}


def test_envelope_json_has_every_axis_value_and_run(made):
    result = made["result"]
    assert result["scenario"] == str(made["scenario"].resolve())
    assert (result["runs_per_value"], result["duration"]) == (RUNS, 2.0)
    assert len(set(result["seeds"])) == RUNS
    assert (result["control_rate"], result["control_rate_is_default"]) == (50.0, True)
    assert list(result["axes"]) == ["sensing.noise", "control.rate"]
    noise, rate = result["axes"]["sensing.noise"], result["axes"]["control.rate"]
    assert noise["values"] == NOISE and rate["values"] == RATES
    assert noise["set"] == {"simulation.duration": 2.0, "control.rate": 50.0}
    assert rate["set"] == {"simulation.duration": 2.0}
    for axis in (noise, rate):
        assert axis["runs"] == [RUNS] * len(axis["values"])
        assert axis["failed"] == [0] * len(axis["values"])
        for held, fraction, (low, high) in zip(
            axis["held"], axis["held_fraction"], axis["interval"], strict=True
        ):
            assert fraction == held / RUNS
            assert low <= fraction <= high
    assert noise["safe_max"] == safe_edge(NOISE, [h == RUNS for h in noise["held"]], False)
    assert rate["safe_min"] == safe_edge(RATES, [h == RUNS for h in rate["held"]], True)
    assert "safe_max" not in rate


def test_grid_rows_are_noise_and_columns_speed_factor(made):
    grid = made["result"]["grid"]
    assert (grid["noise"], grid["speed_factor"]) == (NOISE, SPEED)
    assert grid["set"] == {"simulation.duration": 2.0, "control.rate": 50.0}
    assert grid["runs"] == [[RUNS] * len(SPEED)] * len(NOISE)
    assert [len(row) for row in grid["held_fraction"]] == [len(SPEED)] * len(NOISE)
    for row, edge in zip(grid["held"], grid["safe_max"], strict=True):
        assert edge == safe_edge(SPEED, [h == RUNS for h in row], False)
    # followers 1-3 of Table 1: h = 2, 2, 2.5 m and V = 0.6, 0.692.., 0.670.. m/s, so the
    # least margin is follower 1's, 2 (1 - f)
    assert grid["theorem1_margin"] == pytest.approx([1.0, 0.0], abs=1e-12)


def hand_run(folder: Path, monkeypatch, capsys, noise: float, seed: int) -> int:
    data = small_scenario()
    data["simulation"]["seed"] = seed
    data["sensing"] = {"noise": noise}
    data["control"] = {"rate": 50.0}
    path = folder / f"hand-{noise:g}-{seed}.toml"
    path.write_text(dumps(data))
    code, _, err = run_main(monkeypatch, capsys, "run", path, "--out", path.with_suffix(""), "-q")
    assert code in (0, 1), err
    return code


def test_held_counts_are_the_hand_runs_that_exit_0(made, tmp_path, monkeypatch, capsys):
    result = made["result"]
    exits = {
        noise: [hand_run(tmp_path, monkeypatch, capsys, noise, s) for s in result["seeds"]]
        for noise in NOISE
    }
    held = result["axes"]["sensing.noise"]["held"]
    assert held == [codes.count(0) for codes in exits.values()]
    all_codes = [c for codes in exits.values() for c in codes]
    assert 0 in all_codes and 1 in all_codes  # both outcomes occur: the test can tell


def test_table_and_rate_are_printed(made):
    out = made["done"].stdout
    assert "sensing.noise [m]" in out and "control.rate [Hz]" in out
    assert "safe_max" in out and "safe_min" in out and "grid: held share" in out
    assert "sensing.noise and the grid ran at control.rate = 50 Hz (swarmnav's default" in out
    assert f"{made['result']['runs_per_value']} runs per value of 2 s" in out
    assert "(33 now, 0 failed, 0 already there)" in out


def test_figures_are_written(made):
    for name in ("held_fraction.png", "noise_speed.png"):
        assert (made["out"] / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(made["out"].rglob("*.tmp"))


def copy_of(made: dict, tmp_path: Path) -> Path:
    out = tmp_path / "env"
    shutil.copytree(made["out"], out)
    return out


def test_a_rerun_resumes_and_runs_nothing_again(made, tmp_path):
    out = copy_of(made, tmp_path)
    (out / "envelope.json").unlink()
    done = run_cli(*envelope_args(made["scenario"], out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "(0 now, 0 failed, 33 already there)" in done.stdout
    assert json.loads((out / "envelope.json").read_text()) == made["result"]


def test_runs_lost_from_one_axis_are_run_again_alone(made, tmp_path):
    out = copy_of(made, tmp_path)
    for part in part_files(out / "sweeps" / "sensing-noise" / RESULTS):
        part.unlink()
    done = run_cli(*envelope_args(made["scenario"], out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "(9 now, 0 failed, 24 already there)" in done.stdout
    assert json.loads((out / "envelope.json").read_text()) == made["result"]


def test_a_dask_cluster_gives_the_same_envelope(made, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        args = envelope_args(made["scenario"], tmp_path / "env")
        done = run_cli(*args, "--scheduler", cluster.scheduler_address, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "env" / "envelope.json").read_text()) == made["result"]


def test_an_interrupted_envelope_exits_130_and_resumes(made, tmp_path):
    out = tmp_path / "env"
    command = [*COMMAND, *envelope_args(made["scenario"], out)]
    process = subprocess.Popen(command, env=ENV, stderr=subprocess.PIPE, text=True)
    first = process.stderr.readline()  # a line per finished axis when stderr is no terminal
    assert first.startswith("swarmnav: envelope sensing.noise: 9 runs"), first
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "run it again to finish" in stderr
    assert not (out / "envelope.json").exists()
    done = run_cli(*envelope_args(made["scenario"], out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "already there" in done.stdout
    assert json.loads((out / "envelope.json").read_text()) == made["result"]


def test_another_envelope_in_the_folder_is_refused_unless_forced(made, tmp_path):
    out = copy_of(made, tmp_path)
    before = (out / "plan.json").read_text()
    done = run_cli(*envelope_args(made["scenario"], out, runs=1), cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "different envelope" in done.stderr
    assert "runs" in done.stderr and "--force" in done.stderr
    assert (out / "plan.json").read_text() == before
    forced = run_cli(*envelope_args(made["scenario"], out, runs=1), "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert json.loads((out / "envelope.json").read_text())["runs_per_value"] == 1
    assert "(11 now, 0 failed, 0 already there)" in forced.stdout


def test_a_folder_of_other_files_is_refused(made, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    done = run_cli(*envelope_args(made["scenario"], out), cwd=tmp_path)
    assert done.returncode == 2
    assert "not a swarmnav envelope" in done.stderr
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["nosuch", "--runs", "1"], "nosuch"),
        (["SCENARIO", "--runs", "0"], "--runs"),
        (["SCENARIO", "--duration", "-1"], "--duration: must be"),
        (["SCENARIO", "--duration", "1e12"], "--duration 1e+12: duration / dt is 1e+14 steps"),
        (["SCENARIO", "--axis", "sensing.nois=0,1"], "did you mean 'sensing.noise'"),
        (["SCENARIO", "--axis", "sensing.noise=a,b"], "the values must be numbers"),
        (["SCENARIO", "--axis", "sensing.noise"], "give NAME=V1,V2,..."),
        (["SCENARIO", "--axis", "control.rate=10,1000"], "--axis control.rate: value 1000"),
        (["SCENARIO", "--only", "noise"], "--only noise: unknown key"),
        (["SCENARIO", "--workers", "10000"], "--workers: at most"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    made, tmp_path, monkeypatch, capsys, args, expected
):
    args = [str(made["scenario"]) if a == "SCENARIO" else a for a in args]
    monkeypatch.chdir(tmp_path)
    code, out, err = run_main(monkeypatch, capsys, "envelope", *args, "--out", tmp_path / "env")
    assert code == 2, err
    assert err.startswith("swarmnav: error:") and err.count("\n") == 1
    assert expected in err
    assert out == ""
    assert list(tmp_path.iterdir()) == []


def test_bad_input_as_a_user_runs_it(tmp_path):
    done = run_cli("envelope", "nosuch", "--out", tmp_path / "env", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.startswith("swarmnav: error: ") and "nosuch" in done.stderr
    assert done.stderr.count("\n") == 1 and done.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_the_default_runs_are_the_library_default():
    assert envelope_cli.DEFAULT_RUNS == envelope_study.DEFAULT_RUNS


def test_default_values_the_scenario_refuses_are_left_out_and_said(tmp_path, monkeypatch, capsys):
    data = small_scenario()
    data["simulation"]["dt"] = 0.02  # 1 / dt = 50 Hz: the default 100 Hz is refused
    scenario = tmp_path / "coarse.toml"
    scenario.write_text(dumps(data))
    out = tmp_path / "env"
    args = ["envelope", scenario, "--out", out, "--runs", "1", "--only", "control.rate"]
    code, stdout, err = run_main(monkeypatch, capsys, *args, "--workers", "1")
    assert code == 0, err
    assert "control.rate: left out 100 (the scenario refuses them)." in stdout
    assert "ran at" not in stdout  # no noise, dropout or grid was run
    result = json.loads((out / "envelope.json").read_text())
    assert result["dropped"] == {"control.rate": [100.0]}
    assert result["axes"]["control.rate"]["values"] == [5.0, 10.0, 20.0, 50.0]
