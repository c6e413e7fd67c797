"""Load a scenario, simulate it, and read the guarantees from the report.

python examples/quickstart.py [SCENARIO]   (default: examples/two_followers.toml)
"""

import sys
from pathlib import Path

import swarmnav as sn

scenario_path = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).with_name("two_followers.toml")
scenario = sn.load_scenario(scenario_path)
print(f"leader speed bound U_leader = {scenario.leader_speed_bound:.4f} m/s")
for number, follower in enumerate(scenario.followers, start=1):
    print(f"follower {number}: {follower.gains}")

result = sn.simulate(scenario)
report = result.report
for name, guarantee in report["guarantees"].items():
    print(f"{name:13s} held={guarantee['held']} max ratio={guarantee.get('max_ratio')}")
for follower in report["followers"]:
    print(
        f"follower {follower['number']}: target {follower['target']}, selected at "
        f"{follower['t_select']} s, max r/rho {follower['max_distance_ratio']}"
    )
