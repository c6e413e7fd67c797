"""Drive robots with the per-robot controller, as on hardware: each robot gets only what it
senses (ids and displacements of agents within its sensing radius) and returns a command.

Here the "robots" are simulated by explicit Euler; on real robots the sensed displacements
come from the robot's sensors and the command goes to its velocity controller. Each robot
also runs the safety filter of ``[avoidance] distance = 0.5`` with a ball on robot 8's way:
it is told its own position (in the ball's frame) and which of its neighbours follow a target
(they take half of the avoidance).

    python examples/robot_controller.py
"""

import numpy as np

import swarmnav as sn
from swarmnav.method.avoidance import Avoidance, Obstacle

scenario = sn.load_scenario("paper").with_changes(duration=10.0)
ball = Obstacle("sphere", {"center": (-1.6, -0.73, 0.02), "radius": 0.3})  # robot 8 at 9.5 s
avoidance = Avoidance(distance=0.5, obstacles=(ball,))  # keep 0.5 m from agents and the ball
robots = [
    sn.FollowerController(
        follower,
        robot_id=i,
        seed=scenario.seed,
        avoidance=avoidance,
        speed_bound=scenario.leader_speed_bound,  # |command| <= U_leader when filtered
    )
    for i, follower in enumerate(scenario.followers, start=1)
]
positions = scenario.positions.copy()
filtered = np.zeros(len(robots), dtype=int)
for step in range(scenario.steps + 1):
    t = step * scenario.dt
    velocities = np.zeros_like(positions)
    velocities[0] = scenario.leader.velocity_at(t)
    following = {i for i, robot in enumerate(robots, start=1) if robot.target is not None}
    for i, robot in enumerate(robots, start=1):
        offsets = positions - positions[i]
        in_range = np.linalg.norm(offsets, axis=1) <= robot.follower.sensing_radius
        sensed = {j: offsets[j] for j in np.flatnonzero(in_range) if j != i}
        velocities[i] = robot.step(
            t, sensed, up=(0.0, 0.0, 1.0), position=positions[i], following=following
        )
        filtered[i - 1] += robot.filter_active
    positions += scenario.dt * velocities

clearance = np.linalg.norm(positions[8] - ball.values["center"]) - ball.values["radius"]

for i, robot in enumerate(robots, start=1):
    target = "leader" if robot.target == 0 else robot.target
    print(
        f"robot {i}: following {target} since t = {robot.t_select} s, U' = {robot.u_prime:.3f},"
        f" filter acted at {filtered[i - 1]} ticks"
    )
print(f"robot 8 ends {clearance:.3f} m from the ball")
