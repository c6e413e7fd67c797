"""Regenerate ``paper.json``, the pinned figures of the paper run (run this deliberately).

    python tests/golden/make_paper_golden.py

The paper scenario (built-in ``paper``: Table 1, 200 s at dt = 1 ms) is run twice: by the
compiled engine and by the NumPy reference engine, which shares no code with it beyond the
scenario's numbers. The figures are written only when both runs agree (targets exactly,
every other figure to 1e-9), so each pinned number is what two independent implementations
of docs/method.md computed. ``tests/test_golden.py`` holds the engine to them.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import swarmnav as sn
from swarmnav.engine.reference import simulate_reference

HERE = Path(__file__).resolve().parent
PER_FOLLOWER = ("t_select", "max_distance_ratio", "min_distance", "max_speed_ratio")


def figures(result: sn.SimulationResult) -> dict:
    """What is pinned: per follower its target, selection time, maxima and minimum; the
    order of selection; the tree depth and the closest pair; each guarantee's outcome."""
    report = result.report
    order = sorted(range(1, result.scenario.n + 1), key=lambda i: result.t_select[i])
    return {
        "selection_order": order,
        "followers": [
            {key: f[key] for key in ("number", "target", *PER_FOLLOWER, "max_accel_ratio")}
            for f in report["followers"]
        ],
        "guarantees": {
            name: {k: v for k, v in entry.items() if k in ("held", "max_ratio", "min_distance")}
            for name, entry in report["guarantees"].items()
        },
        "max_tree_depth": report["metrics"]["max_tree_depth"],
        "min_pair_distance": report["metrics"]["min_pair_distance"],
        "min_pair_distance_time": report["metrics"]["min_pair_distance_time"],
    }


def agree(a, b, path="") -> list[str]:
    if isinstance(a, dict):
        return [p for k in a for p in agree(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list):
        return [
            p
            for k, (x, y) in enumerate(zip(a, b, strict=True))
            for p in agree(x, y, f"{path}[{k}]")
        ]
    if isinstance(a, float) and not math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9):
        return [f"{path}: {a!r} != {b!r}"]
    if not isinstance(a, float) and a != b:
        return [f"{path}: {a!r} != {b!r}"]
    return []


def main() -> int:
    scenario = sn.load_scenario("paper")
    compiled = figures(sn.simulate(scenario))
    reference = figures(simulate_reference(scenario))
    problems = agree(compiled, reference)
    if problems:
        print("the engine and the reference disagree; nothing written:", *problems, sep="\n  ")
        return 1
    out = HERE / "paper.json"
    out.write_text(json.dumps(compiled, indent=2) + "\n")
    print(f"wrote {out} (engine and reference agree)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
