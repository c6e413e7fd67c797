"""``swarmnav fly``: a scenario flown on simulated quadrotors (the extra ``swarmnav[flight]``)."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from ..flight.quadrotors import DRONES, DYNAMICS
from ..scenario.scenario import Scenario, load_scenario
from .app import (
    EXIT_BROKEN,
    EXIT_OK,
    BadInput,
    Force,
    ProgressBar,
    Quiet,
    ScenarioArgument,
    app,
)

DEFAULT_RATE = 50.0


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise BadInput(f"fly: {name} must be one of {', '.join(allowed)} (got {value!r})")
    return value


@app.command()
def fly(
    scenario: ScenarioArgument,
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="DIR", help="Output folder (created).")
    ],
    rate: Annotated[
        float | None,
        typer.Option(
            "--rate",
            metavar="HZ",
            help="Control rate (default: the scenario's [control] rate, else 50 Hz).",
            show_default=False,
        ),
    ] = None,
    drone: Annotated[
        str,
        typer.Option("--drone", metavar="MODEL", help=f"Airframe: {', '.join(DRONES)}."),
    ] = "cf21B_500",
    dynamics: Annotated[
        str,
        typer.Option("--dynamics", metavar="NAME", help=f"Dynamics: {', '.join(DYNAMICS)}."),
    ] = "first_principles",
    duration: Annotated[
        float | None,
        typer.Option(
            "--duration",
            metavar="S",
            help="Seconds flown (default: the scenario's duration).",
            show_default=False,
        ),
    ] = None,
    leader: Annotated[
        str,
        typer.Option(
            "--leader",
            metavar="MODE",
            help="path: the leader follows its path exactly; drone: a quadrotor flies it.",
        ),
    ] = "path",
    quiet: Quiet = False,
    force: Force = False,
) -> None:
    """Fly SCENARIO on simulated Crazyflie quadrotors (crazyflow): each follower a drone
    tracking the commands of its own controller, sensing from the simulated state through
    the scenario's [sensing] model. Writes to OUT what `run` writes (report.json, with a
    "flight" entry comparing the flight with the ideal robots at the same rate;
    trajectory.npz; the figures), so view, plot, export and animate work on it.

    Needs the optional extra: pip install 'swarmnav[flight]'. Exit status 0 when every
    guarantee held, 1 when one broke, 2 on bad input (or without the extra).
    """
    from ..flight.fly import fly as fly_scenario
    from ..flight.quadrotors import import_crazyflow
    from ..results.run_files import save_run
    from ..results.run_folder import check_out, staged_run
    from ..util.atomic import write_json

    sc = load_scenario(scenario)
    rate = _rate(sc, rate)
    _check(sc, rate, duration, drone, dynamics, leader)
    check_out(out, force)
    import_crazyflow()  # before any work: without the extra, say how to install it
    with staged_run(out, force) as staging:
        bar = ProgressBar("flying", "ticks", enabled=not quiet and sys.stderr.isatty())
        with bar as update:
            flight = fly_scenario(sc, rate, drone, dynamics, duration, leader, update)
        save_run(flight.result, staging)
        write_json(flight.report, staging / "report.json")
    if not quiet:
        from .run import _print_summary

        _print_summary(flight.result, out)
        _print_flight(flight.report["flight"])
    raise typer.Exit(EXIT_OK if flight.result.held else EXIT_BROKEN)


def _rate(sc: Scenario, rate: float | None) -> float:
    if rate is None:
        return sc.imperfections.rate or DEFAULT_RATE
    if not (math.isfinite(rate) and 0.0 < rate <= 500.0):
        raise BadInput(f"fly: --rate must be a number of Hz in (0, 500] (got {rate:g})")
    return rate


def _check(
    sc: Scenario, rate: float, duration: float | None, drone: str, dynamics: str, leader: str
) -> None:
    _choice("--drone", drone, DRONES)
    _choice("--dynamics", dynamics, DYNAMICS)
    _choice("--leader", leader, ("path", "drone"))
    if duration is not None and not (math.isfinite(duration) and duration * rate >= 1.0):
        raise BadInput(f"fly: --duration must be at least one tick, 1 / rate s (got {duration:g})")
    if sc.imperfections.faults:
        raise BadInput(f"{sc.source}: faults: fly does not model [[faults]] (remove them)")


def _print_flight(entry: dict) -> None:
    console = Console()
    ideal = entry["ideal_run"]
    agree = "[green]the same[/]" if ideal["targets_agree"] else "[red]not the same[/]"
    gap = ideal["max_t_select_difference_s"]
    console.print(
        f"flown on {entry['drone']} ({entry['dynamics']}) at {entry['rate_hz']:g} Hz: targets "
        f"{agree} as the ideal run's"
        + ("" if gap is None else f", selection times within {gap:.3g} s")
        + f"; max |u|/U_L {ideal['max_speed_ratio']:.3g} "
        f"(ideal {ideal['ideal_max_speed_ratio']:.3g}), max |du/dt|/A "
        f"{ideal['max_accel_ratio']:.3g} (ideal {ideal['ideal_max_accel_ratio']:.3g})"
    )
    console.print(
        f"{entry['real_time_factor']:.3g}x real time ({entry['fly_s']:.3g} s flying, "
        f"{entry['start_s']:.3g} s starting the simulator)"
    )
