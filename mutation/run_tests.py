"""The test command of one mutant (``make mutate``): the tests of the module just mutated.

cosmic-ray writes the mutant into the scratch copy's ``src/`` and then runs this; the module
that differs from the untouched copy in ``pristine/`` (the Makefile makes both) is the mutated
one, and only the tests that exercise it run, on small scenarios, stopping at the first
failure. When no module differs (the baseline run), every selected test runs. Numba's JIT
is off, so a mutant in a compiled kernel runs as plain Python. With ``MUTATE_SERVER`` naming
the socket of mutation/server.py, the tests run there, in a process forked with the heavy
imports done. (run.sh copies the repository into the scratch folders; the Makefile calls it.)
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
METHOD = "src/swarmnav/method/"
ENGINE_SRC = "src/swarmnav/engine/"


def _nodes(path: str, *names: str) -> list[str]:
    """Test functions of one file by name (every parametrization of each)."""
    return [f"{path}::{name}" for name in names]


LAW = ["tests/method/test_law_cases.py", "tests/method/test_law.py"]
SELECTION = ["tests/method/test_selection_edges.py", "tests/method/test_selection.py"]
PLACEMENT = [
    "tests/method/test_placement.py",
    "tests/method/test_assumption1.py",
    "tests/method/test_assumption1_grid.py",
]
CONNECTIVITY = ["tests/method/test_connectivity.py"]
ENGINE = [
    "tests/engine/test_monitors.py",
    "tests/engine/test_reference.py",
    "tests/engine/test_engine_small.py",
]
EXACT = _nodes(
    "tests/engine/test_exact_monitors.py",
    "test_unreachable_followers_cut_at_the_exact_step",
    "test_break_time_does_not_depend_on_the_check_interval",
    "test_break_is_the_first_step_an_all_pairs_search_sees",
    "test_trailing_at_the_sensing_radius_is_no_false_alarm",
    "test_theorem4_counterexample_breaks_in_the_engine_and_the_reference",
    "test_corrected_gains_keep_every_guarantee_on_runs",
    "test_corrected_engine_and_reference_agree",
    "test_worst_leader_path_approaches_the_supremum",
    "test_corrected_gains_on_random_swarms_with_small_min_radius",
)
"""The exact-step monitors on small runs (all but the translated paper run, 20 s alone)."""
RUNS = _nodes(
    "tests/engine/test_engine.py",
    "test_engine_matches_reference_when_guarantees_break",
    "test_planar_swarm_with_k_zero_stays_in_its_plane",
    "test_planar_swarm_with_k_nonzero_leaves_its_plane",
    "test_frames_every_record_every_steps_and_at_the_end",
    "test_leader_follows_its_segments",
    "test_chunked_run_equals_one_chunk",
    "test_leader_too_fast_breaks_a_guarantee_and_says_when",
    "test_lambda_2_on_its_own_schedule",
)
"""The engine's runs of a few seconds each (not the paper's, which take 10 to 30 s each)."""
DRIVER = ["tests/engine/test_driver.py"]
THEOREMS = _nodes(
    "tests/method/test_theorems.py",
    "test_turn_factor_hand_values",
    "test_counterexample_breaks_theorem_4_and_table_1_does_not",
    "test_threshold_is_rho_inner_over_9_2841",
    "test_corrected_gains_equal_the_papers_where_theorem_4_held",
    "test_corrected_gains_cap_v_exactly_at_the_bound",
    "test_head_on_then_turn",
    "test_corrected_gains_keep_theorem_4_on_the_whole_state_space",
    "test_inner_region_never_exceeds_the_closed_form",
    "test_max_stable_dt_of_table_1",
)
"""Theorem 4 and the corrected gains (all but an 11 s search of the inner region)."""
LIMITS = _nodes(
    "tests/scenario/test_limits.py",
    "test_a_speed_whose_square_underflows_is_refused",
    "test_an_acceleration_whose_gain_underflows_is_refused",
    "test_radii_at_the_bottom_of_floating_point",
    "test_a_band_gain_that_overflows_is_refused",
    "test_a_band_gain_of_exactly_1_over_the_smallest_normal_float_is_accepted",
    "test_a_gain_of_exactly_the_smallest_normal_float_is_accepted",
    "test_radii_speeds_and_accelerations_have_a_ceiling",
)
"""The parameters at the edges of floating point (the seed's test needs the JIT)."""
SCENARIO = ["tests/scenario/test_scenario.py", "tests/scenario/test_guarantees_apply.py"]
AVOIDANCE = [
    "tests/method/test_avoidance_filter.py",
    "tests/method/test_avoidance_solver.py",
    "tests/method/test_avoidance_shapes.py",
    *_nodes(
        "tests/method/test_controller.py",
        "test_the_filter_shares_the_avoidance_by_what_the_neighbour_is",
        "test_obstacles_are_avoided_from_the_robots_own_position",
    ),
    "tests/engine/test_avoidance_runs.py::test_in_a_sparse_swarm_the_closest_pair_is_the_true_one",
]
"""The safety filter's kernels on hand-derived cases, alone and in the per-robot filter, and
the one run with ``[avoidance]`` short enough with the JIT off (the others take 100 s each)."""
TESTS = {
    METHOD + "parameters.py": [
        "tests/method/test_parameters.py",
        *LIMITS,
        *LAW,
        *THEOREMS,
        *ENGINE,
    ],
    METHOD + "law.py": [*LAW, *THEOREMS],
    METHOD + "law_compiled.py": [*LAW, *THEOREMS, *ENGINE, *EXACT],
    METHOD + "selection.py": [*SELECTION, *ENGINE],
    METHOD + "selection_compiled.py": [*SELECTION, *ENGINE, *RUNS],
    METHOD + "guarantees.py": [*ENGINE, *PLACEMENT, *EXACT],
    METHOD + "connectivity.py": [*CONNECTIVITY, *PLACEMENT, *ENGINE, *EXACT],
    METHOD + "placement.py": [*PLACEMENT, *SCENARIO, "tests/engine/test_engine_small.py"],
    METHOD + "leader.py": ["tests/method/test_leader.py", *ENGINE, *RUNS],
    METHOD + "sensing_noise.py": ["tests/method/test_sensing_noise.py"],
    METHOD + "avoidance_compiled.py": AVOIDANCE,
    ENGINE_SRC + "loop.py": [*ENGINE, *EXACT, *RUNS],
    ENGINE_SRC + "driver.py": [*DRIVER, *ENGINE, *RUNS, *EXACT],
}
"""The tests of each mutated module: those that exercise it and stay short with the JIT off
(docs/mutation.md lists them and how long they take)."""


def selected() -> list[str]:
    for path, tests in TESTS.items():
        if (ROOT / path).read_bytes() != (ROOT / "pristine" / path).read_bytes():
            return tests
    return sorted({test for tests in TESTS.values() for test in tests})


def main() -> int:
    args = ["-x", "-q", "-p", "no:cacheprovider", "-p", "hypothesis_mutate"]
    args += ["--hypothesis-profile", "mutate", "-W", "ignore", *selected()]
    server = os.environ.get("MUTATE_SERVER")
    if server and os.path.exists(server):
        return ask(server, {"root": str(ROOT), "args": args})
    path = os.pathsep.join([str(ROOT / "src"), str(ROOT / "mutation")])
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": path}
    return subprocess.call([sys.executable, "-m", "pytest", *args], cwd=ROOT, env=env)


def ask(server: str, request: dict) -> int:
    """Run the tests in the forking server of mutation/server.py; its exit status."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as conn:
        conn.connect(server)
        conn.sendall(json.dumps(request).encode())
        conn.shutdown(socket.SHUT_WR)
        chunks = []
        while chunk := conn.recv(65536):
            chunks.append(chunk)
    answer = json.loads(b"".join(chunks))
    print(answer["output"])
    return answer["status"]


if __name__ == "__main__":
    sys.exit(main())
