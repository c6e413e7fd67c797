"""Sweep files: the schema, axis expansion, run ids and seeds, and each run's scenario.

Bad sweep files are rejected like bad scenarios: exit status 2 and exactly one line on stderr
naming the file and the field.
"""

from __future__ import annotations

import math
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from helpers import COMMAND, ENV

from swarmnav.scenario.generators import random_leader_segments
from swarmnav.scenario.scenario import load_scenario
from swarmnav.studies.sweep import Sweep, load_sweep_file, run_id
from swarmnav.studies.sweep_file import sweep_from_dict
from swarmnav.util.errors import ScenarioError

ISSUE_EXAMPLE = """
base = "paper"
seed = 1
repeats = 4
[set]
"simulation.duration" = 30.0
[axes]
"leader.speed_factor" = [0.5, 1.0, 1.5, 2.0]
"followers.*.sigma" = { range = [-1.0, 1.0], num = 5 }
"""


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def sweep_of(data: dict, base: str = "paper") -> Sweep:
    from swarmnav.scenario.scenario import scenario_dict

    raw, source = scenario_dict(base)
    return Sweep(sweep_from_dict({"base": base, **data}, "test.toml"), raw, source)


def test_the_issue_example_gives_the_cartesian_product(tmp_path):
    sweep = load_sweep_file(write(tmp_path, ISSUE_EXAMPLE))
    assert sweep.spec.axes["followers.*.sigma"] == [-1.0, -0.5, 0.0, 0.5, 1.0]
    runs = sweep.runs()
    assert len(runs) == 4 * 5 * 4
    assert len({r.run_id for r in runs}) == len(runs)
    assert runs[0].params == {"leader.speed_factor": 0.5, "followers.*.sigma": -1.0}
    assert runs[4].params == {"leader.speed_factor": 0.5, "followers.*.sigma": -0.5}
    assert [r.repeat for r in runs[:4]] == [0, 1, 2, 3]


def test_range_step_log_and_drawn_axes():
    spec = sweep_from_dict(
        {
            "base": "paper",
            "axes": {
                "simulation.dt": {"range": [0.001, 0.002], "step": 0.00025},
                "followers.*.k": {"range": [0.1, 1.0], "num": 2, "log": True},
                "followers.*.sigma": {"uniform": [-1.0, 1.0], "num": 3},
            },
        }
    )
    assert spec.axes["simulation.dt"] == pytest.approx([0.001, 0.00125, 0.0015, 0.00175, 0.002])
    assert spec.axes["followers.*.k"] == pytest.approx([0.1, 1.0])
    drawn = spec.axes["followers.*.sigma"]
    assert drawn == sorted(drawn) and all(-1.0 <= v <= 1.0 for v in drawn)
    again = sweep_from_dict(
        {"base": "paper", "axes": {"followers.*.sigma": {"uniform": [-1, 1], "num": 3}}}
    )
    assert again.axes["followers.*.sigma"] == drawn  # drawn from the master seed


def test_run_ids_are_stable_and_seeds_depend_on_point_and_repeat_only():
    sweep = sweep_of({"seed": 3, "repeats": 2, "axes": {"leader.speed_factor": [0.5, 1.0]}})
    runs = sweep.runs()
    assert [r.run_id for r in runs] == ["p000-r0", "p000-r1", "p001-r0", "p001-r1"]
    assert [r.run_id for r in sweep_of({"repeats": 2}).runs()] == ["p000-r0", "p000-r1"]
    seeds = [sweep.seeds(r) for r in runs]
    assert len({s.simulation for s in seeds}) == 4
    assert seeds == [sweep.seeds(r) for r in reversed(runs)][::-1]  # order does not matter
    paired = sweep_of(
        {"seed": 3, "repeats": 2, "paired": True, "axes": {"leader.speed_factor": [0.5, 1.0]}}
    )
    p = paired.runs()
    assert paired.seeds(p[0]) == paired.seeds(p[2]) != paired.seeds(p[1])


def test_run_ids_are_readable_padded_and_never_a_prefix_of_another():
    assert run_id(3, 1, 10, 2) == "p003-r1"
    assert run_id(1234, 7, 2000, 11) == "p1234-r07"
    ids = [run_id(p, r, 1200, 12) for p in range(1200) for r in range(12)]
    assert ids == sorted(ids) and len(set(ids)) == len(ids)
    assert len({len(i) for i in ids}) == 1  # one width: no id is a prefix of another


def test_speed_factor_sets_the_speed_from_the_bound_and_allows_unsafe_above_one():
    sweep = sweep_of({"axes": {"leader.speed_factor": [0.5, 2.0]}})
    slow, fast = (sweep.scenario(r) for r in sweep.runs())
    bound = load_scenario("paper").leader_speed_bound
    assert slow.leader_speed == pytest.approx(0.5 * bound) and not slow.unsafe
    assert fast.leader_speed == pytest.approx(2.0 * bound) and fast.unsafe


def test_wildcard_and_indexed_follower_paths():
    sweep = sweep_of({"set": {"followers.*.sigma": 0.25, "followers.3.k": -0.125}})
    scenario = sweep.scenario(sweep.runs()[0])
    assert all(f.sigma == 0.25 for f in scenario.followers)
    assert [f.k for f in scenario.followers][2] == -0.125
    assert [f.k for f in scenario.followers][:2] == [0.7, -0.9]  # Table 1


def test_run_seed_replaces_the_scenario_seed_unless_set():
    sweep = sweep_of({"repeats": 2})
    a, b = (sweep.scenario(r).seed for r in sweep.runs())
    assert a != b
    fixed = sweep_of({"repeats": 2, "set": {"simulation.seed": 7}})
    assert {fixed.scenario(r).seed for r in fixed.runs()} == {7}


def test_random_swarm_and_leader_path_generators():
    sweep = sweep_of(
        {
            "seed": 5,
            "repeats": 3,
            "set": {"simulation.duration": 12.0},
            "swarm": {"n": 6, "sigma": 0.5, "max_speed": [0.5, 0.9]},
            "leader_path": {"turns": 2, "sharpness": 0.75},
            "axes": {"leader.speed_factor": [1.0]},
        }
    )
    scenarios = [sweep.scenario(r) for r in sweep.runs()]
    assert all(s.n == 6 and all(f.sigma == 0.5 for f in s.followers) for s in scenarios)
    assert all(0.5 <= f.max_speed <= 0.9 for s in scenarios for f in s.followers)
    assert len({s.positions.tobytes() for s in scenarios}) == 3  # independent per repeat
    for s in scenarios:
        assert s.leader.until.tolist() == [4.0, 8.0, 12.0]
        assert s.leader_speed == pytest.approx(s.leader_speed_bound)
    again = [sweep.scenario(r) for r in sweep.runs()]
    assert all(a == b for a, b in zip(scenarios, again, strict=True))


@pytest.mark.parametrize("sharpness", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("planar", [False, True])
def test_leader_path_turns_by_sharpness_times_180_degrees(sharpness, planar):
    segments = random_leader_segments(4, sharpness, 2.5, seed=11, planar=planar)
    headings = np.array([s["direction"] for s in segments])
    assert np.allclose(np.linalg.norm(headings, axis=1), 1.0)
    cosines = np.sum(headings[1:] * headings[:-1], axis=1)
    assert np.allclose(cosines, math.cos(math.pi * sharpness), atol=1e-12)
    if planar:
        assert np.all(headings[:, 2] == 0.0)
    assert [s["until"] for s in segments] == [2.5, 5.0, 7.5, 10.0, 12.5]


def test_a_bad_point_raises_a_scenario_error_naming_the_field():
    sweep = sweep_of({"axes": {"followers.*.sigma": [0.5, 2.0]}})
    good, bad = sweep.runs()
    sweep.scenario(good)
    with pytest.raises(ScenarioError, match="sigma"):
        sweep.scenario(bad)


BAD_FILES = {
    "not TOML": ("base = ", ""),
    "unknown top-level key": ('base = "paper"\nrepeat = 3\n', "did you mean 'repeats'"),
    "unknown scenario path": (
        'base = "paper"\n[axes]\n"followers.*.sigm" = [0.5]\n',
        "axes.\"followers.*.sigm\": unknown key (did you mean 'sigma'?)",
    ),
    "range without num": (
        'base = "paper"\n[axes]\n"followers.*.sigma" = { range = [0.0, 1.0] }\n',
        "exactly one of 'num' or 'step'",
    ),
    "drawn axis without num": (
        'base = "paper"\n[axes]\n"followers.*.sigma" = { uniform = [0.0, 1.0] }\n',
        'axes."followers.*.sigma".num',
    ),
    "repeated value": (
        'base = "paper"\n[axes]\n"leader.speed_factor" = [1.0, 1.0]\n',
        "given twice",
    ),
    "speed and factor": (
        'base = "paper"\n[set]\n"leader.speed" = 0.5\n[axes]\n"leader.speed_factor" = [1.0]\n',
        "leader.speed or leader.speed_factor, not both",
    ),
    "zero repeats": ('base = "paper"\nrepeats = 0\n', "repeats"),
    "missing base": ("seed = 1\n", "base: required key is missing"),
    "unknown base": ('base = "no-such-scenario"\n', "base: no-such-scenario"),
    "swarm without n": ('base = "paper"\n[swarm]\nsigma = 0.5\n', "swarm.n"),
    "bad axis form": ('base = "paper"\n[axes]\n"simulation.dt" = 0.001\n', "give a list"),
    "index not a number": (
        'base = "paper"\n[set]\n"followers.x.k" = 0.5\n',
        "not a 1-based index",
    ),
}


def test_bad_sweep_files_exit_2_with_one_line_naming_the_field(tmp_path):
    def run(case):
        text, expected = BAD_FILES[case]
        path = write(tmp_path, text, f"{case.replace(' ', '_')}.toml")
        done = subprocess.run(
            [*COMMAND, "sweep", str(path), "--out", str(tmp_path / case)],
            capture_output=True,
            text=True,
            env=ENV,
            timeout=300,
        )
        return case, path, expected, done

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(run, BAD_FILES))
    for case, path, expected, done in results:
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2, (case, done.stderr)
        assert len(lines) == 1, (case, done.stderr)
        assert lines[0].startswith(f"swarmnav: error: {path}"), (case, lines)
        assert expected in lines[0], (case, lines)
        assert not (tmp_path / case).exists(), case


def test_repeats_reuse_the_validated_point_scenario_with_their_own_seed():
    from swarmnav.scenario.scenario import scenario_dict
    from swarmnav.studies.worker import _PointCache

    sweep = sweep_of({"repeats": 3, "axes": {"leader.speed_factor": [0.5, 1.5]}})
    raw, source = scenario_dict("paper")
    for table in raw["followers"]:
        del table["position"]  # placement generated from each run's seed: no reuse
    generated = Sweep(sweep.spec, raw, source)
    for each in (sweep, generated):
        cache = _PointCache(each)
        scenarios = [cache.scenario_for(each, r, each.seeds(r)) for r in each.runs()]
        assert scenarios == [each.scenario(r) for r in each.runs()]
    assert len({s.positions.tobytes() for s in scenarios}) == 6
