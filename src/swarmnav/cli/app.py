"""The ``swarmnav`` Typer app, its exit statuses, and the one progress bar of its commands.

The commands live in modules of their own (:mod:`.run`, :mod:`.analysis`, :mod:`.studies`)
that import :data:`app` and register on it; :mod:`.main` imports them all.
"""

from __future__ import annotations

import sys
import time
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from typer.core import TyperCommand, TyperGroup

EXIT_OK, EXIT_BROKEN, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
"""Done and every guarantee held; done but a guarantee broke; bad input; a bug in swarmnav."""
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143
"""Stopped by SIGINT (Ctrl-C) or by SIGTERM."""


class _HelpWithoutType:
    """``-h``/``--help`` listed without a type column (``<bool>``) in the help."""

    def get_help_option(self, ctx: Any) -> Any:
        option = super().get_help_option(ctx)  # type: ignore[misc]
        if option is not None:
            option.metavar = ""
        return option


def _no_type(ctx: Any) -> None:
    return None


class _Command(_HelpWithoutType, TyperCommand):
    """A command whose help names arguments by their metavariable alone: ``RUN_DIR``, not
    ``{RUN_DIR}`` in the usage line nor ``RUN_DIR <path>`` in the table."""

    def collect_usage_pieces(self, ctx: Any) -> list[str]:
        pieces = super().collect_usage_pieces(ctx)
        return [p[1:-1] if p[:1] == "{" and p[-1:] == "}" else p for p in pieces]

    def get_help(self, ctx: Any) -> str:
        for param in self.params:
            if param.param_type_name == "argument":
                param.display_type_rich = _no_type  # type: ignore[method-assign]
        return super().get_help(ctx)


class _Group(_HelpWithoutType, TyperGroup):
    pass


class _App(typer.Typer):
    """The Typer app whose commands all use :class:`_Command`."""

    def command(self, *args: Any, cls: Any = None, **kwargs: Any) -> Any:
        return super().command(*args, cls=cls or _Command, **kwargs)


app = _App(
    name="swarmnav",
    cls=_Group,
    rich_markup_mode="markdown",
    help=(
        "Decentralized navigation of heterogeneous robot swarms in 3D. SCENARIO is a TOML "
        "file or the name of a built-in scenario (see `swarmnav scenarios`).\n\n"
        "Exit status: 0 done and every guarantee held; 1 done but a guarantee broke; 2 bad "
        "input (one line naming the file, the field and the rule; nothing written); 3 an "
        "internal error (--debug or SWARMNAV_DEBUG=1 prints its traceback); 130 interrupted "
        "(Ctrl-C), 143 terminated (SIGTERM)."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _print_version(value: bool) -> None:
    if value:
        from ..util.version import __version__

        print(f"swarmnav {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback()
def _options(
    version: Annotated[
        bool,
        typer.Option(
            "--version",
            callback=_print_version,
            is_eager=True,
            metavar="",
            help="Print the version and exit.",
        ),
    ] = False,
) -> None:
    """The options before any command (the app's help text is given to :data:`app`)."""


ScenarioArgument = Annotated[
    str,
    typer.Argument(
        metavar="SCENARIO", help="Scenario TOML file or built-in name.", show_default=False
    ),
]

FLAG = {"metavar": ""}

Quiet = Annotated[bool, typer.Option("--quiet", "-q", **FLAG, help="Print nothing.")]
Force = Annotated[
    bool,
    typer.Option(
        "--force", **FLAG, help="Replace OUT even when it holds files that are not a swarmnav run."
    ),
]
"""``--quiet``: print nothing."""
"""Keyword arguments of every on/off option: no type column (``<bool>``) in the help."""


class BadInput(Exception):
    """Raised inside commands for input the user must fix (one line, exit 2)."""


def fail(message: str) -> None:
    """Print ``message`` as one error line and exit with :data:`EXIT_BAD_INPUT`."""
    print(f"swarmnav: error: {message}", file=sys.stderr)
    raise SystemExit(EXIT_BAD_INPUT)


class ProgressBar:
    """A progress bar on stderr that appears only after ``delay`` seconds of work.

    ``update(done, total, failed=None)`` moves it; ``failed`` adds a count of failures.
    Use it as a context manager (it yields ``update``) or call :meth:`stop`.
    """

    def __init__(self, label: str, unit: str, enabled: bool, delay: float = 1.0) -> None:
        self.label, self.unit = label, unit
        self.enabled = enabled
        self.delay = delay
        self.started = time.perf_counter()
        self.bar: Progress | None = None
        self.task: Any = None

    def __enter__(self):
        return self.update

    def update(self, done: int, total: int, failed: int | None = None) -> None:
        if not self.enabled or time.perf_counter() - self.started < self.delay:
            return
        if self.bar is None:
            columns = [TextColumn(self.label), BarColumn()]
            columns.append(TextColumn(f"{{task.completed}}/{{task.total}} {self.unit}"))
            if failed is not None:
                columns.append(TextColumn("[red]{task.fields[failed]} failed"))
            columns += [TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn()]
            self.bar = Progress(*columns, console=Console(stderr=True), transient=True)
            self.bar.start()
            self.task = self.bar.add_task(self.label, total=total, failed=failed or 0)
        self.bar.update(self.task, completed=done, total=total, failed=failed or 0)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None

    def __exit__(self, *exc: object) -> None:
        self.stop()
