"""Test surviving mutants again, by hand, without a cosmic-ray session.

``python mutation/retest.py SURVIVORS [--only TEXT]... [--no-baseline]`` reads the survivors'
diffs that ``make mutate`` wrote (``build/mutate/survivors.txt``: each a header line naming
``src/...py:LINE`` and then the mutant's unified diff) and makes one scratch copy of the
repository as run.sh does (``src/``, ``tests/``, ``examples/``, ``mutation/``,
``pyproject.toml`` and the untouched ``pristine/src/``). It checks that the tests pass there
unmutated (``--no-baseline`` skips that); then, for each survivor whose header contains one
of the ``TEXT`` (every survivor when none is given), it applies the diff there (``patch``,
so a diff of slightly older sources still applies where its context is found), runs
``mutation/run_tests.py`` with Numba's JIT off (the tests ``make mutate`` runs for that
module, in mutation/server.py's forking server) and restores the module. It prints one line
per survivor, ``killed`` (with the first failing test and its first error line),
``survived`` or ``no patch`` (its context is gone), then the counts. If the test server
stops (killed from outside), it says so and stops: a mutant whose tests could not run is not
counted as killed.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEADER = re.compile(r"^#+ (src/\S+\.py):(\d+)")
FAILED = re.compile(r"^(FAILED|ERROR) (\S+)", re.MULTILINE)


def survivors(text: str) -> list[tuple[str, str]]:
    """``(header, diff)`` of each survivor in a survivors file."""
    found: list[tuple[str, list[str]]] = []
    for line in text.splitlines(keepends=True):
        if HEADER.match(line):
            found.append((line.strip(), []))
        elif found and (found[-1][1] or line.startswith("--- a/")):
            found[-1][1].append(line)
    return [(header, "".join(diff)) for header, diff in found]


def scratch(folder: Path) -> None:
    """The scratch copy run.sh makes: what a mutant's tests need, and the untouched sources."""
    for name in ["src", "tests", "examples", "mutation"]:
        shutil.copytree(ROOT / name, folder / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", folder)
    shutil.copytree(ROOT / "src", folder / "pristine" / "src")


def retest(folder: Path, header: str, diff: str, env: dict) -> tuple[str, str]:
    """Apply one diff, run its tests, restore the module; the outcome and a detail."""
    module = HEADER.match(header).group(1)
    applied = subprocess.run(
        ["patch", "-p1", "--forward", "--batch", "--no-backup-if-mismatch", "-r", "-"],
        cwd=folder, input=diff, text=True, capture_output=True,
    )  # fmt: skip
    try:
        if (
            applied.returncode
            or (folder / module).read_bytes() == (folder / "pristine" / module).read_bytes()
        ):
            return "no patch", applied.stdout.strip().splitlines()[-1:][0]
        run = subprocess.run(
            [sys.executable, "mutation/run_tests.py"],
            cwd=folder, env=env, text=True, capture_output=True,
        )  # fmt: skip
        if run.returncode == 0:
            return "survived", ""
        failed = FAILED.search(run.stdout)
        why = next((line for line in run.stdout.splitlines() if line.startswith("E ")), "")
        return "killed", f"{failed.group(2) if failed else f'exit status {run.returncode}'}  {why}"
    finally:
        shutil.copy(folder / "pristine" / module, folder / module)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("survivors", type=Path)
    parser.add_argument(
        "--only", action="append", default=[], help="only survivors whose header contains this"
    )
    parser.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    args = parser.parse_args()
    chosen = [
        s
        for s in survivors(args.survivors.read_text())
        if any(o in s[0] for o in args.only or [""])
    ]
    counts: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="retest-") as name:
        folder = Path(name)
        scratch(folder)
        sock = str(folder / "tests.sock")
        path = os.pathsep.join([str(folder / "src"), str(folder / "mutation")])
        env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": path}
        server = subprocess.Popen(
            [sys.executable, "mutation/server.py", sock], cwd=folder, env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            while not os.path.exists(sock):
                time.sleep(0.2)
            if not args.no_baseline:
                run = subprocess.run(
                    [sys.executable, "mutation/run_tests.py"],
                    cwd=folder, env={**env, "MUTATE_SERVER": sock}, text=True, capture_output=True,
                )  # fmt: skip
                if run.returncode:
                    print(run.stdout[-3000:])
                    print("the tests fail unmutated")
                    return 1
            for header, diff in chosen:
                start = time.perf_counter()
                outcome, detail = retest(folder, header, diff, {**env, "MUTATE_SERVER": sock})
                if server.poll() is not None:  # its tests could not run: no outcome
                    print(f"the test server stopped (status {server.returncode}) at {header}")
                    return 1
                counts[outcome] = counts.get(outcome, 0) + 1
                seconds = time.perf_counter() - start
                print(f"{outcome:9} {seconds:6.1f} s  {header}  {detail}", flush=True)
        finally:
            server.terminate()
            server.wait()
    print(", ".join(f"{n} {outcome}" for outcome, n in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
