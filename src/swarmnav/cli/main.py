"""The ``swarmnav`` entry point: every command registered, errors turned into exit statuses.

Only the standard library is imported before the signal handlers are in place, so Ctrl-C
(SIGINT) or SIGTERM at any moment, start-up included, ends in one line and exit 130 or 143.
"""

from __future__ import annotations

import os
import sys
import traceback
import warnings

from ..util.errors import Terminated
from ..util.interrupts import listen, raise_if_interrupted, stop_listening

DEBUG_FLAG = "--debug"
"""Anywhere on the command line (before ``--``): print the traceback of an internal error."""


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``swarmnav`` script; exits with one of the statuses of :mod:`.app`."""
    previous = listen()
    args, debug = _debug_flag(list(sys.argv[1:] if argv is None else argv))
    try:
        with warnings.catch_warnings():
            if not debug:
                warnings.simplefilter("ignore")  # a warning is a bug to fix, not a message
            status = _run(args)
            raise_if_interrupted()  # a signal whose exception Python swallowed
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM as Terminated
        raise SystemExit(_interrupted(error)) from None
    except SystemExit:
        raise
    except BaseException as error:  # anything else is a bug in swarmnav
        raise SystemExit(_internal(error, debug)) from None
    finally:
        stop_listening(previous)
    raise SystemExit(status if isinstance(status, int) else 0)


def _run(args: list[str]) -> object:
    if _flies(args):  # crazyflow needs it set before anything imports SciPy
        os.environ["SCIPY_ARRAY_API"] = "1"
    import typer

    from ..util.errors import SwarmnavError
    from . import analysis, envelope, fly, run, studies  # noqa: F401  (each registers its commands on ``app``)
    from .app import BadInput, app, fail

    usage_error = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
    command = typer.main.get_command(app)
    try:  # not ``app()``: it would turn an interrupt into a silent exit status
        with command.make_context("swarmnav", args or ["--help"]) as context:
            return command.invoke(context)
    except typer.Exit as done:
        return done.exit_code
    except typer.Abort:  # the parser's name for an interrupt
        raise KeyboardInterrupt from None
    except usage_error as error:
        if error.ctx is not None and type(error).__name__ == "NoArgsIsHelpError":
            print(error.ctx.get_help())
            raise SystemExit(0) from None
        where = f"{error.ctx.command_path}: " if error.ctx is not None else ""
        hint = f" (see {error.ctx.command_path} --help)" if error.ctx is not None else ""
        fail(" ".join(f"{where}{error.format_message()}{hint}".split()))
    except (SwarmnavError, BadInput) as error:
        fail(str(error))
    except OSError as error:
        fail(f"{error.filename or ''}: {error.strerror or error}".removeprefix(": "))
    except MemoryError:
        fail("not enough memory for this input (make it smaller)")
    return None


def _flies(args: list[str]) -> bool:
    """Whether the command line flies quadrotors: ``fly``, or ``--backend crazyflow``."""
    backend = any(
        a == "--backend=crazyflow" or (a == "--backend" and b == "crazyflow")
        for a, b in zip(args, [*args[1:], ""], strict=False)
    )
    return (bool(args) and args[0] == "fly") or backend


def _interrupted(error: BaseException) -> int:
    from .app import EXIT_INTERRUPTED, EXIT_TERMINATED

    print("swarmnav: interrupted", file=sys.stderr, flush=True)
    return EXIT_TERMINATED if isinstance(error, Terminated) else EXIT_INTERRUPTED


def _internal(error: BaseException, debug: bool) -> int:
    from .app import EXIT_INTERNAL

    if debug:
        traceback.print_exception(error, file=sys.stderr)
    message = " ".join(str(error).split())[:300]
    print(
        f"swarmnav: internal error: {type(error).__name__}"
        + (f": {message}" if message else "")
        + ("" if debug else f" (run again with {DEBUG_FLAG} or SWARMNAV_DEBUG=1 for details)"),
        file=sys.stderr,
        flush=True,
    )
    return EXIT_INTERNAL


def _debug_flag(args: list[str]) -> tuple[list[str], bool]:
    """``args`` without :data:`DEBUG_FLAG`, and whether it (or ``SWARMNAV_DEBUG=1``) was given."""
    end = args.index("--") if "--" in args else len(args)
    kept = [a for a in args[:end] if a != DEBUG_FLAG] + args[end:]
    debug = len(kept) < len(args) or os.environ.get("SWARMNAV_DEBUG", "") not in ("", "0")
    return kept, debug
