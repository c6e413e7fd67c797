"""Advisory locks that keep two swarmnav processes from writing one folder.

The lock is ``flock`` on a small file that holds the owner's process id, so a refused process
can name the one in its way, and a lock left by a killed process is simply taken over.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO


class Busy(Exception):
    """The lock is held; ``pid`` is the holder's process id (None when it cannot be read)."""

    def __init__(self, pid: int | None) -> None:
        self.pid = pid
        super().__init__(f"held by process {pid}" if pid else "held by another process")


def acquire(path: Path) -> IO[str]:
    """Hold the lock at ``path`` (created if needed) and write this process's id into it;
    :class:`Busy` when another process holds it. Release with :func:`release`."""
    try:
        import fcntl
    except ImportError:  # no advisory locks here: rely on the user
        return open(path, "a+")
    while True:
        handle = open(path, "a+")  # noqa: SIM115 - held open until released
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            text = handle.read().strip()
            handle.close()
            raise Busy(int(text) if text.isdigit() else None) from None
        if _same_file(handle, path):  # not a file its last holder removed meanwhile
            break
        handle.close()
    handle.seek(0)
    handle.truncate()
    handle.write(f"{os.getpid()}\n")
    handle.flush()
    return handle


def release(handle: IO[str], path: Path | None = None) -> None:
    """Release a lock from :func:`acquire`; remove its file first when ``path`` is given."""
    if path is not None:
        with contextlib.suppress(OSError):
            path.unlink()
    handle.close()


@contextlib.contextmanager
def held(path: Path) -> Iterator[None]:
    """The lock at ``path`` held for a block; its file is removed afterwards."""
    handle = acquire(path)
    try:
        yield
    finally:
        release(handle, path)


def _same_file(handle: IO[str], path: Path) -> bool:
    try:
        return os.path.samestat(os.fstat(handle.fileno()), os.stat(path))
    except OSError:
        return False
