"""Mark the mutants of Numba's compile flags skipped in a cosmic-ray session (run.sh).

Usage, from the folder the session's module paths are relative to:
``python mutation/filter_flags.py SESSION.sqlite``. A pending mutant whose first line is an
``@njit(...)`` decorator (``cache=True`` -> ``False`` and the like) only changes how Numba
compiles, never a result, and with the JIT off nothing is compiled: it is marked skipped,
as ``cr-filter-operators`` marks the operators left out. ``mutation/score.py`` applies the
same rule (:func:`score.compile_flag`) to sessions made without this filter.
"""

from __future__ import annotations

import sys
from pathlib import Path

from cosmic_ray.work_db import use_db
from cosmic_ray.work_item import WorkerOutcome, WorkResult
from score import Sources, compile_flag


def main() -> int:
    sources = Sources(Path.cwd())
    with use_db(sys.argv[1]) as db:
        for item in list(db.pending_work_items):
            if any(
                compile_flag(sources.line(str(m.module_path), m.start_pos[0]))
                for m in item.mutations
            ):
                db.set_result(
                    item.job_id,
                    WorkResult(output="Compile flag", worker_outcome=WorkerOutcome.SKIPPED),
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
