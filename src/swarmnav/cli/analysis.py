"""Commands that look at a saved run (registered on :data:`swarmnav.cli.app`).

``swarmnav view`` writes the interactive viewer page, ``swarmnav animate`` a video, ``swarmnav
plot`` the figures and ``swarmnav export`` the long table; each reads only the run folder
(never simulates again). Bad input is one line on stderr and exit status 2.
"""

from __future__ import annotations

import webbrowser
from pathlib import Path
from typing import Annotated

import typer

from ..results.result import SimulationResult
from .app import FLAG, BadInput, app

RunArgument = Annotated[
    Path,
    typer.Argument(
        metavar="RUN_DIR", help="Run folder written by `swarmnav run`.", show_default=False
    ),
]


def load_run_dir(run_dir: Path) -> SimulationResult:
    """The run saved in ``run_dir``; :class:`BadInput` when it is missing or not a folder
    (:class:`~swarmnav.util.errors.RunError` when it holds no readable run)."""
    from ..results.run_files import load_run

    if not run_dir.exists():
        raise BadInput(f"{run_dir}: no such folder")
    if not run_dir.is_dir():
        raise BadInput(f"{run_dir}: not a folder (give the folder `swarmnav run --out` wrote)")
    return load_run(run_dir)


def in_memory(result: SimulationResult, max_frames: int) -> SimulationResult:
    """``result`` with its frames read into memory (at most about ``max_frames`` of them) when
    they are streamed from ``trajectory.h5``; unchanged otherwise."""
    from ..results.run_files import streamed_file, thinned

    return result if streamed_file(result) is None else thinned(result, max_frames)


def _choice(option: str, value: str, allowed: tuple[str, ...]) -> str:
    if value.lower() not in allowed:
        raise BadInput(f"{option} must be one of {', '.join(allowed)} (got {value!r})")
    return value.lower()


def _number(option: str, value: str, kind: type[int] | type[float]) -> int | float:
    try:
        return kind(value)
    except ValueError:
        what = "a whole number" if kind is int else "a number"
        raise BadInput(f"{option} must be {what} (got {value!r})") from None


def _parent_folder(option: str, path: Path) -> None:
    if not path.parent.is_dir():
        raise BadInput(f"{option} {path}: folder {path.parent} does not exist")


@app.command()
def view(
    run_dir: RunArgument,
    open_page: Annotated[
        bool, typer.Option("--open", **FLAG, help="Open the page in the default browser.")
    ] = False,
) -> None:
    """Write RUN_DIR/viewer.html: an interactive 3D viewer of the run (one file, offline).

    It opens when the last follower has selected its target, or at the time in its address
    (viewer.html#t=45, kept up to date to share a moment). Play/pause, a time slider with the
    leader's manoeuvres ticked, speed; trails, target links, numbered followers, the four
    spheres of a selected follower, a time-series panel synced to the slider, colour by an
    indicator with a legend, hover for each follower's parameters and indicators.
    """
    from ..viz.viewer import MAX_AGENT_FRAMES, MAX_AGENTS, write_viewer

    result = load_run_dir(run_dir)
    shown = min(result.scenario.n + 1, MAX_AGENTS)
    result = in_memory(result, max(2, MAX_AGENT_FRAMES // shown))
    path = write_viewer(result, run_dir / "viewer.html")
    print(f"wrote {path}")
    if open_page:
        webbrowser.open(path.resolve().as_uri())


@app.command()
def animate(
    run_dir: RunArgument,
    out: Annotated[
        Path, typer.Option("--out", "-o", metavar="FILE", help="Video file: .mp4 or .gif.")
    ],
    fps: Annotated[
        str, typer.Option("--fps", metavar="N", help="Frames per second (1-120).")
    ] = "20",
    duration: Annotated[
        str,
        typer.Option(
            "--duration", metavar="S", help="Video length in seconds (the whole run plays)."
        ),
    ] = "10",
    size: Annotated[
        str | None,
        typer.Option(
            "--size",
            metavar="WxH",
            help="Frame size in pixels, e.g. 1280x720 (default 720x540 MP4, 432x324 GIF); "
            "text scales with the height.",
        ),
    ] = None,
) -> None:
    """Write a 3D animation of the run (MP4 or GIF by the suffix of OUT).

    Trails, target links, the leader highlighted; the camera keeps the swarm in view.
    """
    from ..viz.animation import check_options, parse_size, write_animation

    rate = _number("--fps", fps, int)
    seconds = _number("--duration", duration, float)
    try:
        fmt = check_options(out, rate, seconds)
        pixels = None if size is None else parse_size(size, fmt)
    except ValueError as error:
        raise BadInput(str(error)) from None
    _parent_folder("--out", out)
    result = load_run_dir(run_dir)
    path = write_animation(result, out, fps=int(rate), duration=float(seconds), size=pixels)
    print(f"wrote {path}")


@app.command()
def plot(
    run_dir: RunArgument,
    fmt: Annotated[
        str, typer.Option("--format", "-f", metavar="png|svg|pdf", help="Figure file format.")
    ] = "png",
    dpi: Annotated[
        str, typer.Option("--dpi", metavar="N", help="Resolution of png files (dots per inch).")
    ] = "150",
    multiples: Annotated[
        str | None,
        typer.Option(
            "--multiples",
            metavar="N",
            help="Also draw each indicator as small multiples: one panel for each of the N "
            "followers nearest the bound (multiples_INDICATOR.FORMAT).",
        ),
    ] = None,
) -> None:
    """Redraw every figure of the run into RUN_DIR from its saved trajectory (no simulation)."""
    from ..results.run_files import PLOT_MAX_FRAMES, thinned
    from ..results.run_folder import staged_files
    from ..viz.figures import FORMATS, write_figures

    fmt = _choice("--format", fmt, FORMATS)
    resolution = _number("--dpi", dpi, int)
    if not 10 <= resolution <= 1200:
        raise BadInput(f"--dpi must be from 10 to 1200 (got {resolution})")
    count = None if multiples is None else _number("--multiples", multiples, int)
    if count is not None and not 1 <= count <= 100:
        raise BadInput(f"--multiples must be from 1 to 100 (got {count})")
    result = thinned(load_run_dir(run_dir), PLOT_MAX_FRAMES)
    with staged_files(run_dir) as staging:  # all the figures replaced at once, or none
        written = write_figures(result, staging, fmt=fmt, dpi=int(resolution))
        if count is not None:
            from ..viz.multiples import write_small_multiples

            written += write_small_multiples(result, staging, fmt, int(resolution), int(count))
    for path in written:
        print(f"wrote {run_dir / path.name}")


@app.command()
def export(
    run_dir: RunArgument,
    fmt: Annotated[
        str | None,
        typer.Option(
            "--format",
            "-f",
            metavar="csv|parquet|mcap",
            help="File format (default: from the suffix of --out, else csv).",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", "-o", metavar="FILE", help="File to write (default RUN_DIR/frames.FORMAT)."
        ),
    ] = None,
) -> None:
    """Write the run as a table (csv, parquet) or as an MCAP file for Foxglove (mcap).

    Table: one row per agent per recorded frame; columns frame, time, agent, x, y, z, vx, vy,
    vz, target, distance, distance_ratio, speed_ratio, accel_ratio, theta (SI units, angles in
    rad; see swarmnav.results.tables). MCAP: the agents as spheres coloured by status and the
    target links (/swarm/scene, foxglove.SceneUpdate), each follower's indicators
    (/followers/indicators) and the swarm metrics (/swarm/metrics), one message per recorded
    frame at its time (see swarmnav.results.mcap_export).
    """
    from ..results.tables import EXPORT_FORMATS, export_table

    fmt = export_format(fmt, out, (*EXPORT_FORMATS, "mcap"))
    path = out if out is not None else run_dir / f"frames.{fmt}"
    if out is not None:
        _parent_folder("--out", out)
    if fmt == "mcap":
        _export_mcap(run_dir, path)
    else:
        export_table(load_run_dir(run_dir), path, fmt)
    print(f"wrote {path}")


SUFFIX_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet", ".mcap": "mcap"}
"""Suffixes of ``--out`` that name an export format."""


def export_format(fmt: str | None, out: Path | None, allowed: tuple[str, ...]) -> str:
    """The export format: ``--format`` when given, else the one ``--out``'s suffix names, else
    csv; :class:`BadInput` when the two disagree or ``--out``'s suffix names none."""
    named = SUFFIX_FORMATS.get(out.suffix.lower()) if out is not None else None
    if fmt is None:
        if out is not None and named is None:
            raise BadInput(
                f"--out {out}: cannot tell the format from the suffix {out.suffix or '(none)'!r}"
                f"; give --format {'|'.join(allowed)} or end the name in "
                + ", ".join(SUFFIX_FORMATS)
            )
        return named or "csv"
    fmt = _choice("--format", fmt, allowed)
    if named is not None and named != fmt:
        raise BadInput(f"--format {fmt} does not match --out {out} (a {named} file name)")
    return fmt


def _export_mcap(run_dir: Path, path: Path) -> None:
    """Write the run in ``run_dir`` to ``path`` as MCAP; :class:`BadInput` (before reading the
    run) when the foxglove-sdk package is missing."""
    from importlib.util import find_spec

    if find_spec("foxglove") is None:
        raise BadInput("--format mcap needs the foxglove-sdk package (pip install foxglove-sdk)")
    from ..results.mcap_export import export_mcap

    export_mcap(load_run_dir(run_dir), path)
