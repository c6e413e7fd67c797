"""Swarm metrics beyond the paper, computed on positions at recorded frames.

Pure functions on arrays; agent axes have the leader at row 0 and follower ``i`` at row ``i``.

The **mutual sensing graph** is undirected and unweighted: followers ``i`` and ``j`` are linked
when each senses the other, ``|x_i - x_j| <= rho_i`` and ``|x_i - x_j| <= rho_j`` (``rho`` the
``sensing_radius``, m). The leader has no sensing radius in the model, so a leader-follower link
needs only the follower's radius: ``|x_0 - x_j| <= rho_j`` (the leader's entry of
``sensing_radius`` is ignored, as if it were infinite). Edges are found with a KD-tree
(:class:`scipy.spatial.cKDTree`) searched up to the largest radius, never over all pairs.

Metrics (one value per frame):

=============================  ===============================================================
name                           meaning
=============================  ===============================================================
``algebraic_connectivity``     ``lambda_2``, second-smallest eigenvalue of the graph Laplacian
                               ``L = D - A`` (dimensionless, links per agent); 0 when the graph
                               is disconnected
``components``                 number of connected components of the graph (1: connected)
``tree_depth``                 depth of the target tree: most links from a follower to the
                               leader along targets (0 before any follower selects one)
``min_pair_distance``          smallest distance between any two agents, leader included (m)
=============================  ===============================================================
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.linalg import eigh
from scipy.sparse.csgraph import connected_components, laplacian
from scipy.sparse.linalg import eigsh
from scipy.spatial import cKDTree

METRIC_NAMES = ("algebraic_connectivity", "components", "tree_depth", "min_pair_distance")
"""The keys of :func:`frame_metrics`, in report order."""

METRIC_LABELS = {
    "algebraic_connectivity": r"algebraic connectivity $\lambda_2$ (dimensionless)",
    "components": "connected components",
    "tree_depth": "target-tree depth (links)",
    "min_pair_distance": "min distance between agents [m]",
}
"""Axis labels (with units) of each metric, for figures."""

DENSE_MAX_AGENTS = 200
"""Up to this many agents ``lambda_2`` comes from a dense eigensolver; beyond, from a sparse one."""


def sensing_pairs(positions: np.ndarray, sensing_radius: np.ndarray) -> np.ndarray:
    """Links ``(i, j)``, ``i < j``, of the mutual sensing graph, shape (m, 2), int.

    ``positions`` (m, shape (n+1, 3)), ``sensing_radius`` (``rho``, m, shape (n+1,); row 0,
    the leader's, is ignored: see the module docstring).
    """
    positions = np.asarray(positions, dtype=float)
    rho = np.array(sensing_radius, dtype=float)
    rho[0] = np.inf
    if len(positions) < 2:
        return np.empty((0, 2), dtype=np.intp)
    reach = float(np.max(rho[1:]))
    pairs = cKDTree(positions).query_pairs(reach, output_type="ndarray")
    if not len(pairs):
        return np.empty((0, 2), dtype=np.intp)
    gap = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
    keep = gap <= np.minimum(rho[pairs[:, 0]], rho[pairs[:, 1]])
    return pairs[keep].astype(np.intp)


def sensing_graph(positions: np.ndarray, sensing_radius: np.ndarray) -> sparse.csr_array:
    """Symmetric 0/1 adjacency (shape (n+1, n+1), sparse) of the mutual sensing graph."""
    count = len(positions)
    pairs = sensing_pairs(positions, sensing_radius)
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0]])
    ones = np.ones(len(rows))
    return sparse.csr_array((ones, (rows, cols)), shape=(count, count))


def component_count(graph: sparse.sparray | np.ndarray) -> int:
    """Number of connected components of the undirected ``graph`` (adjacency, (N, N))."""
    count, _ = connected_components(sparse.csr_array(graph), directed=False)
    return int(count)


def algebraic_connectivity(graph: sparse.sparray | np.ndarray) -> float:
    """``lambda_2`` of the Laplacian ``L = D - A`` of ``graph`` (adjacency, (N, N)).

    0 when the graph is disconnected (or has fewer than two vertices). Dense eigensolver up to
    :data:`DENSE_MAX_AGENTS` vertices, shift-invert Lanczos beyond.
    """
    graph = sparse.csr_array(graph, dtype=float)
    count = graph.shape[0]
    if count < 2 or component_count(graph) > 1:
        return 0.0
    lap = laplacian(graph)
    if count <= DENSE_MAX_AGENTS:
        (value,) = eigh(lap.toarray(), eigvals_only=True, subset_by_index=[1, 1])
    else:
        shift = -1e-3  # L - shift*I is positive definite: eigenvalues nearest it are 0, lambda_2
        values = eigsh(sparse.csc_matrix(lap), k=2, sigma=shift, which="LM", tol=1e-10)[0]
        value = np.sort(values)[1]
    return float(max(value, 0.0))


def tree_depth(targets: np.ndarray) -> int:
    """Depth of the target tree: most links from a follower to the leader (agent 0).

    ``targets`` (shape (n+1,)): each agent's target, 0 the leader, -1 none (row 0, the
    leader's, is ignored). Followers without a target, or whose chain of targets does not reach
    the leader, are left out; 0 when no follower has a target.
    """
    targets = np.asarray(targets, dtype=np.intp)
    depth = np.full(len(targets), -1, dtype=np.intp)
    depth[0] = 0
    has = targets >= 0
    has[0] = False
    parent = np.where(has, targets, 0)
    for _ in range(len(targets)):
        ready = has & (depth < 0) & (depth[parent] >= 0)
        if not ready.any():
            break
        depth[ready] = depth[parent[ready]] + 1
    return int(depth.max())


def min_pair_distance(positions: np.ndarray) -> float:
    """Smallest distance (m) between any two agents of ``positions`` (shape (N, 3), N >= 2)."""
    positions = np.asarray(positions, dtype=float)
    if len(positions) < 2:
        return float("nan")
    gaps, _ = cKDTree(positions).query(positions, k=2)
    return float(gaps[:, 1].min())


def swarm_metrics(
    positions: np.ndarray, sensing_radius: np.ndarray, targets: np.ndarray
) -> dict[str, float]:
    """Every metric of :data:`METRIC_NAMES` for one frame.

    ``positions`` (m, (n+1, 3)), ``sensing_radius`` (``rho``, m, (n+1,), leader row ignored),
    ``targets`` ((n+1,), 0 the leader, -1 none) as held at that frame.
    """
    graph = sensing_graph(positions, sensing_radius)
    return {
        "algebraic_connectivity": algebraic_connectivity(graph),
        "components": float(component_count(graph)),
        "tree_depth": float(tree_depth(targets)),
        "min_pair_distance": min_pair_distance(positions),
    }


def targets_at(time: float, targets: np.ndarray, t_select: np.ndarray) -> np.ndarray:
    """The targets held at ``time`` (s): ``targets[i]`` once ``t_select[i] <= time``, else -1.

    ``targets`` and ``t_select`` (s, NaN if never) are the final ones of a run, shape (n+1,).
    """
    held = np.asarray(t_select) <= time  # NaN compares False: never selected
    return np.where(held, targets, -1)


def frame_metrics(
    times: np.ndarray,
    positions: np.ndarray,
    sensing_radius: np.ndarray,
    targets: np.ndarray,
    t_select: np.ndarray,
) -> dict[str, np.ndarray]:
    """Every metric of :data:`METRIC_NAMES` at every recorded frame, each of shape (F,).

    ``times`` (s, (F,)), ``positions`` (m, (F, n+1, 3)), ``sensing_radius`` (``rho``, m,
    (n+1,) with the leader's row ignored, or (n,) for the followers only), ``targets`` and
    ``t_select`` (s) the final ones of the run ((n+1,)): at frame time ``t`` a follower holds
    its target when ``t_select <= t``. ``components`` and ``tree_depth`` are whole numbers
    stored as floats. Small swarms (up to :data:`BATCH_MAX_AGENTS` agents) are done for all
    frames at once with dense arrays; larger ones frame by frame with a KD-tree.
    """
    positions = np.asarray(positions, dtype=float)
    times = np.asarray(times, dtype=float)
    rho = np.asarray(sensing_radius, dtype=float)
    if len(rho) == positions.shape[1] - 1:
        rho = np.concatenate([[np.inf], rho])
    out = {name: np.empty(len(times)) for name in METRIC_NAMES}
    out["tree_depth"][:] = _depth_over_time(times, targets, t_select)
    if positions.shape[1] <= BATCH_MAX_AGENTS:
        step = max(1, _BATCH_CELLS // positions.shape[1] ** 2)
        for begin in range(0, len(times), step):
            chunk = slice(begin, begin + step)
            lam, comp, gap = _dense_batch(positions[chunk], rho)
            out["algebraic_connectivity"][chunk] = lam
            out["components"][chunk] = comp
            out["min_pair_distance"][chunk] = gap
        return out
    for frame in range(len(times)):
        graph = sensing_graph(positions[frame], rho)
        out["algebraic_connectivity"][frame] = algebraic_connectivity(graph)
        out["components"][frame] = component_count(graph)
        out["min_pair_distance"][frame] = min_pair_distance(positions[frame])
    return out


BATCH_MAX_AGENTS = 48
"""Up to this many agents :func:`frame_metrics` works on stacks of dense (N, N) matrices."""

_BATCH_CELLS = 2_000_000  # matrix entries per stack, to bound memory


def _depth_over_time(times: np.ndarray, targets: np.ndarray, t_select: np.ndarray) -> np.ndarray:
    """:func:`tree_depth` at each time: computed once per distinct set of held targets."""
    events = np.unique(np.asarray(t_select)[np.isfinite(t_select)])
    depths = np.array([tree_depth(targets_at(t, targets, t_select)) for t in events] or [0])
    slot = np.searchsorted(events, times, side="right") - 1  # last event at or before t
    return np.where(slot >= 0, depths[np.maximum(slot, 0)], 0).astype(float)


def _dense_batch(positions: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, ...]:
    """``lambda_2``, component count and min pair distance for a stack (B, N, 3) of frames.

    Components: the reachability matrix ``R`` (boolean closure of ``A + I`` by repeated
    squaring) gives ``sum_i 1 / |component(i)|`` = the number of components.
    """
    count = positions.shape[1]
    gap = np.linalg.norm(positions[:, :, None, :] - positions[:, None, :, :], axis=-1)
    reach = np.minimum(rho[:, None], rho[None, :])
    np.fill_diagonal(reach, -1.0)
    adjacency = (gap <= reach).astype(float)
    np.einsum("bii->bi", gap)[:] = np.inf
    closure = adjacency + np.eye(count)
    for _ in range(max(1, int(np.ceil(np.log2(max(count - 1, 1)))))):
        closure = np.minimum(closure @ closure, 1.0)
    components = np.sum(1.0 / closure.sum(axis=2), axis=1)
    components = np.rint(components)
    lap = -adjacency
    np.einsum("bii->bi", lap)[:] = adjacency.sum(axis=2)
    second = np.linalg.eigvalsh(lap)[:, 1] if count >= 2 else np.zeros(len(positions))
    lam = np.where(components == 1, np.maximum(second, 0.0), 0.0)
    return lam, components, gap.min(axis=(1, 2))
