"""Sweep throughput and per-run overhead, for one and more workers.

    python benchmarks/bench_sweep.py [--runs 200] [--workers 1 2] [--duration 30] [--json F]

Runs a sweep of the paper scenario shortened to ``--duration`` s (ten leader speed factors
from 0.5 to 1, ``--runs / 10`` repeats each) into a fresh folder for each worker count, and
prints the wall time, the speed-up over the first worker count, and the per-run overhead:
``(wall x workers - sum of simulate times) / runs``, also as a share of the mean simulate
time. The overhead covers everything a sweep adds to the simulations: starting the workers,
building and validating each scenario, the report and figures, shipping rows back and
writing the Parquet parts.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import swarmnav as sn
from swarmnav.studies.runner import run_sweep
from swarmnav.studies.store import load_sweep

SWEEP = """
base = "paper"
seed = 1
repeats = {repeats}
[set]
"simulation.duration" = {duration}
[axes]
"leader.speed_factor" = {{ range = [0.5, 1.0], num = 10 }}
"""


def measure(sweep_file: Path, out: Path, workers: int) -> dict[str, float]:
    start = time.perf_counter()
    state = run_sweep(sweep_file, out, workers=workers)
    wall = time.perf_counter() - start
    frame = load_sweep(out)
    assert state.failed == 0 and len(frame) == state.total
    simulate = float(frame["sim_time_s"].sum())
    runs = len(frame)
    overhead = (wall * workers - simulate) / runs
    return {
        "workers": workers,
        "runs": runs,
        "wall_s": wall,
        "simulate_s": simulate,
        "mean_simulate_ms": 1e3 * simulate / runs,
        "overhead_ms_per_run": 1e3 * overhead,
        "overhead_percent": 100.0 * overhead / (simulate / runs),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200, help="a multiple of 10")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--duration", type=float, default=30.0, help="simulated s per run")
    parser.add_argument("--json", default=None, help="also write the numbers to this file")
    args = parser.parse_args()

    sn.simulate(sn.load_scenario("paper").with_changes(duration=0.01))  # load the compiled code
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        sweep_file = Path(tmp) / "bench.toml"
        sweep_file.write_text(SWEEP.format(repeats=max(1, args.runs // 10), duration=args.duration))
        for workers in args.workers:
            results.append(measure(sweep_file, Path(tmp) / f"out-{workers}", workers))
    first = results[0]
    print(
        f"sweep of {first['runs']} runs of the paper scenario shortened to {args.duration:g} s, "
        f"{os.cpu_count()} cores"
    )
    print("workers   wall [s]  speed-up  simulate/run [ms]  overhead/run [ms]  overhead [%]")
    for r in results:
        print(
            f"{r['workers']:7d}  {r['wall_s']:9.2f}  {first['wall_s'] / r['wall_s']:8.2f}"
            f"  {r['mean_simulate_ms']:17.2f}  {r['overhead_ms_per_run']:17.3f}"
            f"  {r['overhead_percent']:12.1f}"
        )
    if args.json:
        machine = f"{platform.machine()} {platform.processor() or ''}".strip()
        with open(args.json, "w") as handle:
            json.dump({"machine": machine, "cores": os.cpu_count(), "results": results}, handle)


if __name__ == "__main__":
    main()
