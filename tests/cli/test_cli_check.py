"""``swarmnav check`` and ``run`` on scenarios outside the guarantees: Theorem 4 per follower,
reachability, both leader bounds, ``max_stable_dt`` and its warning, the refusal and
``allow_unsafe``."""

from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from helpers import changed, run_cli

from swarmnav.scenario.scenario import scenario_dict
from swarmnav.util.toml import dumps as to_toml

EXAMPLES = Path(__file__).parents[2] / "examples"
C = math.sqrt(5) * (2 + math.sqrt(3))


def _variant(tmp: Path, name: str, example: str, **edits: Any) -> Path:
    data, _ = scenario_dict(EXAMPLES / example)
    for path, value in edits.items():
        data = changed(data, tuple(path.split(".")), value)
    out = tmp / f"{name}.toml"
    out.write_text(to_toml(data))
    return out


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    tmp = tmp_path_factory.mktemp("check")
    t4 = "theorem4_counterexample.toml"
    un = "unreachable_followers.toml"
    files = {
        "t4_unsafe": EXAMPLES / t4,
        "t4_refused": _variant(tmp, "t4_refused", t4, allow_unsafe=False),
        "t4_corrected": _variant(
            tmp, "t4c", t4, allow_unsafe=False, **{"method.gains": "corrected"}
        ),
        "un_unsafe": EXAMPLES / un,
        "un_refused": _variant(tmp, "un_refused", un, allow_unsafe=False),
        "coarse": _variant(tmp, "coarse", un, **{"simulation.dt": 3.5, "simulation.duration": 7.0}),
    }
    jobs = {f"check {k}": ("check", v, "--json") for k, v in files.items()}
    jobs.update({f"run {k}": ("run", v, "--out", tmp / k, "--quiet") for k, v in files.items()})
    with ThreadPoolExecutor(4) as pool:
        done = dict(zip(jobs, pool.map(lambda a: run_cli(*a), jobs.values()), strict=True))
    done["out"] = tmp
    return done


def _json(proc) -> dict[str, Any]:
    return json.loads(proc.stdout)


def test_check_reports_theorem4_per_follower(results):
    summary = _json(results["check t4_unsafe"])
    (entry,) = summary["followers"]
    # x = 40, V = U = 1, A = 2.1: V^2 g(x) / (A (rho'' - rho''')) with g(x) = x^2/sqrt(x^2 - 1)
    assert entry["theorem4"]["holds"] is False
    assert entry["theorem4"]["sup_accel_ratio"] == pytest.approx(1600 / math.sqrt(1599) / 8.4)
    assert summary["guarantees_apply"] is False
    assert results["check t4_unsafe"].returncode == 0  # allow_unsafe: run would accept it
    corrected = _json(results["check t4_corrected"])
    assert corrected["followers"][0]["theorem4"]["holds"] is True
    assert corrected["followers"][0]["theorem4"]["sup_accel_ratio"] == pytest.approx(1.0)
    assert corrected["guarantees_apply"] is True


def test_check_prints_the_leader_bound_under_both_gains(results):
    for key in ("check t4_unsafe", "check t4_corrected"):
        bounds = _json(results[key])["leader_speed_bounds"]
        assert bounds["paper"] == pytest.approx(1.0)
        assert bounds["corrected"] == pytest.approx(math.sqrt(2.1 * 4.0 * math.sqrt(1599) / 1600))
    assert _json(results["check t4_corrected"])["leader_speed_bound"] == pytest.approx(0.458186)


def test_check_reports_unreachable_followers(results):
    summary = _json(results["check un_unsafe"])
    assert summary["assumption1"]["ok"] is True
    assert summary["assumption1"]["reachable"] is False
    assert summary["assumption1"]["unreachable"] == [2, 3]
    assert all(f["theorem4"]["holds"] for f in summary["followers"])


def test_max_stable_dt_against_an_independent_computation(results):
    # Table 1's first row: h = 2, V = min(0.6, sqrt(2 * 2 / c)) = 0.6, a = a' = V / 2 = 0.3
    summary = _json(results["check un_unsafe"])
    assert min(0.6, math.sqrt(2 * 2 / C)) == 0.6
    assert summary["max_stable_dt"] == pytest.approx(1 / 0.3)
    # the counterexample: h = 4, V = 1, a = 1 / 4, a' = 1 / 4.0
    assert _json(results["check t4_unsafe"])["max_stable_dt"] == pytest.approx(4.0)


def test_dt_above_max_stable_dt_warns_and_still_runs(results):
    for key in ("check coarse", "run coarse"):
        lines = [line for line in results[key].stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and "max_stable_dt" in lines[0], results[key].stderr
    assert (results["out"] / "coarse" / "report.json").is_file()
    assert "warning" not in results["check un_unsafe"].stderr


@pytest.mark.parametrize(
    ("key", "names"),
    [("t4_refused", "follower 1: Theorem 4"), ("un_refused", "followers 2, 3: cannot be reached")],
)
def test_unsafe_scenarios_refused_naming_followers_and_reason(results, key, names):
    for command in ("check", "run"):
        proc = results[f"{command} {key}"]
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and names in lines[0] and "Traceback" not in proc.stderr
    assert not (results["out"] / key).exists() or not any((results["out"] / key).iterdir())


def test_allow_unsafe_runs_without_the_guarantees(results):
    for key, broken in (("t4_unsafe", "acceleration"), ("un_unsafe", "connectivity")):
        assert results[f"run {key}"].returncode == 1, results[f"run {key}"].stderr
        report = json.loads((results["out"] / key / "report.json").read_text())
        assert report["guarantees_apply"] is False
        assert report["guarantees"][broken]["held"] is False
    report = json.loads((results["out"] / "un_unsafe" / "report.json").read_text())
    assert report["first_disconnection_time"] == pytest.approx(1.667)


def test_corrected_gains_run_holds(results):
    assert results["run t4_corrected"].returncode == 0, results["run t4_corrected"].stderr
    report = json.loads((results["out"] / "t4_corrected" / "report.json").read_text())
    assert report["gains"] == "corrected"
    assert report["guarantees_apply"] is True
    assert all(entry["held"] for entry in report["guarantees"].values())


def test_a_swarm_tables_bad_placement_is_named_by_the_table(tmp_path):
    # the leader inside follower 1's inner sphere: check and run both name the table
    from helpers import run_cli as cli
    from helpers import table_1_row as row

    header = ",".join([*row(1), "x", "y", "z"])
    cells = [",".join(str(v) for v in [*row(1).values(), 1.0, 0.0, 0.0])]
    cells.append(",".join(str(v) for v in [*row(2).values(), 5.0, 0.0, 0.0]))
    (tmp_path / "swarm.csv").write_text("\n".join([header, *cells]) + "\n")
    (tmp_path / "fleet.toml").write_text(
        "[simulation]\ndt = 0.01\nduration = 1.0\n[leader]\nposition = [0.0, 0.0, 0.0]\n"
        "segments = [{ until = 1.0, direction = [1.0, 0.0, 0.0] }]\n"
        '[followers]\nfile = "swarm.csv"\n'
    )
    for command in ("check", "run"):
        args = [command, tmp_path / "fleet.toml"] + (
            ["--out", tmp_path / "out"] * (command == "run")
        )
        done = cli(*args)
        assert done.returncode == 2, done.stderr
        line = done.stderr.strip().splitlines()[-1]
        assert line.startswith(f"swarmnav: error: {tmp_path / 'swarm.csv'}: followers:"), line
        assert "Assumption 1 violated: follower 1: the leader is within its inner_radius" in line
    assert not (tmp_path / "out").exists()


def test_a_swarm_table_outside_the_guarantees_is_named_in_the_refusal(tmp_path):
    """Theorem 4 fails for follower 1 of a swarm table (min_radius far below inner_radius):
    check and run name the table, where the fault is, not the scenario file."""
    from swarmnav.scenario.swarm_table import random_swarm, write_swarm

    table = random_swarm(4, seed=1)
    table.loc[0, "min_radius"] = table.loc[0, "inner_radius"] * 1e-3
    write_swarm(table, tmp_path / "swarm.csv")
    data, _ = scenario_dict("paper")
    data["followers"] = {"file": "swarm.csv"}
    data["leader"].pop("speed", None)
    (tmp_path / "fleet.toml").write_text(to_toml(data))
    for command in (["check"], ["run", "--out", "out"]):
        proc = run_cli(*command[:1], "fleet.toml", *command[1:], cwd=tmp_path)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert "swarm.csv: followers: outside the guarantees: follower 1: Theorem 4" in lines[0]
    assert not (tmp_path / "out").exists()
