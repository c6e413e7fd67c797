"""A forking test server for ``make mutate``: the tests of one mutant in a fresh process
without paying for Python's start and the imports of NumPy, Numba, SciPy, pydantic, pytest
and Hypothesis each time.

``python mutation/server.py SOCKET`` imports those once, then serves requests on the Unix
socket ``SOCKET``: each is a JSON object ``{"root": folder, "args": pytest arguments}``. The
server forks; the child drops every ``swarmnav`` module (so the sources on disk, mutated or
not, are imported afresh from ``root/src``), runs pytest in ``root`` and answers with its exit
status and output. A child running past ``TIMEOUT`` seconds ends itself.
"""

from __future__ import annotations

import io
import json
import os
import signal
import socket
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

TIMEOUT = 300


def preload(root: Path) -> None:
    """Import the third-party modules swarmnav and its tests use, then forget swarmnav."""
    sys.path[:0] = [str(root / "src"), str(root / "tests"), str(root / "mutation")]
    import hypothesis  # noqa: F401
    import pytest  # noqa: F401
    import scipy.spatial  # noqa: F401

    import swarmnav.engine.reference
    import swarmnav.method.placement  # noqa: F401

    forget()
    del sys.path[:3]


def forget() -> None:
    for name in [m for m in sys.modules if m == "swarmnav" or m.startswith("swarmnav.")]:
        del sys.modules[name]
    sys.modules.pop("helpers", None)


def run(request: dict) -> tuple[int, str]:
    import pytest

    root = Path(request["root"])
    os.chdir(root)
    sys.path[:0] = [str(root / "src"), str(root / "tests"), str(root / "mutation")]
    out = io.StringIO()
    with redirect_stdout(out), redirect_stderr(out):
        status = int(pytest.main(request["args"]))
    return status, out.getvalue()


def serve(path: str) -> None:
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as server:
        server.bind(path)
        server.listen(8)
        while True:
            conn, _ = server.accept()
            if os.fork() == 0:
                server.close()
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                signal.alarm(TIMEOUT)
                try:
                    status, output = run(json.loads(receive(conn)))
                except BaseException as error:  # reported to the client
                    status, output = 3, f"test server: {error!r}"
                conn.sendall(json.dumps({"status": status, "output": output}).encode())
                conn.close()
                os._exit(0)
            conn.close()


def receive(conn: socket.socket) -> bytes:
    chunks = []
    while chunk := conn.recv(65536):
        chunks.append(chunk)
    return b"".join(chunks)


if __name__ == "__main__":
    preload(Path(__file__).resolve().parents[1])
    serve(sys.argv[1])
