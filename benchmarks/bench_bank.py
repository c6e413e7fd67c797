"""Throughput of :class:`swarmnav.FollowerBank`: follower-ticks per second on one core.

    python benchmarks/bench_bank.py [--followers N] [--duration S] [--rate HZ] [--repeat R]

Flies a random swarm of N followers (default 1,000; generated placement, leader at its bound
along the paper's path) on the bank's commands at RATE Hz (default 50) for S seconds of
simulated time (default 200, the paper's path): each tick, ``bank.step(positions)`` and
explicit Euler on the commands, as a user's simulator loop would. Only ``bank.step`` is
timed. Prints follower-ticks per second over the whole flight and over its ticks with
followers still at rest (selection runs) and with every follower following; best of R
(default 3). The aim is at least 1e6 follower-ticks/s at 1,000 followers. Numba runs on
one thread (the bank is serial).
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np
from machine import describe

import swarmnav as sn
from swarmnav.scenario.scenario import scenario_dict, scenario_from_dict


def swarm(followers: int, duration: float) -> sn.Scenario:
    data, _ = scenario_dict("paper")
    data["followers"] = {"random": {"n": followers, "seed": 1}}
    data["simulation"].update(dt=0.01, duration=duration, metrics_every=0)
    data["leader"].pop("speed", None)
    return scenario_from_dict(data, "paper")


def fly(scenario: sn.Scenario, rate: float) -> tuple[np.ndarray, np.ndarray, sn.FollowerBank]:
    """Seconds each tick's ``bank.step`` took, and how many followers rested before it."""
    bank = sn.FollowerBank.from_scenario(scenario, rate=rate)
    period = 1.0 / rate
    ticks = round(scenario.duration * rate)
    pos = scenario.positions - scenario.positions[0]
    took, resting = np.empty(ticks), np.empty(ticks, dtype=np.int64)
    for k in range(ticks):
        resting[k] = int((bank.target[1:] < 0).sum())
        start = time.perf_counter()
        command = bank.step(pos)
        took[k] = time.perf_counter() - start
        pos = pos + period * np.vstack([scenario.leader.velocity_at(k * period), command])
    return took, resting, bank


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--followers", type=int, default=1000)
    parser.add_argument("--duration", type=float, default=200.0)
    parser.add_argument("--rate", type=float, default=50.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=None, help="also write the numbers to this file")
    args = parser.parse_args()
    numba.set_num_threads(1)
    scenario = swarm(args.followers, args.duration)
    fly(scenario.with_changes(duration=0.1), args.rate)  # compile, or load the cache
    best = None
    for _ in range(args.repeat):
        took, resting, bank = fly(scenario, args.rate)
        if best is None or took.sum() < best[0].sum():
            best = took, resting, bank
    took, resting, bank = best
    n = scenario.n
    rows = {
        "whole flight": took,
        "with followers at rest": took[resting > 0],
        "every follower following": took[resting == 0],
    }
    print(f"{n} followers, {len(took)} ticks at {args.rate:g} Hz, best of {args.repeat}")
    numbers = {}
    for name, part in rows.items():
        rate = n * len(part) / part.sum() if len(part) else float("nan")
        numbers[name] = {"ticks": len(part), "follower_ticks_per_s": rate}
        print(f"  {name:26s} {len(part):6d} ticks  {rate:12.4g} follower-ticks/s")
    print(f"  followers with a target at the end: {int((bank.target[1:] >= 0).sum())} of {n}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"followers": n, "rate_hz": args.rate, "runs": numbers, **describe()}, handle)


if __name__ == "__main__":
    main()
