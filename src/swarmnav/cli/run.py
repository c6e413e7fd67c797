"""The commands on one scenario: ``run``, ``check``, ``generate`` and ``scenarios``."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from ..method.guarantees import LIMIT
from ..method.margins import margins, robust_leader_speed
from ..method.parameters import (
    GAINS,
    parameter_table,
    table_leader_speed_bound,
    table_max_stable_dt,
)
from ..method.placement import assumption1_problems
from ..results.report import imperfections_entry
from ..scenario.random_swarm import MAX_RANDOM_FOLLOWERS
from ..scenario.scenario import Scenario, builtin_names, builtin_text, load_scenario, summarize
from ..scenario.schema import MAX_SEED
from ..util.errors import ParameterError
from .app import (
    EXIT_BROKEN,
    EXIT_OK,
    FLAG,
    BadInput,
    Force,
    ProgressBar,
    Quiet,
    ScenarioArgument,
    app,
    fail,
)


@app.command()
def run(
    scenario: ScenarioArgument,
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="DIR", help="Output folder (created).")
    ],
    quiet: Quiet = False,
    stream: Annotated[
        bool | None,
        typer.Option(
            "--stream/--no-stream",
            **FLAG,
            help="Stream frames to OUT/trajectory.h5 as they are recorded (default: when they "
            "would take more than 256 MiB of memory) instead of writing trajectory.npz.",
            show_default=False,
        ),
    ] = None,
    force: Force = False,
) -> None:
    """Simulate SCENARIO; write report.json, trajectory.npz and the Fig. 5 figures to OUT.

    OUT is built in a hidden folder beside it and renamed into place when complete: an
    earlier run there is replaced only then, and kept whole if this one fails or is
    interrupted. Exit status 0 when every guarantee held, 1 when one broke (report.json says
    which, where and when), 2 on bad input (nothing is written).
    """
    from ..engine.driver import simulate
    from ..engine.storage import frame_sink
    from ..results.run_files import save_run
    from ..results.run_folder import check_out, staged_run

    sc = load_scenario(scenario)
    warn_unstable_dt(sc)
    warn_leader_obstacles(sc)
    warn_start_contacts(sc)
    check_out(out, force)
    with staged_run(out, force) as staging:
        sink = frame_sink(sc, staging, stream)
        _check_disk(sc, staging, sink is not None)
        bar = ProgressBar("simulating", "steps", enabled=not quiet and sys.stderr.isatty())
        with bar as update:
            result = simulate(sc, progress=update, frames_to=sink)
        save_run(result, staging)
    if not quiet:
        _print_summary(result, out)
    raise typer.Exit(EXIT_OK if result.held else EXIT_BROKEN)


def _check_disk(sc: Scenario, folder: Path, streamed: bool) -> None:
    """Refuse a run whose recorded frames cannot fit on the disk of ``folder``."""
    import shutil

    from ..engine.storage import recorded_frames
    from ..frames.store import frame_bytes

    needed = frame_bytes(sc.n + 1, recorded_frames(sc))
    free = shutil.disk_usage(folder).free
    if needed > free:
        where = "to stream the frames" if streamed else "for the trajectory"
        raise BadInput(
            f"{sc.source}: simulation: the run records {recorded_frames(sc)} frames of "
            f"{sc.n + 1} agents and needs about {_size(needed)} of disk {where}; only "
            f"{_size(free)} is free (raise record_every or shorten duration)"
        )


def _size(count: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if count < 1024 or unit == "TiB":
            return f"{count:.3g} {unit}"
        count /= 1024
    return ""


@app.command()
def check(
    scenario: ScenarioArgument,
    as_json: Annotated[
        bool, typer.Option("--json", **FLAG, help="One JSON object on stdout.")
    ] = False,
    margin: Annotated[
        float | None,
        typer.Option(
            "--margin",
            min=0.0,
            metavar="M",
            help="Also give the fastest leader speed that leaves every follower M metres from "
            "both of its distance bounds (Theorem 1).",
        ),
    ] = None,
) -> None:
    """Validate SCENARIO only: the leader bound (under both gains), each follower's gains,
    Theorem 1's margins and Theorem 4, Assumption 1, reachability and the largest stable dt.

    Exit status 0 when `run` would accept it, 2 when not (every problem is listed as well),
    and 2 when no leader speed leaves the --margin asked for.
    """
    sc = load_scenario(scenario, check_placement=False)
    problems = assumption1_problems(sc.positions, sc.followers, sc.table)
    summary = _check_summary(sc, problems)
    if margin is not None:
        summary["robust_leader_speed"] = robust_leader_speed(sc.followers, margin, sc.gains)
        if summary["robust_leader_speed"] is None:
            smallest = min(f.gains_for(sc.gains).h for f in sc.followers)
            fail(
                f"--margin {margin:g}: no leader speed leaves it to every follower (it must be "
                f"below the smallest h = min(rho - rho', rho'' - rho''') = {smallest:.6g} m)"
            )
    if as_json:
        print(json.dumps(summary, indent=2))
    else:
        _print_check(sc, summary)
    warn_unstable_dt(sc)
    warn_leader_obstacles(sc)
    warn_start_contacts(sc)
    if problems:
        where = sc.placement_source or sc.source
        fail(f"{where}: followers: Assumption 1 violated: " + summarize(problems))
    if sc.unsafe_reasons and not sc.allow_unsafe:
        where = sc.placement_source or sc.source
        fail(f"{where}: followers: outside the guarantees: " + summarize(sc.unsafe_reasons))


def warn_leader_obstacles(sc: Scenario) -> None:
    """One line on stderr per obstacle the leader's path passes within ``avoidance.distance``
    of (its path is the user's: no filter moves the leader)."""
    from ..method.avoidance import leader_clearance

    if sc.avoidance is None:
        return
    for entry in leader_clearance(sc):
        if entry["distance"] < sc.avoidance.distance:
            print(
                f"swarmnav: warning: {sc.source}: obstacles[{entry['obstacle']}]: the leader's "
                f"path passes {entry['distance']:.3g} m from it at {entry['time']:.6g} s, "
                f"within avoidance.distance = {sc.avoidance.distance:g} m (the leader is not "
                "filtered)",
                file=sys.stderr,
            )


def _agent_name(index: int) -> str:
    return "the leader" if index == 0 else f"follower {index}"


def warn_start_contacts(sc: Scenario) -> None:
    """One line on stderr when agents start closer than ``avoidance.distance`` to each
    other, and one per obstacle some agent starts within it of: they are in contact from
    t = 0, and the run's ``collision_free`` breaks there."""
    from ..method.avoidance import start_contacts

    found = start_contacts(sc)
    if not found:
        return
    distance = sc.avoidance.distance
    where = sc.placement_source or sc.source
    if found["pairs"]:
        i, j, gap = found["closest"]
        print(
            f"swarmnav: warning: {where}: {found['pairs']} pair(s) of agents start closer than "
            f"avoidance.distance = {distance:g} m (closest: {_agent_name(i)} and "
            f"{_agent_name(j)}, {gap:.3g} m apart): in contact from t = 0",
            file=sys.stderr,
        )
    for number, count, nearest, signed in found["obstacles"]:
        print(
            f"swarmnav: warning: {sc.source}: obstacles[{number}]: {count} agent(s) start "
            f"within avoidance.distance = {distance:g} m of it (nearest: {_agent_name(nearest)}, "
            f"{signed:.3g} m): in contact from t = 0",
            file=sys.stderr,
        )


def warn_unstable_dt(sc: Scenario) -> None:
    """One line on stderr when ``dt`` is above ``max_stable_dt`` (the run is still made)."""
    limit = table_max_stable_dt(sc.table)
    if sc.dt > limit:
        print(
            f"swarmnav: warning: {sc.source}: simulation.dt = {sc.dt:g} s is above "
            f"max_stable_dt = 1 / max_i max(a_i, a'_i) = {limit:.6g} s: the discrete run may "
            "break guarantees the continuous method keeps",
            file=sys.stderr,
        )


@app.command()
def generate(
    n: Annotated[
        int,
        typer.Option(
            "--n", min=1, max=MAX_RANDOM_FOLLOWERS, metavar="N", help="Number of followers."
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="FILE", help="File to write (.csv or .parquet).")
    ],
    seed: Annotated[
        int,
        typer.Option(
            "--seed", min=0, max=MAX_SEED, metavar="S", help="Seed of parameters and placement."
        ),
    ] = 0,
    planar: Annotated[
        bool, typer.Option("--planar", **FLAG, help="Place every follower at z = 0.")
    ] = False,
    ranges: Annotated[
        list[str] | None,
        typer.Option(
            "--range",
            metavar="NAME=LO,HI",
            help="Override a parameter's range, as NAME=LOW,HIGH (repeatable); the three "
            "inner radii take fractions of the next larger radius.",
        ),
    ] = None,
) -> None:
    """Write a random heterogeneous swarm with a valid placement (Assumption 1) to OUT.

    Columns: the follower keys and x, y, z; use it as `[followers] file = "OUT"`.
    """
    from ..scenario.swarm_table import random_swarm, write_swarm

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
def scenarios(
    name: Annotated[
        str | None,
        typer.Argument(
            metavar="NAME",
            help="Print this built-in as a scenario file to copy and edit.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """List the built-in scenarios (usable wherever a scenario file is accepted), or print one.

    `swarmnav scenarios paper > mine.toml` gives a file to edit and run with `swarmnav run
    mine.toml`.
    """
    if name is not None:
        sys.stdout.write(builtin_text(name))
        return
    for name in builtin_names():
        sc = load_scenario(name)
        print(f"{name:12s} {sc.n:6d} followers  {sc.duration:g} s  {sc.description}")


def _check_summary(sc: Scenario, problems: list[str]) -> dict[str, Any]:
    bounds = {
        kind: sc.leader_speed_bound
        if kind == sc.gains
        else table_leader_speed_bound(parameter_table(sc.followers, kind))
        for kind in GAINS
    }
    return {
        "scenario": sc.source,
        "n_followers": sc.n,
        "gains": sc.gains,
        "leader_speed_bound": sc.leader_speed_bound,
        "leader_speed_bounds": bounds,
        "leader_speed": sc.leader_speed,
        "leader_margin": sc.leader_margin,
        "guarantees_apply": sc.guarantees_apply,
        "unsafe_reasons": sc.unsafe_reasons,
        "imperfections": imperfections_entry(sc),
        "dt": sc.dt,
        "max_stable_dt": table_max_stable_dt(sc.table),
        "steps": sc.steps,
        "placement_generated": sc.placement_generated,
        "followers": _follower_entries(sc),
        "assumption1": {
            "ok": not problems,
            "problems": problems,
            "reachable": not sc.unreachable,
            "unreachable": sc.unreachable,
        },
    }


def _follower_entries(sc: Scenario) -> list[dict[str, Any]]:
    """Each follower's gains (those in use), Theorem 1's margins (m) at the scenario's leader
    speed, and Theorem 4 for its parameters."""
    kept = margins(sc.followers, sc.leader_speed, sc.gains)
    entries = []
    for number, follower in enumerate(sc.followers, start=1):
        sup = float(sc.theorem4_sup[number - 1])
        entries.append(
            {
                "number": number,
                **vars(follower.gains_for(sc.gains)),
                "margin_outer": float(kept["margin_outer"][number - 1]),
                "margin_inner": float(kept["margin_inner"][number - 1]),
                "theorem4": {"holds": sup <= LIMIT, "sup_accel_ratio": sup},
            }
        )
    return entries


def _print_check(sc: Scenario, summary: dict[str, Any]) -> None:
    console = Console()
    console.print(f"[bold]{sc.source}[/]: {sc.n} followers, {sc.steps} steps of {sc.dt:g} s")
    too_fast = sc.leader_speed > sc.leader_speed_bound * LIMIT
    from_margin = (
        ""
        if sc.leader_margin is None
        else f" (from leader.margin = {sc.leader_margin:g} m: every follower kept that far "
        "from both of its distance bounds, Theorem 1)"
    )
    console.print(
        f"leader speed bound U_leader = min V_i = {sc.leader_speed_bound:.6g} m/s "
        f"({sc.gains} gains); leader speed {sc.leader_speed:.6g} m/s{from_margin}"
        + ("" if not too_fast else " [red](above the bound: guarantees do not apply)[/]")
    )
    bounds = summary["leader_speed_bounds"]
    console.print(
        "leader speed bound with the paper's gains {paper:.6g} m/s, with the corrected gains "
        "{corrected:.6g} m/s".format(**bounds)
    )
    console.print(
        f"max_stable_dt = 1 / max_i max(a_i, a'_i) = {summary['max_stable_dt']:.6g} s "
        f"(dt = {sc.dt:g} s)"
    )
    if "robust_leader_speed" in summary:
        console.print(
            f"robust leader speed (every follower kept this far from its bounds, Theorem 1): "
            f"{summary['robust_leader_speed']:.6g} m/s"
        )
    table = Table(
        "follower",
        "h [m]",
        "V [m/s]",
        "a [1/s]",
        "a' [1/s]",
        "l [-]",
        "margin out [m]",
        "margin in [m]",
        "Thm 4 sup |du/dt|/A [-]",
    )
    for entry in summary["followers"][:SUMMARY_ROWS]:
        theorem4 = entry["theorem4"]
        sup = f"{theorem4['sup_accel_ratio']:.4g}"
        table.add_row(
            str(entry["number"]),
            *(f"{entry[key]:.6g}" for key in ("h", "V", "a", "a_inner", "l")),
            *(f"{entry[key]:.4g}" for key in ("margin_outer", "margin_inner")),
            sup if theorem4["holds"] else f"[red]{sup} (fails)[/]",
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
    if summary["assumption1"]["reachable"]:
        console.print("every follower reachable from the leader through band links: [green]yes[/]")
    for reason in summary["unsafe_reasons"]:
        console.print(f"[red]outside the guarantees[/]: {escape(reason)}")
    _print_imperfections(console, summary["imperfections"])


def _print_imperfections(console: Console, entry: dict[str, Any]) -> None:
    """Two lines for imperfect robots (none for ideal ones): what is modelled, and that the
    guarantees are then measured, not proven."""
    if entry["ideal"]:
        return
    console.print(f"imperfect robots: {escape(describe_imperfections(entry))}", soft_wrap=True)
    console.print(
        "[yellow]with imperfect robots the guarantees are measured on the run, not proven "
        "(the theorems assume ideal robots)[/]",
        soft_wrap=True,
    )


def describe_imperfections(entry: dict[str, Any]) -> str:
    """One line naming what differs from ideal robots in an :func:`imperfections_entry`."""
    sensing, control, actuation = entry["sensing"], entry["control"], entry["actuation"]
    parts = []
    if sensing["noise"]:
        parts.append(f"sensing noise {sensing['noise']:g} m")
    if sensing["delay"]:
        parts.append(
            f"sensing delay {sensing['delay']:g} s ({entry['simulated_delay']:g} s simulated)"
        )
    if sensing["dropout"]:
        parts.append(f"dropout {sensing['dropout']:g}")
    if control["rate"] is not None:
        parts.append(f"commands at {control['rate']:g} Hz (every {entry['tick_period']:g} s)")
    if control["on_lost_target"] == "hold":
        parts.append(f"a lost target held for {control['lost_timeout']:g} s")
    if actuation["model"] != "ideal":
        parts.append(f"{actuation['model']} actuation ({actuation['time_constant']:g} s)")
    for key, values in entry.get("per_follower", {}).items():
        own = [str(i) for i, v in enumerate(values, start=1) if v is not None]
        parts.append(f"own {key} for follower{'s' if len(own) > 1 else ''} {_few(own)}")
    verbs = {"stop": "stops", "vanish": "vanishes"}
    for fault in entry["faults"]:
        parts.append(f"follower {fault['follower']} {verbs[fault['mode']]} at {fault['time']:g} s")
    return "; ".join(parts)


def _few(items: list[str], limit: int = 5) -> str:
    more = f" and {len(items) - limit} more" if len(items) > limit else ""
    return ", ".join(items[:limit]) + more


def _print_summary(result: Any, out: Path) -> None:
    report = result.report
    console = Console()
    ideal = report["imperfections"]["ideal"]
    columns = ["follower", "target", "t_select [s]", "max r/rho", "min r [m]"]
    columns += ["max |u|/U_L", "max |du/dt|/A"]
    if not ideal:  # what the robots did, then what they were commanded
        columns += ["cmd |u|/U_L", "cmd |du/dt|/A", "lost [s]", "fault"]
    table = Table(*columns, title=f"{report['scenario']}: {report['steps']} steps")
    shown = _summary_rows(report["followers"])
    for f in shown:
        cells = [str(f["number"]), "-" if f["target"] is None else str(f["target"])]
        keys = ["t_select", "max_distance_ratio", "min_distance", "max_speed_ratio"]
        keys += ["max_accel_ratio"]
        if not ideal:
            keys += ["max_command_speed_ratio", "max_command_accel_ratio", "lost_target_time"]
        cells += [_fmt(f[key]) for key in keys]
        if not ideal:
            fault = f["fault"]
            cells.append("-" if fault is None else f"{fault['mode']} at {fault['time']:g} s")
        table.add_row(*cells)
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
    if result.scenario.unsafe:
        console.print("[yellow]allow_unsafe: the guarantees do not apply to this run[/]")
    _print_imperfections(console, report["imperfections"])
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
