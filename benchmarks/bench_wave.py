"""Runs from rest, the selection wave spreading: a swarm table through the API, default settings.

    python benchmarks/bench_wave.py [--followers 10000] [--duration 120] [--repeat 3]
                                    [--reference-steps N]

A random swarm (``swarmnav generate``'s ``random_swarm``, seed 5) is written as a CSV swarm
table beside a scenario file whose leader turns three times (``dt = 0.01 s``, every other
setting at its default), then loaded with ``swarmnav.load_scenario`` and run with
``swarmnav.simulate``: every follower starts at rest and selects a target as the wave of
crossings reaches it. Runs with the default swarm metrics and with ``metrics_every = 0``
alternate; the best wall time of each is printed, with the metrics' share. With
``--reference-steps N`` the NumPy reference runs the first N steps in the same process, and
the ratio compares time per step over those steps (the reference judges connectivity on the
all-pairs distance matrix at every step of a wave, O(n^2) memory: keep n to a few thousand).
Writes benchmarks/results/wave_N.json.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from machine import describe

import swarmnav as sn
from swarmnav.engine.reference import simulate_reference
from swarmnav.scenario.swarm_table import random_swarm, write_swarm

SCENARIO = """
[simulation]
dt = 0.01
duration = {duration}
seed = 5

[leader]
position = [0.0, 0.0, 0.0]
segments = [
    {{ until = {t1}, direction = [1.0, 0.2, 0.0] }},
    {{ until = {t2}, direction = [0.0, -1.0, 0.5] }},
    {{ until = {duration}, direction = [-1.0, 0.0, -0.3] }},
]

[followers]
file = "swarm.csv"
"""


def write_scenario(folder: Path, n: int, duration: float) -> Path:
    write_swarm(random_swarm(n, seed=5), folder / "swarm.csv")
    path = folder / "wave.toml"
    text = SCENARIO.format(duration=duration, t1=0.3 * duration, t2=0.6 * duration)
    path.write_text(text, encoding="utf-8")
    return path


def timed(run) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--followers", type=int, default=10_000)
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--reference-steps", type=int, default=0)
    parser.add_argument("--out", default=None, help="default: results/wave_N.json")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        path = write_scenario(Path(folder), args.followers, args.duration)
        load = timed(lambda: sn.load_scenario(path))
        scenario = sn.load_scenario(path)
    off = scenario.with_changes(metrics_every=0)
    sn.simulate(scenario.with_changes(duration=2 * scenario.dt))  # compiled code loaded
    walls: dict[str, list[float]] = {"default": [], "metrics_off": []}
    for _ in range(args.repeat):
        walls["default"].append(timed(lambda: sn.simulate(scenario)))
        walls["metrics_off"].append(timed(lambda: sn.simulate(off)))
    result = sn.simulate(scenario)
    ratio = None
    if args.reference_steps > 0:
        prefix = scenario.with_changes(duration=args.reference_steps * scenario.dt)
        compiled_prefix = min(timed(lambda: sn.simulate(prefix)) for _ in range(args.repeat))
        ratio = timed(lambda: simulate_reference(prefix)) / compiled_prefix
    best = {name: min(times) for name, times in walls.items()}
    numbers = {
        "followers": args.followers,
        "steps": scenario.steps,
        "selected": int((result.targets[1:] >= 0).sum()),
        "load_seconds": load,
        "wall_seconds": walls,
        "best_seconds": best,
        "metrics_share": best["default"] / best["metrics_off"] - 1.0,
        "reference_steps": args.reference_steps,
        "reference_ratio_per_step": ratio,
        **describe(repeat=args.repeat, statistic="best of repeat"),
    }
    print(
        f"{args.followers} followers, {scenario.steps} steps from rest "
        f"({numbers['selected']} selected a target): load {load:.2f} s, run "
        f"{best['default']:.2f} s with metrics, {best['metrics_off']:.2f} s without "
        f"(metrics +{100 * numbers['metrics_share']:.0f} %)"
    )
    if ratio is not None:
        print(f"the NumPy reference: {ratio:.0f}x slower per step over the first "
              f"{args.reference_steps} steps")  # fmt: skip
    out = Path(args.out or Path(__file__).parent / "results" / f"wave_{args.followers}.json")
    out.write_text(json.dumps(numbers, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
