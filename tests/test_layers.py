"""The package's layers: every import goes down (or stays inside its subpackage), never up,
and no module imports itself back through others. Read from the code with ``ast``."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "swarmnav"

LAYERS = ("util", "method", "scenario", "frames", "viz", "results", "engine", "studies", "cli")
"""The subpackages from the bottom up: each may import only those before it."""
TOP = len(LAYERS)  # the package's own __init__ and __main__ sit above every layer


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_block(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports_of(path: Path, me: str | None = None) -> set[str]:
    """The swarmnav modules that module ``me`` (by default the one at ``path``) imports at
    run time; ``if TYPE_CHECKING`` blocks, which hold annotations only, are left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skipped = {
        id(n) for block in ast.walk(tree) if _type_checking_block(block) for n in ast.walk(block)
    }
    me = me or module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("swarmnav")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("swarmnav"):
                continue
            for alias in node.names:
                candidate = f"{target}.{alias.name}"
                is_module = (
                    (PACKAGE.parent / candidate.replace(".", "/")).with_suffix(".py").exists()
                )
                found.add(candidate if is_module else target)
    return found - {me}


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
