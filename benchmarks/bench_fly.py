"""Real-time factor of ``swarmnav fly``: the paper's ten followers on crazyflow at 50 Hz.

    SCIPY_ARRAY_API=1 python benchmarks/bench_fly.py [--duration S] [--rate HZ] [--leader MODE]

Flies the paper scenario (default its 200 s) on Crazyflie models (``cf21B_500``,
first-principles dynamics, physics at 500 Hz) and prints, apart, the seconds spent starting
(crazyflow's import, the model, JAX's compilation of the simulator step, the ideal run) and
the seconds flying, and the real-time factor of the flight alone (simulated seconds per wall
second). The aim is at least 10x real time. Needs the extra ``swarmnav[flight]``.
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("SCIPY_ARRAY_API", "1")  # before anything imports SciPy

from machine import describe

import swarmnav as sn
from swarmnav.flight.fly import fly


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--rate", type=float, default=50.0)
    parser.add_argument("--leader", choices=("path", "drone"), default="path")
    parser.add_argument("--json", default=None, help="also write the numbers to this file")
    args = parser.parse_args()
    scenario = sn.load_scenario("paper")
    flight = fly(scenario, rate=args.rate, duration=args.duration, leader=args.leader)
    duration = flight.result.scenario.duration
    comparison = flight.comparison
    numbers = {
        "drones": scenario.n + (args.leader == "drone"),
        "rate_hz": args.rate,
        "simulated_s": duration,
        "start_s": flight.start_s,
        "fly_s": flight.fly_s,
        "real_time_factor": duration / flight.fly_s,
        "targets_agree": comparison["targets_agree"],
        "max_t_select_difference_s": comparison["max_t_select_difference_s"],
        "max_speed_ratio": comparison["max_speed_ratio"],
        "max_accel_ratio": comparison["max_accel_ratio"],
        "connected_always": flight.result.violations["connectivity"] is None,
    }
    print(f"{numbers['drones']} drones at {args.rate:g} Hz, {duration:g} s simulated")
    print(f"  start (import, model, JIT, ideal run) {flight.start_s:8.2f} s")
    print(f"  flying                                {flight.fly_s:8.2f} s")
    print(f"  real-time factor (flight alone)       {numbers['real_time_factor']:8.1f} x")
    print(
        f"  targets as the ideal run: {numbers['targets_agree']}, selection times within "
        f"{numbers['max_t_select_difference_s']:.3g} s; max |u|/U_L "
        f"{numbers['max_speed_ratio']:.3f}, max |du/dt|/A {numbers['max_accel_ratio']:.3f}; "
        f"connected always: {numbers['connected_always']}"
    )
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({**numbers, **describe()}, handle)


if __name__ == "__main__":
    main()
