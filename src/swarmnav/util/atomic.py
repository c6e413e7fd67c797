"""Atomic writes: files built under a temporary name in their folder and renamed into place.

A reader (or an interrupted run) only ever sees complete files.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


@contextlib.contextmanager
def atomic_path(final: Path) -> Iterator[Path]:
    """A temporary path next to ``final``; renamed onto it when the block succeeds."""
    final = Path(final)
    try:
        handle, name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    except OSError as error:  # named by the file asked for, not the temporary one
        raise OSError(error.errno, error.strerror, str(final)) from None
    os.close(handle)
    temporary = Path(name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)
    try:
        yield temporary
        os.replace(temporary, final)
    finally:
        temporary.unlink(missing_ok=True)


def write_json(data: Any, final: Path) -> Path:
    """Write ``data`` as indented JSON to ``final`` atomically."""
    with atomic_path(final) as temporary:
        temporary.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    return Path(final)
