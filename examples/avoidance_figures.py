"""The README's figures of avoidance: the paper run with and without ``[avoidance] distance =
0.3`` (the least distance between two agents over time), and the run through
examples/obstacle_field.toml (its trajectories among the obstacles, and its least pair
distance, as ``swarmnav run`` draws them in fig9_obstacles.png and fig8_min_pair_distance.png).

python examples/avoidance_figures.py [OUT]   (default: the working folder; the README's
                                              figures are made with OUT = docs/figures)
"""

import sys
from pathlib import Path

import swarmnav as sn
from swarmnav.scenario.scenario import builtin_text
from swarmnav.viz.figures import plot_min_pair_distance, plot_min_pair_distances, plot_obstacles

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)

paper = sn.simulate(sn.load_scenario("paper"))
text = builtin_text("paper") + "\n[avoidance]\ndistance = 0.3\n"
avoiding = sn.simulate(sn.parse_scenario(text, "paper with [avoidance]"))
field = sn.simulate(sn.load_scenario(Path(__file__).with_name("obstacle_field.toml")))

runs = {"paper": paper, "paper, [avoidance] distance = 0.3 m": avoiding}
figures = {
    "avoidance_paper_min_pair_distance.png": plot_min_pair_distances(runs),
    "obstacle_field_fig9_obstacles.png": plot_obstacles(field),
    "obstacle_field_fig8_min_pair_distance.png": plot_min_pair_distance(field),
}
for name, figure in figures.items():
    figure.savefig(out / name, dpi=120)
    print(f"wrote {out / name}")

for label, result in {**runs, "obstacle field": field}.items():
    report = result.report
    held = ", ".join(n for n, g in report["guarantees"].items() if g["held"])
    entry = report["avoidance"]
    closest = entry["min_pair_distance"] if entry else result.min_pair_distance.min()
    print(f"{label}: least pair distance {closest:.4f} m; held: {held}")
    if entry and entry["min_obstacle_distance"]:
        least = min(o["distance"] for o in entry["min_obstacle_distance"])
        print(f"{label}: least distance to an obstacle {least:.4f} m")
