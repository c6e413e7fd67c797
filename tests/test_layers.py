"""The package's layers: every import goes down (or stays inside its subpackage), never up,
and no module imports itself back through others. Read from the code with ``ast``."""

from __future__ import annotations

import os

import pytest
from helpers import PACKAGE, imports_of, module_name

LAYERS = (
    "util",
    "method",
    "scenario",
    "frames",
    "viz",
    "results",
    "engine",
    "flight",
    "studies",
    "cli",
)
"""The subpackages from the bottom up: each may import only those before it."""
TOP = len(LAYERS)  # the package's own __init__ and __main__ sit above every layer


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
GRAPH = {name: imports_of(path) for name, path in MODULES.items()}


def layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else TOP


def test_every_subpackage_is_a_named_layer():
    subpackages = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    assert subpackages == set(LAYERS)
    assert {p.stem for p in PACKAGE.glob("*.py")} == {"__init__", "__main__"}


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_only_go_down(module):
    upward = sorted(t for t in GRAPH[module] if layer(t) > layer(module))
    assert not upward, f"{module} (layer {layer(module)}) imports a higher layer: {upward}"


def test_no_import_cycles():
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(GRAPH.get(node, ())):
            if nxt not in GRAPH:
                continue
            if state.get(nxt) == 1:
                cycle = [*path[path.index(nxt) :], nxt] if nxt in path else [node, nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for name in sorted(GRAPH):
        if name not in state:
            visit(name, [name])


def test_the_checker_sees_upward_and_deferred_imports(tmp_path):
    source = tmp_path / "law.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "from .parameters import Follower\n"
        "if TYPE_CHECKING:\n    from ..results.result import SimulationResult\n"
        "def later():\n    from ..engine import loop\n"
    )
    found = imports_of(source, "swarmnav.method.law")
    assert found == {"swarmnav.method.parameters", "swarmnav.engine.loop"}
    assert layer("swarmnav.engine.loop") > layer("swarmnav.method.law")


def test_every_module_imports_with_the_jit_off():
    """Mutation testing runs the compiled kernels as plain Python (``NUMBA_DISABLE_JIT=1``):
    every module, variants of compiled kernels included, must import that way."""
    import subprocess
    import sys

    code = "import pkgutil, importlib, swarmnav\n" + (
        "for m in pkgutil.walk_packages(swarmnav.__path__, 'swarmnav.'):\n"
        "    importlib.import_module(m.name)\n"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
