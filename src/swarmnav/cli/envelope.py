"""``swarmnav envelope``: how far each imperfection may go before a guarantee breaks."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .app import (
    EXIT_OK,
    FLAG,
    BadInput,
    Quiet,
    ScenarioArgument,
    app,
)
from .studies import (
    Backend,
    ResultsFolder,
    RunsDisplay,
    Scheduler,
    Workers,
    check_workers,
    resumable,
)

DEFAULT_RUNS = 10
"""``--runs``: :data:`swarmnav.studies.envelope.DEFAULT_RUNS` (not imported at start-up)."""


@app.command()
def envelope(
    scenario: ScenarioArgument,
    out: ResultsFolder,
    runs: Annotated[
        int,
        typer.Option("--runs", "-n", min=1, metavar="N", help="Seeded runs per value."),
    ] = DEFAULT_RUNS,
    duration: Annotated[
        float | None,
        typer.Option("--duration", metavar="S", help="Seconds per run (default: the scenario's)."),
    ] = None,
    axis: Annotated[
        list[str] | None,
        typer.Option(
            "--axis",
            metavar="NAME=V1,V2,...",
            help="The values of one axis, replacing its defaults (repeatable); the grid "
            "uses those of sensing.noise and leader.speed_factor.",
        ),
    ] = None,
    only: Annotated[
        str | None,
        typer.Option(
            "--only",
            metavar="NAME,...",
            help="Run only these axes (and 'grid'), comma-separated (default: all).",
        ),
    ] = None,
    workers: Workers = None,
    scheduler: Scheduler = None,
    backend: Backend = "integrator",
    quiet: Quiet = False,
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            **FLAG,
            help="Empty DIR first when it holds anything but this same envelope.",
        ),
    ] = False,
) -> None:
    """Measure the operating envelope of SCENARIO: one imperfection at a time, N seeded runs
    per value, the share of runs in which every guarantee held and the safe edge.

    Axes: sensing.noise, sensing.delay, sensing.dropout, control.rate,
    actuation.time_constant, leader.speed_factor, and the grid sensing.noise x
    leader.speed_factor; avoidance.distance (the safety filter's D, 0 for none) only when
    --only or --axis names it. Noise and dropout (and the grid) run at the scenario's
    control.rate, or 50 Hz when it sets none. Writes DIR/envelope.json, DIR/held_fraction.png,
    DIR/noise_speed.png and, for avoidance.distance, DIR/avoidance_distance.png; running the
    same command again resumes. With --backend crazyflow
    every run is a flight on simulated quadrotors (actuation.time_constant is not run: the
    drone is the actuation). Exit status 0 when done
    (the envelope is a measurement: 1 is not used), 2 on bad input (nothing written), 130
    when interrupted (finished runs are kept).
    """
    from ..studies.envelope import plan_envelope, run_envelope

    check_workers(workers)
    chosen = None if only is None else [n.strip() for n in only.split(",") if n.strip()]
    values = _axis_values(axis or [])
    plan = plan_envelope(scenario, runs, duration, values, chosen, backend)
    show = _Display(enabled=not quiet)
    with resumable("envelope", show, quiet):
        result = run_envelope(plan, out, workers, scheduler, force, progress=show.update)
    if not quiet:
        _print_envelope(result, plan, out, show.line())
    raise typer.Exit(EXIT_OK)


def _axis_values(options: list[str]) -> dict[str, list[float]]:
    """``--axis NAME=V1,V2,...`` options as ``{NAME: [V1, V2, ...]}``."""
    values: dict[str, list[float]] = {}
    for option in options:
        name, sep, text = option.partition("=")
        name = name.strip()
        if not sep or not name:
            raise BadInput(f"--axis {option}: give NAME=V1,V2,... (e.g. sensing.noise=0,0.01)")
        if name in values:
            raise BadInput(f"--axis {name}: given twice")
        try:
            values[name] = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise BadInput(f"--axis {option}: the values must be numbers") from None
    return values


class _Display(RunsDisplay):
    """Progress: a bar on a terminal, a line per finished axis elsewhere."""

    def __init__(self, enabled: bool) -> None:
        super().__init__("envelope", enabled)
        self.reported = 0

    def update(self, state: Any) -> None:
        self.state = state
        if state.current == "":
            self.bar.stop()  # between sweeps: no display thread while the next one forks
        else:
            self.bar.update(state.done, state.total - state.skipped, failed=state.failed)
        for name, finished in state.finished[self.reported :]:
            if self.enabled and not sys.stderr.isatty():
                recorded = finished.skipped + finished.done
                print(
                    f"swarmnav: envelope {name}: {recorded} runs ({finished.done} now), "
                    f"{finished.wall_seconds:.1f} s",
                    file=sys.stderr,
                    flush=True,
                )
        self.reported = len(state.finished)


def _print_envelope(result: dict[str, Any], plan: Any, out: Path, line: str) -> None:
    from ..studies.sweep_file import AVOIDANCE_DISTANCE

    console = Console()
    console.print(_axes_table(result))
    if AVOIDANCE_DISTANCE in result["axes"]:
        console.print(_separation_table(result["axes"][AVOIDANCE_DISTANCE]))
    if "grid" in result:
        console.print(_grid_table(result["grid"]))
    per_tick = [n for n in ("sensing.noise", "sensing.dropout") if n in result["axes"]]
    per_tick += ["the grid"] if "grid" in result else []
    if per_tick:
        rate = f"control.rate = {plan.rate:g} Hz"
        where = "the scenario's"
        if plan.default_rate:
            where = "swarmnav's default; the scenario sets none"
        named = ", ".join(per_tick[:-1]) + " and " + per_tick[-1] if per_tick[1:] else per_tick[0]
        print(f"{named} ran at {rate} ({where}).")
    for path, values in plan.dropped.items():
        shown = ", ".join(f"{v:g}" for v in values)
        print(f"{path}: left out {shown} (the scenario refuses them).")
    if result["flight"] is not None:
        flight = result["flight"]
        print(
            f"every run flown on crazyflow ({flight['drone']}, {flight['dynamics']}), "
            f"commanded at {flight['control_rate']}; actuation.time_constant is not an axis "
            "of a flight."
        )
    failed = sum(sum(a["failed"]) for a in result["axes"].values())
    if "grid" in result:
        failed += sum(sum(row) for row in result["grid"]["failed"])
    if failed:
        print(f"{failed} run(s) did not finish and count as not held.")
    print(
        f"{result['scenario']}: {line}; {result['runs_per_value']} runs per value of "
        f"{result['duration']:g} s; results in {out} (envelope.json)"
    )


def _axes_table(result: dict[str, Any]) -> Table:
    table = Table(
        "axis",
        "value",
        "held",
        "share",
        "95% CI",
        "safe edge",
        title="held: every guarantee held over the run",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        show_edge=False,
    )
    for path, data in result["axes"].items():
        edge_name = "safe_min" if "safe_min" in data else "safe_max"
        edge = data[edge_name]
        name = path + (f" [{data['unit']}]" if data["unit"] else "")
        edge_text = f"{edge_name} {'none' if edge is None else f'{edge:g}'}"
        rows = list(zip(data["values"], data["held"], data["runs"], data["interval"], strict=True))
        for k, (value, held, runs, interval) in enumerate(rows):
            low, high = interval if interval is not None else (float("nan"),) * 2
            table.add_row(
                escape(name) if k == 0 else "",
                f"{value:g}",
                f"{held}/{runs}",
                f"{held / runs:.2f}" if runs else "-",
                f"{low:.2f}-{high:.2f}",
                edge_text if k == 0 else "",
                end_section=k == len(rows) - 1,
            )
    return table


def _separation_table(data: dict[str, Any]) -> Table:
    """Per avoidance distance D: the runs without a contact, the least distances and the
    contacts, each guarantee's largest ratio and the runs that stayed connected (the column
    of the least obstacle distance only where there are obstacles)."""
    guarantees = data["guarantees"]
    columns: dict[str, list[str]] = {
        "D": [f"{v:g}" for v in data["values"]],
        "free": _counts(guarantees["collision_free"]["held"], data["runs"]),
        "pair": [_number(v, 4) for v in data["min_pair_distance"]],
        "obstacle": [_number(v, 4) for v in data["min_obstacle_distance"]],
        "contacts": ["-" if c is None else str(c) for c in data["contacts"]],
        **{
            label: [_number(v, 5) for v in guarantees[name]["max_ratio"]]
            for name, label in (("distance", "r/rho"), ("speed", "|u|/U_L"))
        },
        "|du/dt|/A": [_number(v, 5) for v in guarantees["acceleration"]["max_ratio"]],
        "connected": _counts(guarantees["connectivity"]["held"], data["runs"]),
    }
    if all(v is None for v in data["min_obstacle_distance"]):
        del columns["obstacle"]
    table = Table(
        *columns,
        title="avoidance.distance D (m): runs collision-free (free) and connected, least "
        "distances (m), contacts closer than D, largest ratios (a guarantee broke above 1)",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        show_edge=False,
        collapse_padding=True,  # 80 columns wide with the obstacle column
    )
    for row in zip(*columns.values(), strict=True):
        table.add_row(*row)
    return table


def _counts(held: list[int | None], runs: list[int]) -> list[str]:
    return ["-" if h is None else f"{h}/{n}" for h, n in zip(held, runs, strict=True)]


def _number(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def _grid_table(grid: dict[str, Any]) -> Table:
    table = Table(
        "noise \\ f",
        *(f"{f:g}" for f in grid["speed_factor"]),
        "safe_max f",
        title="grid: held share, sensing.noise (m) x leader.speed_factor",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        show_edge=False,
    )
    for noise, shares, edge in zip(
        grid["noise"], grid["held_fraction"], grid["safe_max"], strict=True
    ):
        cells = ("-" if s is None else f"{s:.2f}" for s in shares)
        table.add_row(f"{noise:g}", *cells, "none" if edge is None else f"{edge:g}")
    return table
