"""Data and helpers shared by the tests: Table 1 of the paper, scenario-dict editing, and the
``swarmnav`` command run as a user runs it (a subprocess)."""

from __future__ import annotations

import ast
import copy
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from swarmnav.engine import loop
from swarmnav.engine.driver import _scratch
from swarmnav.method import selection_compiled as kernels
from swarmnav.method.guarantees import LIMIT
from swarmnav.method.parameters import PARAMETER_NAMES
from swarmnav.method.sensing_noise import missed, noisy
from swarmnav.util import grid

# One list per parameter, one entry per follower 1..10.
TABLE_1 = {
    "sensing_radius": [9.0, 6.0, 8.0, 8.0, 7.0, 7.0, 8.0, 8.0, 7.0, 9.0],
    "outer_radius": [7.0, 4.0, 5.5, 5.5, 5.0, 5.5, 6.0, 5.5, 5.0, 7.5],
    "inner_radius": [4.0, 3.0, 4.0, 4.5, 3.0, 3.0, 4.0, 3.5, 3.0, 4.0],
    "min_radius": [2.0, 1.0, 1.5, 2.0, 1.0, 1.5, 2.0, 1.0, 1.0, 2.5],
    "max_speed": [0.6, 0.7, 0.8, 0.6, 0.7, 0.8, 0.6, 0.7, 0.8, 0.6],
    "max_accel": [2.0, 2.0, 1.5, 1.5, 2.0, 2.5, 2.0, 1.5, 2.0, 2.5],
    "k": [0.7, -0.9, 0.5, -0.3, 0.7, 0.1, -0.5, -0.9, 0.3, -0.7],
    "sigma": [1.0, -1.0, -1.0, 1.0, -1.0, -1.0, -1.0, 1.0, 1.0, -1.0],
}


def table_1_row(number: int) -> dict[str, float]:
    """Follower ``number`` (1-based) of Table 1 as follower keys."""
    return {name: TABLE_1[name][number - 1] for name in PARAMETER_NAMES}


def sensed_by(
    robot: int, hist: list[np.ndarray], tick: int, sensing: tuple, rho: float
) -> dict[int, np.ndarray]:
    """What follower ``robot`` (sensing radius ``rho``, m) senses at ``tick`` in the engine's
    model, from the true positions of every tick so far (``hist``), drawn one by one from
    :mod:`swarmnav.method.sensing_noise`: displacements ``delay`` ticks old, noisy, not
    missed, within the sensing radius (the guarantees' tolerance). ``sensing`` is ``(noise
    per agent, delay per agent in ticks, dropout, seed)``, as ``FollowerBank._sensing``."""
    noise, delay, dropout, seed = sensing
    old = hist[max(0, tick - int(delay[robot]))]
    found = {}
    for j in range(len(old)):
        if j == robot or missed(seed, tick, robot, j, dropout):
            continue
        d = np.array(noisy(seed, tick, robot, j, *(old[j] - old[robot]), noise[robot]))
        if np.linalg.norm(d) <= rho * LIMIT:
            found[j] = d
    return found


DELETE = object()
"""Value for :func:`changed` that removes the key."""


def changed(data: dict[str, Any], path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    """A deep copy of the scenario dict ``data`` with the item at ``path`` set to ``value``
    (or removed, for :data:`DELETE`)."""
    data = copy.deepcopy(data)
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


SMALL_POSITIONS = ([0.79, -0.83, 4.03], [0.77, 2.79, 2.03], [-3.92, 0.48, 2.18])
"""Followers 1-3 of Table 1 at these positions satisfy Assumption 1 (leader at the origin)."""
SMALL_BOUND = 0.6
"""``U_leader`` of followers 1-3 of Table 1 (V = 0.6, 0.692..., 0.670... m/s)."""


def small_scenario(positions: bool = True) -> dict[str, Any]:
    """A small valid scenario as the dict its TOML parses to: followers 1-3 of Table 1 (at
    :data:`SMALL_POSITIONS`, or generated from the seed), 2 s at dt = 0.01 s, the leader at
    0.5 m/s along +x then +y."""
    followers = [table_1_row(number) for number in (1, 2, 3)]
    if positions:
        followers = [
            {**f, "position": list(p)} for f, p in zip(followers, SMALL_POSITIONS, strict=True)
        ]
    return {
        "simulation": {"dt": 0.01, "duration": 2.0, "seed": 0},
        "leader": {
            "position": [0.0, 0.0, 0.0],
            "speed": 0.5,
            "segments": [
                {"until": 1.0, "direction": [1.0, 0.0, 0.0]},
                {"until": 2.0, "direction": [0.0, 1.0, 0.0]},
            ],
        },
        "followers": followers,
    }


COMMAND = [sys.executable, "-m", "swarmnav"]
"""The command line, as a user runs it."""
ENV = {**os.environ, "COLUMNS": "200", "NO_COLOR": "1", "TERM": "dumb"}
"""A plain terminal: wide, no colours, so output can be matched."""


def run_cli(
    *args: str | Path,
    cwd: Path | None = None,
    timeout: float = 600,
    env: dict[str, str] | None = None,
) -> subprocess.CompletedProcess[str]:
    """``swarmnav ARGS`` in a subprocess; its exit status, stdout and stderr as text.
    ``env`` adds to (or replaces) variables of the environment."""
    return subprocess.run(
        [*COMMAND, *map(str, args)],
        capture_output=True,
        text=True,
        env={**ENV, **(env or {})},
        cwd=cwd,
        timeout=timeout,
        check=False,
    )


def run_main(monkeypatch: Any, capsys: Any, *args: str | Path) -> tuple[int, str, str]:
    """``swarmnav ARGS`` through the entry point in this process (faster than
    :func:`run_cli`); its exit status, stdout and stderr."""
    import pytest

    from swarmnav import cli

    monkeypatch.setattr(sys, "argv", ["swarmnav", *map(str, args)])
    with pytest.raises(SystemExit) as exit_info:
        cli.main()
    captured = capsys.readouterr()
    code = exit_info.value.code
    return (0 if code is None else code), captured.out, captured.err


PACKAGE = Path(__file__).resolve().parents[1] / "src" / "swarmnav"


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


def grid_selection(table, prev_pos, pos, target, seed, order=None):
    """One call of the loop's grid-based selection with every mover due for a test; the
    movers are taken in index order, or in the order of the permutation ``order``."""
    target = target.copy()
    t_select = np.full(len(target), np.nan)
    resting = np.flatnonzero(target == kernels.NO_TARGET)
    resting = resting[resting > 0]
    movers = np.flatnonzero((target != kernels.NO_TARGET) | (np.arange(len(target)) == 0))
    if order is not None:
        movers = movers[order(len(movers))]
    inv_cell = 1.0 / table[1:, 0].max()
    grid_arrays = grid.build(pos, resting, inv_cell)
    floor_gap = table[1:, 0].max() - table[1:, 1].max()
    loop.select_step(
        table, prev_pos, pos, target, t_select, np.zeros(len(pos)), np.zeros(len(pos)),
        grid_arrays, inv_cell, floor_gap, seed, 1, 1.0, _scratch(len(pos))[:5],
        np.zeros(len(pos), dtype=np.int64), movers, len(movers),
    )  # fmt: skip
    return target, t_select
