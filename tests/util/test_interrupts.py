"""An interrupt whose exception Python swallowed is raised again before work is made final."""

from __future__ import annotations

import contextlib
import ctypes
import signal
import sys

import pytest

from swarmnav.results.run_folder import staged_run
from swarmnav.util import interrupts
from swarmnav.util.errors import Terminated


@pytest.fixture
def listening():
    previous = interrupts.listen()
    yield
    interrupts.stop_listening(previous)
    interrupts._received.clear()


@pytest.mark.parametrize(
    ("signum", "error"), [(signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, Terminated)]
)
def test_a_swallowed_signal_is_raised_again(listening, signum, error):
    interrupts.raise_if_interrupted()  # nothing received yet
    with contextlib.suppress(KeyboardInterrupt):  # as Python does in some callbacks
        interrupts.on_signal(signum, None)
    with pytest.raises(error):
        interrupts.raise_if_interrupted()


def test_a_swallowed_signal_keeps_the_earlier_run(listening, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "report.json").write_text("earlier")
    with pytest.raises(KeyboardInterrupt), staged_run(out) as staging:
        (staging / "report.json").write_text("later")
        with contextlib.suppress(KeyboardInterrupt):
            interrupts.on_signal(signal.SIGINT, None)
    assert (out / "report.json").read_text() == "earlier"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_listening_again_forgets_earlier_signals(listening):
    with contextlib.suppress(KeyboardInterrupt):
        interrupts.on_signal(signal.SIGINT, None)
    interrupts.stop_listening(interrupts.listen())
    interrupts.raise_if_interrupted()


def test_an_interrupt_python_cannot_raise_is_kept_and_not_reported(monkeypatch):
    """A signal that lands in a ctypes callback (llvmlite's, while Numba compiles) is
    swallowed by Python; the user sees no traceback, and it is raised again later."""
    reported = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: reported.append(u.exc_type))
    before = sys.unraisablehook
    previous = interrupts.listen()
    try:
        interrupt = ctypes.CFUNCTYPE(None)(lambda: interrupts.on_signal(signal.SIGINT, None))
        interrupt()  # Python reports the exception through sys.unraisablehook, and goes on
        assert reported == []
        with pytest.raises(KeyboardInterrupt):
            interrupts.raise_if_interrupted()
        failure = ctypes.CFUNCTYPE(None)(lambda: 1 / 0)
        failure()  # anything else is still reported
        assert reported == [ZeroDivisionError]
    finally:
        interrupts.stop_listening(previous)
        interrupts._received.clear()
    assert sys.unraisablehook is before
