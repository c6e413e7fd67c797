"""The test command of one mutant (``make mutate``): the tests of the module just mutated.

cosmic-ray writes the mutant into the scratch copy's source and then runs this; the module
written last is the mutated one, and only the tests that exercise it run, on small scenarios,
stopping at the first failure. When no module was written in the last minute (the baseline
run), every selected test runs. Numba's JIT is off, so a mutant in a compiled kernel runs as
plain Python.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
METHOD = "src/swarmnav/method/"
LAW = ["tests/method/test_law_cases.py", "tests/method/test_law.py"]
SELECTION = ["tests/method/test_selection.py"]
PLACEMENT = ["tests/method/test_placement.py"]
ENGINE = ["tests/engine/test_monitors.py", "tests/engine/test_mutants.py"]
TESTS = {
    METHOD + "parameters.py": ["tests/method/test_parameters.py", *LAW, *ENGINE],
    METHOD + "law.py": LAW,
    METHOD + "law_compiled.py": [*LAW, *ENGINE],
    METHOD + "selection.py": [*SELECTION, *ENGINE],
    METHOD + "selection_compiled.py": [*SELECTION, *ENGINE],
    METHOD + "guarantees.py": [*ENGINE, *PLACEMENT],
    METHOD + "connectivity.py": [*PLACEMENT, *ENGINE],
    METHOD + "placement.py": PLACEMENT,
    METHOD + "leader.py": [*ENGINE, "tests/scenario/test_scenario.py"],
    "src/swarmnav/engine/loop.py": ENGINE,
    "src/swarmnav/engine/driver.py": ENGINE,
}
RECENT = 60.0
"""Seconds: a module written this recently is the mutant."""


def selected() -> list[str]:
    written = {path: (ROOT / path).stat().st_mtime for path in TESTS}
    latest = max(written, key=written.get)
    if time.time() - written[latest] < RECENT:
        return TESTS[latest]
    return sorted({test for tests in TESTS.values() for test in tests})


def main() -> int:
    path = os.pathsep.join([str(ROOT / "src"), str(ROOT / "mutation")])
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": path}
    command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider"]
    command += ["-p", "hypothesis_mutate", "--hypothesis-profile", "mutate", "-W", "ignore"]
    command += selected()
    return subprocess.call(command, cwd=ROOT, env=env)


if __name__ == "__main__":
    sys.exit(main())
