"""The cost of imperfect robots per step, against the ideal run of the same swarm.

    python benchmarks/bench_imperfections.py [--followers N] [--duration S] [--repeat R]

Runs the paper swarm (and, with ``--followers N``, a random swarm of N followers with a
generated placement) ideal, then with each imperfection on its own and all together (noise
1 cm at 50 Hz; delay 0.1 s; dropout 1 %; first-order lag 0.1 s; everything), interleaved,
best of ``--repeat``; prints the time per step of each, its ratio to the ideal run, and how
many followers had selected a target by the end (a moving follower costs more than one at
rest, and noise makes followers near a sphere select early, so a noisy swarm has more of them).
Swarm metrics are off (``metrics_every = 0``) so that the loops alone are compared.
"""

from __future__ import annotations

import argparse
import json
import time

from machine import describe

import swarmnav as sn
from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict

VARIANTS = {
    "ideal": {},
    "noise 1 cm, 50 Hz": {"sensing": {"noise": 0.01}, "control": {"rate": 50.0}},
    "delay 0.1 s": {"sensing": {"delay": 0.1}},
    "dropout 1 %, hold": {
        "sensing": {"dropout": 0.01},
        "control": {"rate": 50.0, "on_lost_target": "hold"},
    },
    "first-order lag 0.1 s": {"actuation": {"model": "first_order", "time_constant": 0.1}},
    "all of them": {
        "sensing": {"noise": 0.01, "delay": 0.1, "dropout": 0.01},
        "control": {"rate": 50.0, "on_lost_target": "hold"},
        "actuation": {"model": "first_order", "time_constant": 0.1},
    },
}


def base_dict(followers: int | None, duration: float) -> dict:
    data, _ = scenario_dict("paper")
    data["simulation"].update(duration=duration, metrics_every=0)
    if followers:
        data["followers"] = {"random": {"n": followers, "seed": 1}}
        data["simulation"]["dt"] = 0.01
        data["leader"].pop("speed", None)
    return data


def timed(scenario) -> tuple[float, int]:
    """Wall time (s) of one run, and how many followers selected a target in it."""
    start = time.perf_counter()
    result = sn.simulate(scenario)
    return time.perf_counter() - start, int((result.targets[1:] >= 0).sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--followers", type=int, default=None)
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=None, help="also write the numbers to this file")
    args = parser.parse_args()
    duration = args.duration or (60.0 if args.followers else 200.0)
    data = base_dict(args.followers, duration)
    scenarios = {
        name: scenario_from_dict({**data, **tables}, "paper") for name, tables in VARIANTS.items()
    }
    for scenario in scenarios.values():  # compile, or load the cache, before timing
        sn.simulate(scenario.with_changes(duration=scenario.dt * 10))
    best = dict.fromkeys(scenarios, float("inf"))
    selected = dict.fromkeys(scenarios, 0)
    for _ in range(args.repeat):  # interleaved, so the machine's load touches all alike
        for name, scenario in scenarios.items():
            wall, selected[name] = timed(scenario)
            best[name] = min(best[name], wall)
    steps = next(iter(scenarios.values())).steps
    n = next(iter(scenarios.values())).n
    print(f"{n} followers, {steps} steps, best of {args.repeat}")
    rows = {}
    for name, wall in best.items():
        ratio = wall / best["ideal"]
        rows[name] = {
            "wall_s": wall,
            "us_per_step": 1e6 * wall / steps,
            "ratio": ratio,
            "selected": selected[name],
        }
        print(
            f"  {name:24s} {1e6 * wall / steps:9.2f} us/step   {ratio:5.2f} x ideal"
            f"   {selected[name]:6d} selected"
        )
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"followers": n, "steps": steps, "runs": rows, **describe()}, handle)


if __name__ == "__main__":
    main()
