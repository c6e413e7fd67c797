"""Start-up: a cached start, ``swarmnav run`` up to the simulation, ``import swarmnav``, and
loading a 100,000-row swarm table.

    python benchmarks/bench_startup.py [--repeats 5] [--rows 100000]

Each figure is timed in fresh processes (the Numba cache already filled by a first, untimed
one), interleaved, and reported as the median wall and CPU time with the load average, since
the machine may be shared. ``swarmnav run paper`` is timed up to the call that starts the
simulation (the process exits there). Alongside, the floor that no swarmnav change can lower:
a process that imports Numba and calls one cached compiled function. The table is written by
``swarmnav.scenario.swarm_table.random_swarm`` (with its positions); loading it reads the CSV,
checks every row and Assumption 1, and is timed inside the child, after ``import swarmnav``.
Prints the figures and writes benchmarks/results/startup.json.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import describe

START = (
    "import swarmnav as sn; sc = sn.load_scenario('paper');"
    "sn.simulate(sc.with_changes(duration=sc.dt))"
)
RUN = (
    "import os, sys; import swarmnav.engine.driver as driver;"
    "driver.simulate = lambda *a, **k: os._exit(0);"
    "from swarmnav.cli.main import main;"
    "sys.argv = ['swarmnav', 'run', 'paper', '-o', sys.argv[1], '-q']; main()"
)
IMPORT = "import swarmnav"
FLOOR = (
    "from numba import njit\nimport numpy as np\n"
    "@njit(cache=True)\ndef f(x):\n    return x.sum()\nf(np.ones(3))\n"
)
LOAD = (
    "import sys, time; import swarmnav as sn; t, c = time.perf_counter(), time.process_time();"
    "sc = sn.load_scenario(sys.argv[1]); print(time.perf_counter() - t, time.process_time() - c)"
)
TABLE_SCENARIO = """
[simulation]
dt = 0.01
duration = 10.0
[leader]
segments = [{ until = 10.0, direction = [1.0, 0.0, 0.0] }]
[followers]
file = "swarm.csv"
"""


def process_seconds(code: str, *args: str) -> tuple[float, float, str]:
    """Wall and CPU time (s) of a fresh ``python -c code args`` (or ``python code args`` when
    ``code`` is a file), and what it printed."""
    command = [code] if Path(code).is_file() else ["-c", code]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, *command, *args], check=True, capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return wall, cpu, done.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--rows", type=int, default=100_000)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results/startup.json")
    args = parser.parse_args()
    import swarmnav as sn
    from swarmnav.scenario.swarm_table import random_swarm, write_swarm

    with tempfile.TemporaryDirectory() as folder:
        write_swarm(random_swarm(args.rows, seed=5), Path(folder) / "swarm.csv")
        (Path(folder) / "table.toml").write_text(TABLE_SCENARIO)
        table = str(Path(folder) / "table.toml")
        floor = Path(folder) / "floor.py"  # a file: Numba caches only functions from files
        floor.write_text(FLOOR)
        out = str(Path(folder) / "run")
        for code in (START, str(floor)):
            process_seconds(code)  # fills the Numba cache
        process_seconds(LOAD, table)
        names = ("start", "run", "import", "floor", "load")
        times: dict[str, dict[str, list[float]]] = {k: {"wall": [], "cpu": []} for k in names}
        for _ in range(args.repeats):
            for name, code, extra in (
                ("start", START, ()),
                ("run", RUN, (out,)),
                ("import", IMPORT, ()),
                ("floor", str(floor), ()),
                ("load", LOAD, (table,)),
            ):
                wall, cpu, printed = process_seconds(code, *extra)
                if name == "load":  # timed inside the child, after the import
                    wall, cpu = map(float, printed.split())
                times[name]["wall"].append(wall)
                times[name]["cpu"].append(cpu)
    medians = {
        name: {kind: statistics.median(values) for kind, values in kinds.items()}
        for name, kinds in times.items()
    }
    labels = {
        "start": "cached start (import, load the paper scenario, first step)",
        "run": "swarmnav run paper, up to the simulation",
        "import": "import swarmnav",
        "floor": "floor (import Numba, one cached compiled call)",
        "load": f"load and check a {args.rows:,}-row swarm table (after the import)",
    }
    for name, label in labels.items():
        print(f"{label}: wall {medians[name]['wall']:.2f} s, CPU {medians[name]['cpu']:.2f} s")
    machine = describe(
        swarmnav=sn.__version__,
        statistic=f"median of {args.repeats} interleaved fresh processes",
    )
    print(machine)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps({"machine": machine, "median_s": medians, "runs_s": times}, indent=2) + "\n"
    )


if __name__ == "__main__":
    main()
