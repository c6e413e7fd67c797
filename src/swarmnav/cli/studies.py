"""Commands that run and summarise many runs (registered on :data:`swarmnav.cli.app`).

``swarmnav sweep`` runs a sweep file into a results folder (resumable), ``swarmnav
summarize`` prints and plots it, ``swarmnav sweep-point`` writes one run's scenario file.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from ..util.errors import Terminated
from .app import (
    EXIT_BROKEN,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TERMINATED,
    FLAG,
    BadInput,
    ProgressBar,
    Quiet,
    app,
)

ResultsFolder = Annotated[
    Path,
    typer.Option("--out", "-o", metavar="DIR", help="Results folder (created; reused to resume)."),
]
Workers = Annotated[
    int | None,
    typer.Option(
        "--workers",
        "-w",
        metavar="N",
        min=1,
        help="Local processes (default: every core); ignored with --scheduler.",
    ),
]
Scheduler = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler address (tcp://HOST:8786): run on that cluster.",
    ),
]
Backend = Annotated[
    str,
    typer.Option(
        "--backend",
        metavar="NAME",
        help="What each run runs on: integrator (the robots as the scenario models them) or "
        "crazyflow (flown on simulated quadrotors, like swarmnav fly; needs swarmnav[flight]).",
    ),
]
"""The options of every resumable command that runs many runs."""

SweepArgument = Annotated[
    Path, typer.Argument(metavar="SWEEP_FILE", help="Sweep TOML file.", show_default=False)
]


@app.command()
def sweep(
    sweep_file: SweepArgument,
    out: ResultsFolder,
    workers: Workers = None,
    scheduler: Scheduler = None,
    batch: Annotated[
        int | None,
        typer.Option(
            "--batch", min=1, metavar="N", help="Runs per task (default: about 1 s of work)."
        ),
    ] = None,
    retry_failed: Annotated[
        bool, typer.Option("--retry-failed", **FLAG, help="Run the failed runs again.")
    ] = False,
    backend: Backend = "integrator",
    quiet: Quiet = False,
    max_runs: Annotated[
        int | None,
        typer.Option(
            "--max-runs",
            min=1,
            metavar="N",
            help="Refuse sweeps of more runs than this (default 1,000,000).",
        ),
    ] = None,
) -> None:
    """Run SWEEP_FILE: one row per run appended to OUT/runs/ (Parquet parts) as runs finish.

    Running the same command again skips the runs already recorded and finishes the rest. A
    run that fails is recorded with its message and does not stop the sweep; the failed runs
    are listed at the end with their run ids (p003-r1: point 3, repeat 1). Exit status 0
    when every run is recorded and none failed, 1 when some failed, 2 on bad input, 130 when
    interrupted (finished runs are kept). With --backend crazyflow every run is a flight
    (at its control.rate, else 50 Hz); faults, actuation and simulation.dt are refused.
    """
    from dataclasses import replace

    from ..studies.backend import check_backend
    from ..studies.runner import MAX_RUNS, run_sweep
    from ..studies.sweep import load_sweep_file

    check_workers(workers)
    check_backend(backend)
    spec = replace(load_sweep_file(sweep_file), backend=backend)
    show = _Display(enabled=not quiet)
    with resumable("sweep", show, quiet):
        state = run_sweep(
            spec, out, workers, scheduler, batch, retry_failed, show.update, max_runs or MAX_RUNS
        )
    if not quiet:
        _print_failures(out)
        print(f"{spec.spec.name}: {show.line()}; results in {out} (swarmnav summarize {out})")
    raise typer.Exit(EXIT_BROKEN if state.failed else EXIT_OK)


MAX_WORKERS_PER_CORE = 4
"""``--workers`` may ask for up to this many processes per core."""


def check_workers(workers: int | None) -> None:
    """``--workers`` at most :data:`MAX_WORKERS_PER_CORE` per core, else :class:`BadInput`."""
    from ..studies.worker import cores

    if workers is not None and workers > MAX_WORKERS_PER_CORE * cores():
        raise BadInput(
            f"--workers: at most {MAX_WORKERS_PER_CORE} per core, {MAX_WORKERS_PER_CORE * cores()}"
            f" here (got {workers})"
        )


@contextmanager
def resumable(what: str, show: Any, quiet: bool) -> Iterator[None]:
    """Run the body of a resumable command (``what``: its name) with the progress display
    ``show`` (``line()``, ``stop()``): when interrupted, say how far it got and exit 130
    (SIGINT) or 143 (SIGTERM); finished runs are kept."""
    try:
        yield
    except KeyboardInterrupt as error:  # SIGINT, or SIGTERM (Terminated) from the entry point
        show.stop()
        if not quiet:
            print(
                f"swarmnav: {what} interrupted: {show.line()}; run it again to finish",
                file=sys.stderr,
            )
        status = EXIT_TERMINATED if isinstance(error, Terminated) else EXIT_INTERRUPTED
        raise typer.Exit(status) from None
    finally:
        show.stop()


FAILURES_SHOWN = 20
"""Failed runs listed at the end of a sweep (all are in the results)."""


def _print_failures(out: Path) -> None:
    """List the failed runs recorded in ``out``: run id and message, one line each."""
    from ..studies.store import load_sweep

    frame = load_sweep(out)
    failed = frame[frame["status"] == "failed"]
    if failed.empty:
        return
    print(f"{len(failed)} failed run(s) (replay one with swarmnav sweep-point SWEEP_FILE RUN_ID):")
    for run, error in zip(failed["run_id"][:FAILURES_SHOWN], failed["error"], strict=False):
        print(f"  {run}: {' '.join(str(error).split())}")
    if len(failed) > FAILURES_SHOWN:
        print(f"  ... and {len(failed) - FAILURES_SHOWN} more (swarmnav.load_sweep({str(out)!r}))")


class RunsDisplay:
    """Progress of a command that runs many runs: the bar on a terminal, ``line()`` for a
    summary of how far it got. Subclasses say what ``update(state)`` prints elsewhere;
    ``state`` has ``done``, ``total``, ``skipped``, ``failed`` and ``wall_seconds``."""

    def __init__(self, name: str, enabled: bool) -> None:
        self.enabled = enabled
        self.state: Any = None
        self.bar = ProgressBar(name, "runs", enabled=enabled and sys.stderr.isatty(), delay=0)

    def line(self) -> str:
        s = self.state
        if s is None:
            return "nothing run"
        text = f"{s.skipped + s.done}/{s.total} runs recorded ({s.done} now, {s.failed} failed"
        return text + f", {s.skipped} already there), {s.wall_seconds:.1f} s"

    def stop(self) -> None:
        self.bar.stop()


class _Display(RunsDisplay):
    """Progress of a sweep: the bar on a terminal, a line per tenth elsewhere."""

    def __init__(self, enabled: bool) -> None:
        super().__init__("sweep", enabled)
        self.tenth = 0

    def update(self, state: Any) -> None:
        self.state = state
        todo = state.total - state.skipped
        self.bar.update(state.done, todo, failed=state.failed)
        if (
            self.enabled
            and not sys.stderr.isatty()
            and todo
            and state.done * 10 // todo > self.tenth
        ):
            self.tenth = state.done * 10 // todo
            print(f"swarmnav: sweep {self.line()}", file=sys.stderr, flush=True)


@app.command()
def summarize(
    folder: Annotated[Path, typer.Argument(metavar="DIR", help="Results folder of a sweep.")],
    plots: Annotated[
        bool, typer.Option("--plots/--no-plots", **FLAG, help="Write the figures.")
    ] = True,
) -> None:
    """Summarise a sweep: a table and a figure per swept parameter.

    Tables: connectivity kept (share of runs, with a 95 % Wilson interval), maxima of the
    three ratios, closest approach of two agents, swarm extent. Each is printed and written
    as CSV, and each figure against each parameter as PNG, into FOLDER/summary/.
    """
    from ..studies.store import load_sweep
    from ..studies.summary import summary_tables, write_summary

    frame = load_sweep(folder)
    console = Console()
    name = frame.attrs["sweep"].get("name", str(folder))
    done = int((frame["status"] == "done").sum())
    console.print(f"[bold]{name}[/]: {len(frame)} runs, {done} done, {len(frame) - done} failed")
    for parameter, table in summary_tables(frame).items():
        console.print(_rich_table(parameter, table))
    console.print(_LEGEND)
    written = write_summary(frame, folder / "summary", plots)
    console.print(f"wrote {len(written)} files to {folder / 'summary'}")


_COLUMNS = {
    "distance_max_ratio": "r/rho",
    "speed_max_ratio": "u/U_L",
    "acceleration_max_ratio": "du/A",
    "min_agent_distance": "min d [m]",
    "extent_mean": "extent [m]",
}
_LEGEND = (
    "kept: share of runs that stayed leader semi-connected, with its 95 % Wilson interval; "
    "maxima of r/rho, |u|/U_leader and |du/dt|/A; min d: closest two agents came (m); "
    "extent: swarm extent (largest follower distance from the centroid, m), mean over runs "
    "of its time mean"
)


def _rich_table(parameter: str, table: Any) -> Table:
    rich = Table(
        "value",
        "runs",
        "fail",
        "kept",
        "95% CI",
        *_COLUMNS.values(),
        title=parameter,
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        padding=(0, 1, 0, 0),
        show_edge=False,
    )
    for value, row in table.iterrows():
        interval = f"{row['kept_low']:.2f}-{row['kept_high']:.2f}"
        numbers = (_fmt(row[k]) for k in _COLUMNS)
        rich.add_row(
            _fmt(value),
            str(int(row["runs"])),
            str(int(row["failed"])),
            f"{row['kept']:.2f}",
            interval,
            *numbers,
        )
    return rich


def _fmt(value: Any) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


@app.command("sweep-point")
def sweep_point(
    sweep_file: SweepArgument,
    run: Annotated[
        str,
        typer.Argument(metavar="RUN_ID", help="Run id (or a unique prefix), as in the results."),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", metavar="FILE", help="Scenario file to write (default: stdout)."
        ),
    ] = None,
) -> None:
    """Write the scenario file of one run of SWEEP_FILE (replay it with swarmnav run).

    Generated followers, placement and leader path are written out in full.
    """
    from ..studies.sweep import load_sweep_file
    from ..util.atomic import atomic_path
    from ..util.toml import dumps

    spec = load_sweep_file(sweep_file)
    chosen = spec.find(run)
    text = f"# {spec.spec.source}: run {chosen.run_id} (point {chosen.point}, "
    text += f"repeat {chosen.repeat})\n" + dumps(spec.scenario_dict(chosen))
    if out is None:
        sys.stdout.write(text)
        return
    with atomic_path(out) as temporary:
        temporary.write_text(text)
