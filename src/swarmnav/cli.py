"""The ``swarmnav`` command line: a thin layer over the library.

Exit status: 0 done and every guarantee held; 1 done but a guarantee broke; 2 bad input.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from .errors import ParameterError, SwarmnavError
from .placement import assumption1_problems
from .scenario import Scenario, builtin_names, load_scenario, summarize

app = typer.Typer(
    name="swarmnav",
    help=(
        "Decentralized navigation of heterogeneous robot swarms in 3D. SCENARIO is a TOML "
        "file or the name of a built-in scenario (see `swarmnav scenarios`). Exit status: 0 "
        "every guarantee held, 1 a guarantee broke, 2 bad input."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

EXIT_OK, EXIT_BROKEN, EXIT_BAD_INPUT = 0, 1, 2
ScenarioArgument = Annotated[
    str, typer.Argument(help="Scenario TOML file or built-in name.", show_default=False)
]


class BadInput(Exception):
    """Raised inside commands for input the user must fix (one line, exit 2)."""


_USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
"""The command-line parser's usage error (Typer bundles its own click)."""


def main() -> None:
    """Entry point of the ``swarmnav`` script."""
    try:
        status = app(standalone_mode=False)
    except _USAGE_ERROR as error:
        if error.ctx is not None and type(error).__name__ == "NoArgsIsHelpError":
            print(error.ctx.get_help())
            raise SystemExit(0) from None
        where = f"{error.ctx.command_path}: " if error.ctx is not None else ""
        hint = f" (see {error.ctx.command_path} --help)" if error.ctx is not None else ""
        _fail(" ".join(f"{where}{error.format_message()}{hint}".split()))
    except typer.Abort:
        print("swarmnav: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
    except (SwarmnavError, BadInput) as error:
        _fail(str(error))
    except OSError as error:
        _fail(f"{error.filename or ''}: {error.strerror or error}")
    except KeyboardInterrupt:
        print("swarmnav: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
    raise SystemExit(status if isinstance(status, int) else 0)


def _fail(message: str) -> None:
    print(f"swarmnav: error: {message}", file=sys.stderr)
    raise SystemExit(EXIT_BAD_INPUT)


@app.command()
def run(
    scenario: ScenarioArgument,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder (created).")],
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing.")] = False,
    stream: Annotated[
        bool | None,
        typer.Option(
            "--stream/--no-stream",
            help="Stream frames to OUT/trajectory.h5 as they are recorded (default: when they "
            "would take more than 256 MiB of memory) instead of writing trajectory.npz.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Simulate SCENARIO; write report.json, trajectory.npz and the Fig. 5 figures to OUT.

    Exit status 0 when every guarantee held, 1 when one broke (report.json says which,
    where and when), 2 on bad input (nothing is written).
    """
    from .engine import simulate
    from .runio import save_run

    sc = load_scenario(scenario)
    _prepare_out(out)
    sink = _frame_sink(sc, out, stream)
    with _Progress(enabled=not quiet and sys.stderr.isatty()) as update:
        result = simulate(sc, progress=update, frames_to=sink)
    save_run(result, out)
    if not quiet:
        _print_summary(result, out)
    raise typer.Exit(EXIT_OK if result.held else EXIT_BROKEN)


STREAM_BYTES = 256 * 2**20


def _frame_sink(sc: Scenario, out: Path, stream: bool | None) -> Any:
    """An HDF5 frame stream in ``out`` when asked, or when frames would not fit comfortably
    in memory; None (memory) otherwise."""
    from .engine import frames_between
    from .framestore import HDF5Frames, frame_bytes

    n_frames = frames_between(0, sc.steps + 1, sc.steps, sc.record_every)
    if stream is None:
        stream = frame_bytes(sc.n + 1, n_frames) > STREAM_BYTES
    if not stream:
        return None
    for stale in out.glob(".trajectory.h5.*"):
        stale.unlink()
    return HDF5Frames(out / f".trajectory.h5.{os.getpid()}", sc.n + 1)


def _prepare_out(out: Path) -> None:
    """Create the ``--out`` folder before any work, or explain in one line why it cannot be."""
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out}: is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise BadInput(f"--out {out}: cannot create the folder ({error.strerror})") from None


@app.command()
def check(
    scenario: ScenarioArgument,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object on stdout.")] = False,
) -> None:
    """Validate SCENARIO only: the leader bound, each follower's gains and Assumption 1.

    Exit status 0 when valid, 2 when not (Assumption 1 problems are listed as well).
    """
    sc = load_scenario(scenario, check_placement=False)
    problems = assumption1_problems(sc.positions, sc.followers)
    summary = _check_summary(sc, problems)
    if as_json:
        print(json.dumps(summary, indent=2))
    else:
        _print_check(sc, summary)
    if problems:
        _fail(f"{sc.source}: followers: Assumption 1 violated: " + summarize(problems))


@app.command()
def generate(
    n: Annotated[int, typer.Option("--n", min=1, help="Number of followers.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="File to write (.csv or .parquet).")],
    seed: Annotated[
        int, typer.Option("--seed", min=0, help="Seed of parameters and placement.")
    ] = 0,
    planar: Annotated[
        bool, typer.Option("--planar", help="Place every follower at z = 0.")
    ] = False,
    ranges: Annotated[
        list[str] | None,
        typer.Option(
            "--range",
            help="Override a parameter's range, as NAME=LOW,HIGH (repeatable); the three "
            "inner radii take fractions of the next larger radius.",
        ),
    ] = None,
) -> None:
    """Write a random heterogeneous swarm with a valid placement (Assumption 1) to OUT.

    Columns: the follower keys and x, y, z; use it as `[followers] file = "OUT"`.
    """
    from .swarmfile import random_swarm, write_swarm

    overrides = dict(_parse_range(text) for text in ranges or [])
    try:
        table = random_swarm(n, seed=seed, planar=planar, **overrides)
    except ParameterError as error:
        raise BadInput(f"--range {error.field}: {error.rule}") from None
    write_swarm(table, out)
    print(f"wrote {n} followers to {out}")


def _parse_range(text: str) -> tuple[str, tuple[float, float]]:
    name, _, bounds = text.partition("=")
    try:
        low, high = (float(v) for v in bounds.split(","))
    except ValueError:
        raise BadInput(f"--range {text!r}: expected NAME=LOW,HIGH") from None
    return name.strip(), (low, high)


@app.command()
def scenarios() -> None:
    """List the built-in scenarios (usable wherever a scenario file is accepted)."""
    for name in builtin_names():
        sc = load_scenario(name)
        print(f"{name:12s} {sc.n:6d} followers  {sc.duration:g} s  {sc.description}")


def _check_summary(sc: Scenario, problems: list[str]) -> dict[str, Any]:
    return {
        "scenario": sc.source,
        "n_followers": sc.n,
        "leader_speed_bound": sc.leader_speed_bound,
        "leader_speed": sc.leader_speed,
        "guarantees_apply": not sc.unsafe,
        "steps": sc.steps,
        "placement_generated": sc.placement_generated,
        "followers": [{"number": i, **vars(f.gains)} for i, f in enumerate(sc.followers, start=1)],
        "assumption1": {"ok": not problems, "problems": problems},
    }


def _print_check(sc: Scenario, summary: dict[str, Any]) -> None:
    console = Console()
    console.print(f"[bold]{sc.source}[/]: {sc.n} followers, {sc.steps} steps of {sc.dt:g} s")
    console.print(
        f"leader speed bound U_leader = min V_i = {sc.leader_speed_bound:.6g} m/s; "
        f"leader speed {sc.leader_speed:.6g} m/s"
        + ("" if not sc.unsafe else " [red](above the bound: guarantees do not apply)[/]")
    )
    table = Table("follower", "h [m]", "V [m/s]", "a [1/s]", "a' [1/s]", "l")
    for entry in summary["followers"][:SUMMARY_ROWS]:
        table.add_row(
            str(entry["number"]),
            *(f"{entry[key]:.6g}" for key in ("h", "V", "a", "a_inner", "l")),
        )
    console.print(table)
    if sc.n > SUMMARY_ROWS:
        console.print(f"(first {SUMMARY_ROWS} of {sc.n} followers; all with --json)")
    problems = summary["assumption1"]["problems"]
    if not problems:
        origin = "generated from the seed" if sc.placement_generated else "given"
        console.print(f"Assumption 1: [green]ok[/] (placement {origin})")
    else:
        console.print("Assumption 1: [red]violated[/]")
        for problem in problems:
            console.print(f"  - {problem}")


def _print_summary(result: Any, out: Path) -> None:
    report = result.report
    console = Console()
    table = Table(
        "follower",
        "target",
        "t_select [s]",
        "max r/rho",
        "min r [m]",
        "max |u|/U_L",
        "max |du/dt|/A",
        title=f"{report['scenario']}: {report['steps']} steps",
    )
    shown = _summary_rows(report["followers"])
    for f in shown:
        table.add_row(
            str(f["number"]),
            "-" if f["target"] is None else str(f["target"]),
            _fmt(f["t_select"]),
            _fmt(f["max_distance_ratio"]),
            _fmt(f["min_distance"]),
            _fmt(f["max_speed_ratio"]),
            _fmt(f["max_accel_ratio"]),
        )
    console.print(table)
    if len(shown) < len(report["followers"]):
        selected = sum(f["target"] is not None for f in report["followers"])
        console.print(
            f"{len(shown)} of {len(report['followers'])} followers shown (those closest to a "
            f"bound); {selected} selected a target; all are in report.json"
        )
    for name, entry in report["guarantees"].items():
        status = "[green]held[/]" if entry["held"] else f"[red]broke[/] {entry['first_violation']}"
        console.print(f"{name:13s} {status}")
    if not report["guarantees_apply"]:
        console.print("[yellow]leader faster than the bound: the guarantees do not apply[/]")
    console.print(f"wrote {out}/report.json, trajectory.npz and figures")


SUMMARY_ROWS = 20


def _summary_rows(followers: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """All followers, or for large swarms the :data:`SUMMARY_ROWS` nearest to a bound."""
    if len(followers) <= SUMMARY_ROWS:
        return followers

    def closeness(f: dict[str, Any]) -> float:
        ratios = (f["max_distance_ratio"], f["max_speed_ratio"], f["max_accel_ratio"])
        return max(r for r in ratios if r is not None) if f["target"] is not None else -1.0

    nearest = sorted(followers, key=closeness, reverse=True)[:SUMMARY_ROWS]
    return sorted(nearest, key=lambda f: f["number"])


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.5g}"


class _Progress:
    """Context manager yielding a progress callback; the bar appears after one second."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.started = time.perf_counter()
        self.bar: Progress | None = None
        self.task: Any = None

    def __enter__(self):
        return self.update

    def update(self, done: int, total: int) -> None:
        if not self.enabled or time.perf_counter() - self.started < 1.0:
            return
        if self.bar is None:
            self.bar = Progress(
                TextColumn("simulating"),
                BarColumn(),
                TextColumn("{task.completed}/{task.total} steps"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=True,
            )
            self.bar.start()
            self.task = self.bar.add_task("run", total=total)
        self.bar.update(self.task, completed=done)

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()


# Commands defined in their own modules register themselves on ``app`` when imported.
from . import cli_analysis, cli_studies  # noqa: E402, F401
