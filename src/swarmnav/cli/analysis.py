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
from .app import BadInput, app

RunArgument = Annotated[
    Path, typer.Argument(help="Run folder written by `swarmnav run`.", show_default=False)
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
        bool, typer.Option("--open", help="Open the page in the default browser.")
    ] = False,
) -> None:
    """Write RUN_DIR/viewer.html: an interactive 3D viewer of the run (one file, offline).

    Play/pause, time slider and speed; trails, target links, the spheres of a selected
    follower, colour by an indicator, hover for each follower's parameters and indicators.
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
    out: Annotated[Path, typer.Option("--out", "-o", help="Video file: .mp4 or .gif.")],
    fps: Annotated[str, typer.Option("--fps", help="Frames per second (1-120).")] = "20",
    duration: Annotated[
        str, typer.Option("--duration", help="Video length in seconds (the whole run plays).")
    ] = "10",
) -> None:
    """Write a 3D animation of the run (MP4 or GIF by the suffix of OUT).

    Trails, target links, the leader highlighted; the camera keeps the swarm in view.
    """
    from ..viz.animation import check_options, write_animation

    rate = _number("--fps", fps, int)
    seconds = _number("--duration", duration, float)
    try:
        check_options(out, rate, seconds)
    except ValueError as error:
        raise BadInput(str(error)) from None
    _parent_folder("--out", out)
    result = load_run_dir(run_dir)
    path = write_animation(result, out, fps=int(rate), duration=float(seconds))
    print(f"wrote {path}")


@app.command()
def plot(
    run_dir: RunArgument,
    fmt: Annotated[str, typer.Option("--format", "-f", help="png, svg or pdf.")] = "png",
    dpi: Annotated[str, typer.Option("--dpi", help="Resolution of png files.")] = "150",
) -> None:
    """Redraw every figure of the run into RUN_DIR from its saved trajectory (no simulation)."""
    from ..results.run_files import PLOT_MAX_FRAMES, thinned
    from ..results.run_folder import staged_files
    from ..viz.figures import FORMATS, write_figures

    fmt = _choice("--format", fmt, FORMATS)
    resolution = _number("--dpi", dpi, int)
    if not 10 <= resolution <= 1200:
        raise BadInput(f"--dpi must be from 10 to 1200 (got {resolution})")
    result = thinned(load_run_dir(run_dir), PLOT_MAX_FRAMES)
    with staged_files(run_dir) as staging:  # all the figures replaced at once, or none
        written = write_figures(result, staging, fmt=fmt, dpi=int(resolution))
    for path in written:
        print(f"wrote {run_dir / path.name}")


@app.command()
def export(
    run_dir: RunArgument,
    fmt: Annotated[str, typer.Option("--format", "-f", help="csv or parquet.")] = "csv",
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="File to write (default RUN_DIR/frames.<format>)."),
    ] = None,
) -> None:
    """Write the run as a table: one row per agent per recorded frame.

    Columns: frame, time, agent, x, y, z, vx, vy, vz, target, distance, distance_ratio,
    speed_ratio, accel_ratio, theta (SI units, angles in rad; see swarmnav.results.tables).
    """
    from ..results.tables import EXPORT_FORMATS, export_table

    fmt = _choice("--format", fmt, EXPORT_FORMATS)
    path = out if out is not None else run_dir / f"frames.{fmt}"
    if out is not None:
        _parent_folder("--out", out)
    result = load_run_dir(run_dir)
    export_table(result, path, fmt)
    print(f"wrote {path}")
