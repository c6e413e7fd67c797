"""Exceptions raised on bad input; each names the field and the rule broken."""

from __future__ import annotations


class SwarmnavError(Exception):
    """Base class of every error swarmnav raises on purpose."""


class ParameterError(SwarmnavError, ValueError):
    """A parameter breaks a rule. ``field`` names it; ``str()`` is a one-line message."""

    def __init__(self, field: str, rule: str) -> None:
        self.field = field
        self.rule = rule
        super().__init__(f"{field}: {rule}")


class ScenarioError(SwarmnavError, ValueError):
    """A scenario (file or built-in) is invalid.

    ``source`` is the file (or built-in name), ``field`` the dotted location
    (``followers[3].k``), ``rule`` what is wrong. ``str()`` is one line naming all three.
    """

    def __init__(self, source: str, field: str, rule: str) -> None:
        self.source = source
        self.field = field
        self.rule = rule
        where = f"{source}: {field}" if field else source
        super().__init__(f"{where}: {rule}")


class PlacementError(SwarmnavError, ValueError):
    """The initial placement breaks Assumption 1; ``problems`` lists each failure."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


class RunError(SwarmnavError, ValueError):
    """A saved run cannot be read; ``str()`` names the folder or file and why."""

    def __init__(self, where: str, rule: str) -> None:
        self.where = where
        self.rule = rule
        super().__init__(f"{where}: {rule}")


class SweepError(SwarmnavError, ValueError):
    """A results folder cannot be used; ``str()`` names the folder and why."""

    def __init__(self, where: str, rule: str) -> None:
        self.where = where
        self.rule = rule
        super().__init__(f"{where}: {rule}")


class Terminated(KeyboardInterrupt):
    """Raised by the command line's SIGTERM handler: stops work as Ctrl-C does (exit 143)."""
