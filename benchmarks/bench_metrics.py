"""The swarm metrics' cost: default settings against ``metrics_every = 0``, same process.

    python benchmarks/bench_metrics.py [--sizes 1000 10000 100000] [--repeats 3]

For each size, two swarms (``swarmnav.random_followers``, placed by ``generate_placement``):
``random`` (default ranges: the mutual sensing graph may be split, and ``lambda_2`` is then 0
without solving) and ``connected`` (one sensing radius for all, so the mutual graph is the
directed one: connected, the expensive case). Each runs from rest (the selection wave) or
(``--starts steady``) in steady state (every follower already following the agent it was
placed next to, the loop at its fastest: the metrics' worst case). ``dt = 0.01 s``, the default
``record_every`` (100) and metrics period. Runs with and without metrics alternate; medians of
wall time and of this process's CPU time (all threads) are reported, with the load average,
because the machine may be shared. On a loaded machine the steadiest figure is the last: the
wall time spent inside the metrics over the rest of the same run (median over runs).
Prints a table and writes benchmarks/results/metrics.json.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np
from machine import describe

import swarmnav as sn
from swarmnav.engine import driver
from swarmnav.method.placement import placement_tree

_inside = [0.0]  # wall time (s) spent evaluating the metrics in the current run


def _timed_chunk_metrics(*args, _evaluate=driver.chunk_metrics, **kwargs):
    start = time.perf_counter()
    try:
        return _evaluate(*args, **kwargs)
    finally:
        _inside[0] += time.perf_counter() - start


driver.chunk_metrics = _timed_chunk_metrics  # the share of each run spent in the metrics

DURATION = {1000: 200.0, 10_000: 60.0, 100_000: 40.0}
"""Simulated seconds per size (others: 40 s)."""


def scenario(n: int, connected: bool) -> tuple[sn.Scenario, np.ndarray]:
    ranges = {"sensing_radius": (8.0, 8.0)} if connected else {}
    followers = tuple(sn.random_followers(n, seed=3, **ranges))
    positions, parents = placement_tree(followers, seed=3)
    bound = sn.leader_speed_bound(followers)
    duration = DURATION.get(n, 40.0)
    turns = [(duration * f, d) for f, d in [(0.3, [1, 0, 0]), (0.6, [0, 0, 1]), (1, [-1, 1, 0])]]
    leader = sn.from_segments(positions[0], bound, turns)
    return sn.Scenario(followers, positions, leader, dt=0.01, duration=duration, seed=3), parents


def timed(run) -> tuple[float, float]:
    """Wall time and CPU time (all threads of this process) of ``run()``, s."""
    start, cpu = time.perf_counter(), time.process_time()
    run()
    return time.perf_counter() - start, time.process_time() - cpu


def measure(n: int, connected: bool, steady: bool, repeats: int) -> dict:
    sc, parents = scenario(n, connected)
    targets = parents if steady else None
    off = sc.with_changes(metrics_every=0)
    sn.simulate(sc.with_changes(duration=2 * sc.dt))  # compiled code loaded
    walls: dict[str, list[float]] = {"default": [], "off": []}
    cpus: dict[str, list[float]] = {"default": [], "off": []}
    shares: list[float] = []
    for _ in range(repeats):
        wall, cpu = timed(lambda: sn.simulate(off, targets=targets))
        walls["off"].append(wall)
        cpus["off"].append(cpu)
        result = None

        def run() -> None:
            nonlocal result
            result = sn.simulate(sc, targets=targets)

        _inside[0] = 0.0
        wall, cpu = timed(run)
        shares.append(_inside[0] / (wall - _inside[0]))
        walls["default"].append(wall)
        cpus["default"].append(cpu)
    assert result is not None
    lam = result.algebraic_connectivity
    on, base = statistics.median(walls["default"]), statistics.median(walls["off"])
    cpu_on, cpu_base = statistics.median(cpus["default"]), statistics.median(cpus["off"])
    return {
        "n": n,
        "swarm": "connected" if connected else "random",
        "start": "steady" if steady else "rest",
        "steps": sc.steps,
        "metrics_every_frames": sc.metrics_period,
        "lambda_2_every_frames": sc.connectivity_period,
        "metrics_frames": int(np.isfinite(result.min_pair_distance).sum()),
        "lambda_2_frames": int(np.isfinite(lam).sum()),
        "max_components": int(np.nanmax(result.components)),
        "min_lambda_2": float(np.nanmin(lam)),
        "wall_default_s": on,
        "wall_off_s": base,
        "overhead": on / base - 1.0,
        "cpu_default_s": cpu_on,
        "cpu_off_s": cpu_base,
        "cpu_overhead": cpu_on / cpu_base - 1.0,
        "in_run_share": statistics.median(shares),
        "in_run_shares": shares,
        "walls": walls,
        "cpus": cpus,
        "load_average": os.getloadavg(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--swarms", nargs="+", default=["random", "connected"])
    parser.add_argument("--starts", nargs="+", default=["rest"], help="rest and/or steady")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results/metrics.json")
    args = parser.parse_args()
    rows = []
    print(
        "| followers | swarm | start | steps | lambda_2 frames | wall: default, off, overhead |"
        " CPU: default, off, overhead |"
    )
    print("|---|---|---|---|---|---|---|")
    for n in args.sizes:
        cases = [(w == "connected", s == "steady") for s in args.starts for w in args.swarms]
        for connected, steady in cases:
            row = measure(n, connected, steady, args.repeats)
            rows.append(row)
            print(
                f"| {n:,} | {row['swarm']} | {row['start']} | {row['steps']:,} | "
                f"{row['lambda_2_frames']} of {row['metrics_frames']} | "
                f"{row['wall_default_s']:.2f} s, {row['wall_off_s']:.2f} s, "
                f"{100 * row['overhead']:+.0f} % | {row['cpu_default_s']:.2f} s, "
                f"{row['cpu_off_s']:.2f} s, {100 * row['cpu_overhead']:+.0f} % | "
                f"{100 * row['in_run_share']:.1f} % |",
                flush=True,
            )
    machine = describe(repeats=args.repeats, statistic="median of interleaved runs")
    print(machine)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"machine": machine, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
