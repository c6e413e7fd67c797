"""Drive robots with the per-robot controller, as on hardware: each robot gets only what it
senses (ids and displacements of agents within its sensing radius) and returns a command.

Here the "robots" are simulated by explicit Euler; on real robots the sensed displacements
come from the robot's sensors and the command goes to its velocity controller.

    python examples/robot_controller.py
"""

import numpy as np

import swarmnav as sn

scenario = sn.load_scenario("paper").with_changes(duration=10.0)
robots = [
    sn.FollowerController(follower, robot_id=i, seed=scenario.seed)
    for i, follower in enumerate(scenario.followers, start=1)
]
positions = scenario.positions.copy()
for step in range(scenario.steps + 1):
    t = step * scenario.dt
    velocities = np.zeros_like(positions)
    velocities[0] = scenario.leader.velocity_at(t)
    for i, robot in enumerate(robots, start=1):
        offsets = positions - positions[i]
        in_range = np.linalg.norm(offsets, axis=1) <= robot.follower.sensing_radius
        sensed = {j: offsets[j] for j in np.flatnonzero(in_range) if j != i}
        velocities[i] = robot.step(t, sensed, up=(0.0, 0.0, 1.0))
    positions += scenario.dt * velocities

for i, robot in enumerate(robots, start=1):
    target = "leader" if robot.target == 0 else robot.target
    print(f"robot {i}: following {target} since t = {robot.t_select} s, U' = {robot.u_prime:.3f}")
