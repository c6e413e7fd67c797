"""The ``swarmnav`` entry point: every command registered, errors turned into exit statuses."""

from __future__ import annotations

import sys

import typer

from ..util.errors import SwarmnavError
from . import analysis, run, studies  # noqa: F401  (each registers its commands on ``app``)
from .app import EXIT_INTERRUPTED, BadInput, app, fail

_USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
"""The command-line parser's usage error (Typer bundles its own click)."""


def main() -> None:
    """Entry point of the ``swarmnav`` script."""
    try:
        status = app(args=sys.argv[1:] or ["--help"], prog_name="swarmnav", standalone_mode=False)
    except _USAGE_ERROR as error:
        if error.ctx is not None and type(error).__name__ == "NoArgsIsHelpError":
            print(error.ctx.get_help())
            raise SystemExit(0) from None
        where = f"{error.ctx.command_path}: " if error.ctx is not None else ""
        hint = f" (see {error.ctx.command_path} --help)" if error.ctx is not None else ""
        fail(" ".join(f"{where}{error.format_message()}{hint}".split()))
    except (typer.Abort, KeyboardInterrupt):
        print("swarmnav: interrupted", file=sys.stderr)
        raise SystemExit(EXIT_INTERRUPTED) from None
    except (SwarmnavError, BadInput) as error:
        fail(str(error))
    except OSError as error:
        fail(f"{error.filename or ''}: {error.strerror or error}")
    raise SystemExit(status if isinstance(status, int) else 0)
