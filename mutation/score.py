"""The mutation score per module of a cosmic-ray session (``make mutate`` prints it).

Usage: ``python mutation/score.py SESSION.sqlite... [--survivors FILE] [--equivalent TOML]
[--reset]``; with several sessions, each module is scored from the last one that mutated it.
A mutant is killed when a test failed or it ran past the timeout. Skipped mutants do not
count: the operators left out in ``mutation/cosmic-ray.toml``, and the compile flags of
``@njit(...)`` lines (:func:`compile_flag`; ``mutation/filter_flags.py`` skips them before a
run, and this applies the same rule to a session made before it). A survivor is judged
equivalent when ``mutation/equivalent.toml`` lists it (by module and the stripped text of
the diff's removed and added line, so an entry outlives line shifts) or its diff is empty
(the mutated number prints as the original). Prints per module the killed, the mutants, the
judged equivalent, killed/mutants and killed/(mutants - equivalent); ``--survivors`` writes
the diff of each survivor not judged equivalent to FILE; ``--reset`` deletes their results, so
that ``MUTATE_RESUME=1`` tests them again.
"""

from __future__ import annotations

import argparse
import sqlite3
import tomllib
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
QUERY = """
SELECT s.module_path, s.operator_name, s.start_pos_row, r.worker_outcome, r.test_outcome, r.diff,
    s.job_id
FROM mutation_specs AS s LEFT JOIN work_results AS r ON s.job_id = r.job_id
"""


def compile_flag(line: str) -> bool:
    """Whether a mutant on this source line only changes Numba's compile flags
    (``cache``, ``inline``, ``error_model``, ``parallel`` of ``@njit(...)``): the results are
    the same, and with the JIT off (as mutants are tested) nothing is compiled."""
    return line.strip().startswith("@njit(")


def changed_lines(diff: str) -> tuple[str, str]:
    """The stripped text of a mutant's removed and added line (empty if none)."""
    lines = diff.splitlines()
    removed = [x[1:] for x in lines if x.startswith("-") and not x.startswith("---")]
    added = [x[1:] for x in lines if x.startswith("+") and not x.startswith("+++")]
    return " ".join(x.strip() for x in removed), " ".join(x.strip() for x in added)


def load_equivalent(path: Path) -> set[tuple[str, str, str]]:
    """``(module, before, after)`` of each ``[[mutant]]`` judged equivalent in ``path``."""
    if not path.exists():
        return set()
    entries = tomllib.loads(path.read_text(encoding="utf-8")).get("mutant", [])
    return {(e["module"], e["before"].strip(), e["after"].strip()) for e in entries}


class Sources:
    """Source lines of the mutated modules, read once each (relative to ``root``)."""

    def __init__(self, root: Path) -> None:
        self.root, self.lines = root, {}

    def line(self, module: str, row: int) -> str:
        if module not in self.lines:
            path = self.root / module
            self.lines[module] = path.read_text().splitlines() if path.exists() else []
        lines = self.lines[module]
        return lines[row - 1] if 0 < row <= len(lines) else ""


def tally(rows, equivalent: set, sources: Sources):
    """Counters of killed, mutants, equivalent and pending per module, and the survivors not
    judged equivalent as ``(module, line, operator, worker, diff, job_id)``."""
    killed, total, judged, pending = Counter(), Counter(), Counter(), Counter()
    survivors = []
    for module, operator, line, worker, test, diff, job in rows:
        removed, added = changed_lines(diff or "")
        if worker == "SKIPPED" or compile_flag(removed if diff else sources.line(module, line)):
            continue
        if worker is None:
            pending[module] += 1
            continue
        total[module] += 1
        if worker == "TIMEOUT" or test == "KILLED":
            killed[module] += 1
        elif (not removed and not added) or (module, removed, added) in equivalent:
            judged[module] += 1
        else:
            survivors.append((module, line, operator, worker, diff or "", job))
    return killed, total, judged, pending, survivors


def percent(part: int, whole: int) -> float:
    return 100.0 * part / whole if whole else float("nan")


def report(killed: Counter, total: Counter, judged: Counter, pending: Counter) -> None:
    head = ("killed", "mutants", "equiv", "score", "w/o eq", "pending")
    print(f"{'module':44} " + " ".join(f"{h:>7}" for h in head))
    modules = sorted(total.keys() | pending.keys())
    for name, keys in [*((m, [m]) for m in modules), ("all", modules)]:
        k, t, e, p = (sum(c[m] for m in keys) for c in (killed, total, judged, pending))
        print(
            f"{name:44} {k:7d} {t:7d} {e:7d} {percent(k, t):6.1f}% {percent(k, t - e):6.1f}% {p:7d}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "sessions",
        nargs="+",
        metavar="SESSION",
        help="later sessions replace earlier ones' modules",
    )
    parser.add_argument("--survivors", help="write the diffs of survivors not judged equivalent")
    parser.add_argument("--equivalent", type=Path, default=ROOT / "mutation" / "equivalent.toml")
    parser.add_argument("--root", type=Path, default=ROOT, help="where the mutated sources are")
    parser.add_argument(
        "--reset",
        action="store_true",
        help="forget the results of survivors not judged equivalent, so that the next"
        " MUTATE_RESUME=1 run tests them again with the current tests",
    )
    args = parser.parse_args()
    connections = [
        sqlite3.connect(path if args.reset else f"file:{path}?mode=ro", uri=True)
        for path in args.sessions
    ]
    rows = latest_rows([c.execute(QUERY).fetchall() for c in connections])
    killed, total, judged, pending, survivors = tally(
        [row[1:] for row in rows], load_equivalent(args.equivalent), Sources(args.root)
    )
    report(killed, total, judged, pending)
    if args.survivors:
        with open(args.survivors, "w", encoding="utf-8") as out:
            for module, line, operator, worker, diff, _ in sorted(survivors):
                out.write(f"# {module}:{line} {operator} ({worker})\n{diff}\n")
    if args.reset:
        counted = {(row[-1], row[0]) for row in rows}  # (job, session) of each row scored
        for index, connection in enumerate(connections):
            jobs = [(job,) for *_, job in survivors if (job, index) in counted]
            connection.executemany("DELETE FROM work_results WHERE job_id = ?", jobs)
            connection.commit()
            print(f"reset {len(jobs)} survivors in {args.sessions[index]}")
    for connection in connections:
        connection.close()


def latest_rows(sessions: list[list[tuple]]) -> list[tuple]:
    """The rows of several sessions, each prefixed with its session's index: a module's rows
    come from the last session that mutated it (a later run of modules changed since)."""
    last = {row[0]: index for index, rows in enumerate(sessions) for row in rows}
    return [
        (index, *row)
        for index, rows in enumerate(sessions)
        for row in rows
        if last[row[0]] == index
    ]


if __name__ == "__main__":
    main()
