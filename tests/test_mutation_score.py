"""mutation/score.py's counting, on a tiny synthetic cosmic-ray session."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODULE = "src/pkg/mod.py"
SOURCE = "import math\n\n@njit(cache=True)\ndef f(x):\n    return x + 1 if x > 0 else -x\n"


def _diff(before: str, after: str) -> str:
    return (
        f"--- mutation diff ---\n--- a/{MODULE}\n+++ b/{MODULE}\n@@ -1,3 +1,3 @@\n"
        f" def f(x):\n-{before}\n+{after}\n \n"
    )


BODY = "    return x + 1 if x > 0 else -x"
ROWS = [  # (row, worker outcome, test outcome, diff)
    (5, "NORMAL", "KILLED", _diff(BODY, BODY.replace("+ 1", "- 1"))),
    (5, "TIMEOUT", None, _diff(BODY, BODY.replace("+ 1", "+ 2"))),
    (5, "NORMAL", "SURVIVED", _diff(BODY, BODY.replace("> 0", ">= 0"))),  # listed equivalent
    (5, "NORMAL", "SURVIVED", _diff(BODY, BODY.replace("-x", "x"))),  # a true survivor
    (5, "NORMAL", "SURVIVED", "--- mutation diff ---"),  # the number printed as before
    (3, "NORMAL", "SURVIVED", _diff("@njit(cache=True)", "@njit(cache=False)")),  # a flag
    (3, None, None, None),  # a flag, not yet run: its source line says so
    (5, "SKIPPED", None, None),  # an operator left out
    (5, None, None, None),  # pending
]
EQUIVALENT = f"""
[[mutant]]
module = "{MODULE}"
before = "return x + 1 if x > 0 else -x"
after = "return x + 1 if x >= 0 else -x"
why = "f(0) is 1 either way... in this made-up module, the two branches meet at 0"
"""


def _tables(path: Path) -> sqlite3.Connection:
    """An empty session with the two tables score.py reads."""
    db = sqlite3.connect(path)
    db.execute(
        "CREATE TABLE mutation_specs (module_path VARCHAR, operator_name VARCHAR, "
        "start_pos_row INTEGER, job_id VARCHAR)"
    )
    db.execute(
        "CREATE TABLE work_results (worker_outcome VARCHAR, output TEXT, test_outcome VARCHAR, "
        "diff TEXT, job_id VARCHAR)"
    )
    return db


def _session(path: Path) -> None:
    db = _tables(path)
    for job, (row, worker, test, diff) in enumerate(ROWS):
        db.execute("INSERT INTO mutation_specs VALUES (?, 'op', ?, ?)", (MODULE, row, str(job)))
        if worker is not None:
            db.execute(
                "INSERT INTO work_results VALUES (?, '', ?, ?, ?)", (worker, test, diff, str(job))
            )
    db.commit()
    db.close()


def test_score_counts_killed_equivalent_flags_and_pending(tmp_path):
    (tmp_path / "src" / "pkg").mkdir(parents=True)
    (tmp_path / MODULE).write_text(SOURCE)
    (tmp_path / "equivalent.toml").write_text(EQUIVALENT)
    _session(tmp_path / "session.sqlite")
    survivors = tmp_path / "survivors.txt"
    run = subprocess.run(
        [sys.executable, str(ROOT / "mutation" / "score.py"), str(tmp_path / "session.sqlite"),
         "--survivors", str(survivors), "--equivalent", str(tmp_path / "equivalent.toml"),
         "--root", str(tmp_path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    # 5 mutants counted (the flag's two and the skipped one are not): 2 killed, 2 judged
    # equivalent (listed, and the empty diff), 1 pending; 2/5 = 40 %, 2/(5 - 2) = 66.7 %.
    row = next(line for line in run.stdout.splitlines() if line.startswith(MODULE)).split()
    assert row[1:] == ["2", "5", "2", "40.0%", "66.7%", "1"]
    assert run.stdout.splitlines()[-1].split()[1:] == row[1:]
    written = survivors.read_text()
    assert written.count(f"# {MODULE}:5") == 1
    assert "+    return x + 1 if x > 0 else x" in written


def test_reset_forgets_only_the_true_survivors(tmp_path):
    (tmp_path / "src" / "pkg").mkdir(parents=True)
    (tmp_path / MODULE).write_text(SOURCE)
    (tmp_path / "equivalent.toml").write_text(EQUIVALENT)
    session = tmp_path / "session.sqlite"
    _session(session)
    subprocess.run(
        [sys.executable, str(ROOT / "mutation" / "score.py"), str(session), "--reset",
         "--equivalent", str(tmp_path / "equivalent.toml"), "--root", str(tmp_path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    db = sqlite3.connect(session)
    kept = {int(job) for (job,) in db.execute("SELECT job_id FROM work_results")}
    db.close()
    # Job 3 (the survivor not judged equivalent) is to be tested again; the rest keep theirs.
    assert kept == {0, 1, 2, 4, 5, 7}


def test_a_later_session_replaces_the_modules_it_mutated(tmp_path):
    (tmp_path / "src" / "pkg").mkdir(parents=True)
    (tmp_path / MODULE).write_text(SOURCE)
    (tmp_path / "equivalent.toml").write_text(EQUIVALENT)
    _session(tmp_path / "old.sqlite")
    db = _tables(tmp_path / "new.sqlite")  # the module mutated again: 1 of 1 killed
    db.execute("INSERT INTO mutation_specs VALUES (?, 'op', 5, 'new')", (MODULE,))
    db.execute("INSERT INTO work_results VALUES ('NORMAL', '', 'KILLED', ?, 'new')", (ROWS[0][3],))
    db.commit()
    db.close()
    run = subprocess.run(
        [sys.executable, str(ROOT / "mutation" / "score.py"), str(tmp_path / "old.sqlite"),
         str(tmp_path / "new.sqlite"), "--equivalent", str(tmp_path / "equivalent.toml"),
         "--root", str(tmp_path)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    row = next(line for line in run.stdout.splitlines() if line.startswith(MODULE)).split()
    assert row[1:] == ["1", "1", "0", "100.0%", "100.0%", "0"]
