"""The cost of avoidance per step, against the same scenario without it.

    python benchmarks/bench_avoidance.py [--followers N] [--duration S] [--repeat R]

Runs the paper swarm (and, with ``--followers N``, a random swarm of N followers with a
generated placement, dt 0.01, the leader's default speed) three ways, interleaved, best of
``--repeat``: without avoidance (the engine's default, the ideal loop), in the loop of
imperfect robots without avoidance (what the filter is added to), and with ``[avoidance]
distance = 0.3`` (the filter at every tick and the separation monitors at every step);
prints the time per step of each and its ratio to the run without avoidance. Swarm metrics
are off (``metrics_every = 0``) so that the loops alone are compared.
"""

from __future__ import annotations

import argparse
import json
import time

from machine import describe

import swarmnav as sn
from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict

DISTANCE = 0.3
"""m: the avoidance distance D of the runs with avoidance."""
VARIANTS = {
    "off": ({}, None),
    "robot loop, no filter": ({}, True),
    f"avoidance D = {DISTANCE} m": ({"avoidance": {"distance": DISTANCE}}, None),
}
"""Name: (tables added to the scenario, ``robot_loop`` argument of :func:`swarmnav.simulate`)."""


def base_dict(followers: int | None, duration: float) -> dict:
    data, _ = scenario_dict("paper")
    data["simulation"].update(duration=duration, metrics_every=0)
    if followers:
        data["followers"] = {"random": {"n": followers, "seed": 1}}
        data["simulation"]["dt"] = 0.01
        data["leader"].pop("speed", None)
    return data


def timed(scenario, robot_loop) -> float:
    """Wall time (s) of one run."""
    start = time.perf_counter()
    sn.simulate(scenario, robot_loop=robot_loop)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--followers", type=int, default=None)
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=None, help="also write the numbers to this file")
    args = parser.parse_args()
    duration = args.duration or (20.0 if args.followers else 200.0)
    data = base_dict(args.followers, duration)
    runs = {
        name: (scenario_from_dict({**data, **tables}, "paper"), loop)
        for name, (tables, loop) in VARIANTS.items()
    }
    for scenario, loop in runs.values():  # compile, or load the cache, before timing
        sn.simulate(scenario.with_changes(duration=scenario.dt * 10), robot_loop=loop)
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(args.repeat):  # interleaved, so the machine's load touches all alike
        for name, (scenario, loop) in runs.items():
            best[name] = min(best[name], timed(scenario, loop))
    first = next(iter(runs.values()))[0]
    steps, n = first.steps, first.n
    print(f"{n} followers, {steps} steps, best of {args.repeat}")
    rows = {}
    for name, wall in best.items():
        ratio = wall / best["off"]
        rows[name] = {"wall_s": wall, "us_per_step": 1e6 * wall / steps, "ratio": ratio}
        print(f"  {name:24s} {1e6 * wall / steps:10.2f} us/step   {ratio:5.2f} x off")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(
                {"followers": n, "steps": steps, "runs": rows, **describe(repeat=args.repeat)},
                handle,
            )


if __name__ == "__main__":
    main()
