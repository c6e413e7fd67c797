"""Initial placement: Assumption 1 checked, and valid placements generated from a seed.

Positions are ``(n + 1, 3)`` arrays in m: row 0 the leader, row ``i`` follower ``i``.
Assumption 1: for every follower ``i`` some other agent lies in its band
``rho''_i < |x_j - x_i| < rho'_i`` and none lies within ``rho''_i``; some follower has the
leader in its band. The initial sensing graph must also be leader semi-connected.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import PlacementError
from .kernels import leader_semi_connected
from .model import Follower, parameter_table


def agent_name(index: int) -> str:
    """``"the leader"`` for row 0, ``"follower i"`` otherwise."""
    return "the leader" if index == 0 else f"follower {index}"


def assumption1_problems(positions: np.ndarray, followers: Sequence[Follower]) -> list[str]:
    """Every way the placement breaks Assumption 1 or initial leader semi-connectivity.

    An empty list means the placement is valid. Each entry names the follower and why.
    """
    positions = np.asarray(positions, dtype=float)
    distances = np.linalg.norm(positions[:, None, :] - positions[None, :, :], axis=2)
    problems = []
    leader_in_a_band = False
    for i, f in enumerate(followers, start=1):
        others = np.delete(np.arange(len(positions)), i)
        d = distances[i, others]
        too_close = others[d <= f.inner_radius]
        if len(too_close):
            j = too_close[np.argmin(distances[i, too_close])]
            problems.append(
                f"follower {i}: {agent_name(j)} is within its inner_radius "
                f"({distances[i, j]:.4g} m <= {f.inner_radius:g} m)"
            )
        in_band = others[(d > f.inner_radius) & (d < f.outer_radius)]
        if len(in_band) == 0:
            nearest = others[np.argmin(d)]
            problems.append(
                f"follower {i}: no agent in its band {f.inner_radius:g} m < r < "
                f"{f.outer_radius:g} m (nearest is {agent_name(nearest)} at "
                f"{distances[i, nearest]:.4g} m)"
            )
        leader_in_a_band |= bool(np.any(in_band == 0))
    if not leader_in_a_band:
        problems.append("no follower has the leader in its band (inner_radius < r < outer_radius)")
    unreachable = _unreachable_from_leader(positions, followers)
    if unreachable:
        listed = ", ".join(str(i) for i in unreachable)
        who = "follower" if len(unreachable) == 1 else "followers"
        problems.append(
            f"{who} {listed}: not reachable from the leader in the initial sensing graph"
        )
    return problems


def check_placement(positions: np.ndarray, followers: Sequence[Follower]) -> None:
    """Raise :class:`PlacementError` listing every problem, if there is any."""
    problems = assumption1_problems(positions, followers)
    if problems:
        raise PlacementError(problems)


def generate_placement(
    followers: Sequence[Follower],
    leader_position: Sequence[float] = (0.0, 0.0, 0.0),
    seed: int = 0,
    max_attempts: int = 10_000,
    planar: bool = False,
) -> np.ndarray:
    """A random placement satisfying Assumption 1, reproducible from ``seed``.

    Follower 1 is put in the leader's neighbourhood, then each next follower in the band of a
    random already-placed agent (leader included), at a uniformly random direction and a
    distance uniform in the middle 90 % of its own band, avoiding every inner sphere. Each new
    follower senses the agent it was placed by, so the sensing graph is leader semi-connected
    by construction. With ``planar`` every follower lies in the leader's horizontal plane.
    Returns shape ``(n + 1, 3)``.
    """
    rng = np.random.default_rng(seed)
    n = len(followers)
    positions = np.zeros((n + 1, 3))
    positions[0] = np.asarray(leader_position, dtype=float)
    inner = np.array([0.0] + [f.inner_radius for f in followers])
    for i, f in enumerate(followers, start=1):
        margin = 0.05 * (f.outer_radius - f.inner_radius)
        for _ in range(max_attempts):
            parent = 0 if i == 1 else int(rng.integers(0, i))
            direction = rng.normal(size=3)
            if planar:
                direction[2] = 0.0
            direction /= np.linalg.norm(direction)
            radius = rng.uniform(f.inner_radius + margin, f.outer_radius - margin)
            candidate = positions[parent] + radius * direction
            d = np.linalg.norm(positions[:i] - candidate, axis=1)
            if np.all(d > f.inner_radius + margin) and np.all(d[1:] > inner[1:i] + margin):
                positions[i] = candidate
                break
        else:
            raise PlacementError(
                [f"follower {i}: no valid position found in {max_attempts} attempts"]
            )
    return positions


def _unreachable_from_leader(positions: np.ndarray, followers: Sequence[Follower]) -> list[int]:
    table = parameter_table(followers)
    visited = np.zeros(len(positions), dtype=np.bool_)
    queue = np.zeros(len(positions), dtype=np.int64)
    leader_semi_connected(table, positions, visited, queue)
    return [int(i) for i in np.flatnonzero(~visited)]
