"""The command line: the Typer app (:mod:`.app`), its commands, and the entry point."""

from .main import main

__all__ = ["main"]
