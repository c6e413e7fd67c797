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
LAW = ["tests/method/test_law_cases.py", "tests/method/test_law.py"]
SELECTION = ["tests/method/test_selection_edges.py", "tests/method/test_selection.py"]
PLACEMENT = ["tests/method/test_placement.py"]
ENGINE = [
    "tests/engine/test_monitors.py",
    "tests/engine/test_reference.py",
    "tests/engine/test_engine_small.py",
]
ROBOT_FILTER = [
    "tests/method/test_controller.py::test_the_filter_shares_the_avoidance_by_what_the_neighbour_is",
    "tests/method/test_controller.py::test_obstacles_are_avoided_from_the_robots_own_position",
]
"""The hand-derived cases of the per-robot filter: each share of a sensed agent's constraint."""
TESTS = {
    METHOD + "parameters.py": ["tests/method/test_parameters.py", *LAW, *ENGINE],
    METHOD + "law.py": LAW,
    METHOD + "law_compiled.py": [*LAW, *ENGINE],
    METHOD + "selection.py": [*SELECTION, *ENGINE],
    METHOD + "selection_compiled.py": [*SELECTION, *ENGINE],
    METHOD + "guarantees.py": [*ENGINE, *PLACEMENT],
    METHOD + "connectivity.py": [*PLACEMENT, *ENGINE],
    METHOD + "placement.py": [*PLACEMENT, "tests/engine/test_engine_small.py"],
    METHOD + "leader.py": ["tests/method/test_leader.py", *ENGINE],
    METHOD + "sensing_noise.py": ["tests/method/test_sensing_noise.py"],
    METHOD + "avoidance_compiled.py": ["tests/method/test_avoidance_filter.py", *ROBOT_FILTER],
    "src/swarmnav/engine/loop.py": ENGINE,
    "src/swarmnav/engine/driver.py": ENGINE,
}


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
