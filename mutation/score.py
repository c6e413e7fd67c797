"""The mutation score per module of a cosmic-ray session (``make mutate`` prints it).

Usage: ``python mutation/score.py SESSION.sqlite [--survivors FILE]``. A mutant is killed when
a test failed or it ran past the timeout; skipped mutants (operators left out in
``mutation/cosmic-ray.toml``) do not count. ``--survivors`` writes each surviving mutant's
diff to FILE.
"""

from __future__ import annotations

import argparse
import sqlite3
from collections import Counter

QUERY = """
SELECT s.module_path, s.operator_name, s.start_pos_row, r.worker_outcome, r.test_outcome, r.diff
FROM mutation_specs AS s LEFT JOIN work_results AS r ON s.job_id = r.job_id
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("session")
    parser.add_argument("--survivors", help="write the surviving mutants' diffs here")
    args = parser.parse_args()
    rows = sqlite3.connect(args.session).execute(QUERY).fetchall()
    killed, total, pending = Counter(), Counter(), Counter()
    survivors = []
    for module, operator, line, worker, test, diff in rows:
        if worker == "SKIPPED":
            continue
        if worker is None:
            pending[module] += 1
            continue
        total[module] += 1
        if worker == "TIMEOUT" or test == "KILLED":
            killed[module] += 1
        else:
            survivors.append((module, line, operator, worker, diff or ""))
    print(f"{'module':48} {'killed':>7} {'mutants':>8} {'score':>7} {'pending':>8}")
    for module in sorted(total.keys() | pending.keys()):
        score = 100.0 * killed[module] / total[module] if total[module] else float("nan")
        print(
            f"{module:48} {killed[module]:7d} {total[module]:8d} {score:6.1f}% {pending[module]:8d}"
        )
    all_killed, all_total = sum(killed.values()), sum(total.values())
    score = 100.0 * all_killed / all_total if all_total else float("nan")
    print(f"{'all':48} {all_killed:7d} {all_total:8d} {score:6.1f}% {sum(pending.values()):8d}")
    if args.survivors:
        with open(args.survivors, "w", encoding="utf-8") as out:
            for module, line, operator, worker, diff in sorted(survivors):
                out.write(f"# {module}:{line} {operator} ({worker})\n{diff}\n")


if __name__ == "__main__":
    main()
