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


def write_json(data: Any, final: Path, rows: str | None = None) -> Path:
    """Write ``data`` as indented JSON to ``final`` atomically.

    ``rows`` names a key of ``data`` holding a list (of a million dicts, say) written one
    compact item per line by the compiled encoder (the indenting one is pure Python), slice
    by slice, so the text of the whole list never sits in memory.
    """
    with atomic_path(final) as temporary, open(temporary, "w") as handle:
        if rows is None or not data.get(rows):
            handle.write(json.dumps(data, indent=2, allow_nan=False) + "\n")
            return Path(final)
        marker = json.dumps(f"<{rows}, one per line>")
        text = json.dumps({**data, rows: json.loads(marker)}, indent=2, allow_nan=False)
        head, tail = text.split(marker)
        handle.write(head + "[\n    ")
        encode = json.JSONEncoder(allow_nan=False).encode
        items = data[rows]
        for start in range(0, len(items), ROWS_PER_SLICE):
            lines = ",\n    ".join(map(encode, items[start : start + ROWS_PER_SLICE]))
            handle.write((",\n    " if start else "") + lines)
        handle.write("\n  ]" + tail + "\n")
    return Path(final)


ROWS_PER_SLICE = 10_000
"""Items of a :func:`write_json` ``rows`` list encoded at a time."""
