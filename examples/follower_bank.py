"""A user's own simulator loop on swarmnav's controllers: the FollowerBank.

Each control tick the bank takes every agent's position (row 0 the leader), senses through the
scenario's [sensing] model and returns every follower's velocity command. Here the "simulator"
is a first-order velocity lag (a robot reaches its command in about 0.2 s); replace it with
yours, or with a ground station's tracking.

    python examples/follower_bank.py
"""

from __future__ import annotations

import numpy as np

import swarmnav as sn

RATE = 50.0  # Hz
LAG = 0.2  # s

scenario = sn.load_scenario("paper")
bank = sn.FollowerBank.from_scenario(scenario, rate=RATE)
period = 1.0 / RATE
positions = scenario.positions.copy()
velocities = np.zeros_like(positions)
for tick in range(int(60 * RATE)):  # the first minute of the paper's path
    t = tick * period
    commands = bank.step(positions)
    velocities[0] = scenario.leader.velocity_at(t)  # the leader flies its path
    velocities[1:] += (commands - velocities[1:]) * (1.0 - np.exp(-period / LAG))
    positions = positions + period * velocities

targets = ["-" if j < 0 else ("leader" if j == 0 else str(j)) for j in bank.target[1:]]
print("targets of followers 1-10:", " ".join(targets))
print(f"largest command speed over U_leader: {bank.max_command_speed_ratio.max():.3f}")
