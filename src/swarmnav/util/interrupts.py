"""Interrupts that are never lost: SIGINT and SIGTERM recorded as well as raised.

Python ignores an exception raised while it runs certain callbacks (for instance while an
import takes its module lock: "Exception ignored in ..."), so a Ctrl-C at such a moment would
be swallowed and the run would go on. The command line's handlers therefore also record the
signal, and :func:`raise_if_interrupted` raises it again at the points where work is made
final (between chunks of a simulation, before a run folder is swapped into place, and when a
command returns). While listening, Python's report of such a swallowed interrupt (a
traceback on stderr) is silenced: the interrupt is not lost, it is raised again.
"""

from __future__ import annotations

import signal
import sys

from .errors import Terminated

_received: list[int] = []


def listen() -> dict[int, object]:
    """Install :func:`on_signal` for SIGINT and SIGTERM, forgetting earlier signals; returns
    the previous handlers, to give back to :func:`stop_listening`."""
    _received.clear()
    previous: dict[int, object] = {
        s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)
    }
    previous[_UNRAISABLE] = sys.unraisablehook
    sys.unraisablehook = _quiet_about_interrupts(sys.unraisablehook)
    return previous


def stop_listening(previous: dict[int, object]) -> None:
    """Put back the handlers :func:`listen` replaced."""
    for signum, handler in previous.items():
        if signum == _UNRAISABLE:
            sys.unraisablehook = handler  # type: ignore[assignment]
        else:
            signal.signal(signum, handler)


_UNRAISABLE = -1
"""Key of the replaced ``sys.unraisablehook`` among the handlers :func:`listen` returns."""


def _quiet_about_interrupts(report):
    """``sys.unraisablehook`` that says nothing of an interrupt Python could not raise (it is
    recorded, and :func:`raise_if_interrupted` raises it) and passes on anything else."""

    def hook(unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt) and _received:
            return
        report(unraisable)

    return hook


def on_signal(signum: int, frame: object) -> None:
    """Handler of SIGINT and SIGTERM: record the signal and raise it (SIGTERM as
    :class:`Terminated`)."""
    _received.append(signum)
    raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt


def raise_if_interrupted() -> None:
    """Raise the last signal received, if any was (even one whose exception was lost)."""
    if _received:
        raise Terminated if _received[-1] == signal.SIGTERM else KeyboardInterrupt
