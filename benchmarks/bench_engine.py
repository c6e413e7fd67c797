"""Compiled engine against the plain NumPy reference, same scenario, same process.

    python benchmarks/bench_engine.py [--scenario paper] [--reference-steps N] [--repeat R]

Prints the wall time of the first call (compilation or cache load included), the best of
``--repeat`` compiled runs, the reference's time over the same steps, and their ratio. With
``--reference-steps`` the reference runs only the first N steps and the ratio compares time
per step (the compiled engine is timed over the same N steps too).
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import swarmnav as sn
from swarmnav.engine.reference import simulate_reference


def best_of(repeat: int, run) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--reference-steps", type=int, default=None)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", default=None, help="also write the numbers to this file")
    args = parser.parse_args()

    scenario = sn.load_scenario(args.scenario)
    steps = scenario.steps if args.reference_steps is None else args.reference_steps
    timed = scenario.with_changes(duration=steps * scenario.dt)

    start = time.perf_counter()
    sn.simulate(timed)
    first_call = time.perf_counter() - start
    compiled = best_of(args.repeat, lambda: sn.simulate(timed))
    reference = best_of(1, lambda: simulate_reference(timed))
    numbers = {
        "scenario": args.scenario,
        "followers": scenario.n,
        "steps": steps,
        "first_call_s": first_call,
        "compiled_s": compiled,
        "compiled_steps_per_s": steps / compiled,
        "simulated_s_per_wall_s": steps * scenario.dt / compiled,
        "reference_s": reference,
        "ratio": reference / compiled,
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
    }
    print(f"scenario {args.scenario}: {scenario.n} followers, {steps} steps")
    print(f"  first call (compile or cache load): {first_call:8.3f} s")
    print(
        f"  compiled engine (best of {args.repeat}):      {compiled:8.3f} s"
        f"  ({steps / compiled:,.0f} steps/s)"
    )
    print(f"  NumPy reference:                    {reference:8.3f} s")
    print(f"  ratio reference / compiled:         {reference / compiled:8.0f}x")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(numbers, handle, indent=2)


if __name__ == "__main__":
    main()
