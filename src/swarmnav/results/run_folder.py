"""Run folders written whole: built in a hidden sibling folder and renamed into place at the end.

``with staged_run(out) as staging:`` holds a lock beside ``out`` (a second process writing the
same folder is refused, by name), yields an empty hidden folder next to ``out`` and, when the
block succeeds, swaps it into place with SIGINT and SIGTERM held back. An earlier run in
``out`` is replaced only at that moment, so a failed or interrupted run leaves it whole, and a
successful one leaves no file of it behind. The staging folder never outlives the block.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..util.errors import RunError
from ..util.interrupts import raise_if_interrupted
from ..util.lock import Busy, acquire, release

RUN_FILES = ("report.json", "trajectory.npz", "trajectory.h5")
"""A folder holding one of these is a swarmnav run, which a new run may replace."""


def check_out(out: Path, force: bool = False, option: str = "--out") -> None:
    """Refuse an output folder that cannot take a run: a file, the working folder (or one
    above it), or a folder holding anything but an earlier run (unless ``force``)."""
    where = f"{option} {out}"
    if out.exists() and not out.is_dir():
        raise RunError(where, "is a file, not a folder")
    if Path.cwd().resolve().is_relative_to(out.resolve()):
        raise RunError(where, "is the working folder or holds it (give a new folder)")
    if out.is_dir() and not force and not is_replaceable(out):
        raise RunError(
            where,
            "holds files that are not a swarmnav run (use another folder, or --force to "
            "replace the folder and everything in it)",
        )


def is_replaceable(folder: Path) -> bool:
    """Whether ``folder`` is empty or holds a swarmnav run."""
    return not any(folder.iterdir()) or any((folder / name).is_file() for name in RUN_FILES)


@contextlib.contextmanager
def staged_run(out: Path, force: bool = False, option: str = "--out") -> Iterator[Path]:
    """An empty hidden folder next to ``out`` to write a run into; swapped into ``out`` when
    the block succeeds, removed in every case. See the module docstring."""
    out = Path(os.path.abspath(out))
    check_out(out, force, option)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RunError(f"{option} {out}", f"cannot create its folder ({error.strerror})") from None
    lock_path = out.parent / f".{out.name}.lock"
    try:
        lock = acquire(lock_path)
    except Busy as error:
        who = f"process {error.pid}" if error.pid else "another process"
        raise RunError(f"{option} {out}", f"{who} is writing this folder (wait for it)") from None
    try:
        check_out(out, force, option)  # again, now that no one else can change it
        _remove_leftovers(out)
        staging = Path(
            tempfile.mkdtemp(prefix=f".{out.name}.swarmnav-", suffix=".partial", dir=out.parent)
        )
        try:
            umask = os.umask(0)
            os.umask(umask)
            staging.chmod(0o777 & ~umask)
            yield staging
            _swap(staging, out)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    finally:
        release(lock, lock_path)


@contextlib.contextmanager
def staged_files(folder: Path) -> Iterator[Path]:
    """A hidden folder inside ``folder`` to write several files into; they are moved into
    ``folder`` together, uninterruptibly, when the block succeeds, and the hidden folder is
    removed in every case (an interrupted ``swarmnav plot`` leaves the old figures)."""
    try:
        staging = Path(tempfile.mkdtemp(prefix=".staged.", dir=folder))
    except OSError as error:  # named by the folder asked for, not the temporary one
        raise OSError(error.errno, error.strerror, str(folder)) from None
    try:
        yield staging
        with _signals_held():
            raise_if_interrupted()
            for path in sorted(staging.iterdir()):
                os.replace(path, Path(folder) / path.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM held back (delivered after the block) where the system allows."""
    mask = getattr(signal, "pthread_sigmask", lambda how, signals: set())
    previous = mask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        mask(signal.SIG_SETMASK, previous)


def _remove_leftovers(out: Path) -> None:
    """Remove what a killed run into ``out`` left beside it (its staging folder, or the earlier
    run it was swapping out); only under the lock, when no other process can be writing."""
    name = re.escape(out.name)
    leftover = re.compile(rf"\.{name}\.(swarmnav-[a-z0-9_]+\.partial|\d+\.old)")
    for path in out.parent.iterdir():
        if leftover.fullmatch(path.name) and path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)


def _swap(staging: Path, out: Path) -> None:
    """Rename ``staging`` onto ``out`` (the earlier folder removed), uninterruptibly."""
    with _signals_held():
        raise_if_interrupted()  # one Python swallowed must not let this run replace the last
        if out.exists():
            old = out.parent / f".{out.name}.{os.getpid()}.old"
            os.rename(out, old)
            os.rename(staging, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(staging, out)
