"""Swarm metrics beyond the paper, computed on positions at recorded frames.

Pure functions on arrays; agent axes have the leader at row 0 and follower ``i`` at row ``i``.

The **mutual sensing graph** is undirected and unweighted: followers ``i`` and ``j`` are linked
when each senses the other, ``|x_i - x_j| <= rho_i`` and ``|x_i - x_j| <= rho_j`` (``rho`` the
``sensing_radius``, m). The leader has no sensing radius in the model, so a leader-follower link
needs only the follower's radius: ``|x_0 - x_j| <= rho_j`` (the leader's entry of
``sensing_radius`` is ignored, as if it were infinite). Edges, components and the closest
pair come from one compiled pass over a hash grid (:mod:`swarmnav.frames.sensing_graph`), never
over all pairs; ``lambda_2`` of large graphs from a compiled, warm-started LOBPCG
(:mod:`swarmnav.frames.fiedler`).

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

from typing import TYPE_CHECKING, Any

import numpy as np

from ..method.imperfections import vanish_times
from .fiedler import fiedler_pair, principal_start
from .sensing_graph import mutual_graph

if TYPE_CHECKING:  # SciPy is imported on first use: the paper's swarm never needs it
    from scipy import sparse

METRIC_NAMES = ("algebraic_connectivity", "components", "tree_depth", "min_pair_distance")
"""The keys of :func:`frame_metrics`, in report order."""

METRIC_LABELS = {
    "algebraic_connectivity": (r"algebraic connectivity $\lambda_2$", r"$\lambda_2$ [-]"),
    "components": ("connected components of the mutual sensing graph", "components"),
    "tree_depth": ("depth of the target tree", "depth [links]"),
    "min_pair_distance": ("smallest distance between any two agents", "distance [m]"),
}
"""Title and axis label (with units) of each metric, for figures."""

DENSE_MAX_AGENTS = 200
"""Up to this many agents ``lambda_2`` comes from a dense eigensolver; beyond, from a sparse one."""

DIRECT_MAX_AGENTS = 2000
"""Up to this many agents a graph given without positions or a warm start has ``L`` factorised
(shift-invert); otherwise the solver iterates (LOBPCG: cost about linear in the number of links
per iteration)."""


def sensing_pairs(positions: np.ndarray, sensing_radius: np.ndarray) -> np.ndarray:
    """Links ``(i, j)``, ``i < j``, of the mutual sensing graph, shape (m, 2), int, sorted.

    ``positions`` (m, shape (n+1, 3)), ``sensing_radius`` (``rho``, m, shape (n+1,); row 0,
    the leader's, is ignored: see the module docstring).
    """
    if len(positions) < 2:
        return np.empty((0, 2), dtype=np.intp)
    indptr, indices, _, _ = mutual_graph(positions, sensing_radius)
    rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    upper = indices > rows
    return np.column_stack([rows[upper], indices[upper]]).astype(np.intp)


def sensing_graph(positions: np.ndarray, sensing_radius: np.ndarray) -> sparse.csr_array:
    """Symmetric 0/1 adjacency (shape (n+1, n+1), sparse) of the mutual sensing graph."""
    indptr, indices, _, _ = mutual_graph(positions, sensing_radius)
    return _adjacency(indptr, indices)


def _adjacency(indptr: np.ndarray, indices: np.ndarray) -> sparse.csr_array:
    from scipy import sparse

    count = len(indptr) - 1
    return sparse.csr_array((np.ones(len(indices)), indices, indptr), shape=(count, count))


def component_count(graph: sparse.sparray | np.ndarray) -> int:
    """Number of connected components of the undirected ``graph`` (adjacency, (N, N))."""
    from scipy import sparse
    from scipy.sparse.csgraph import connected_components

    count, _ = connected_components(sparse.csr_array(graph), directed=False)
    return int(count)


def algebraic_connectivity(
    graph: sparse.sparray | np.ndarray, guess: np.ndarray | None = None
) -> float:
    """``lambda_2`` of the Laplacian ``L = D - A`` of ``graph`` (0/1 adjacency, (N, N)).

    0 when the graph is disconnected (or has fewer than two vertices). A dense eigensolver up
    to :data:`DENSE_MAX_AGENTS` vertices. Beyond: the compiled LOBPCG of
    :mod:`swarmnav.frames.fiedler` when ``guess`` (shape (N, 2), e.g. :func:`fiedler_block` of
    the previous frame) warm-starts it or above :data:`DIRECT_MAX_AGENTS` vertices, else (or
    if LOBPCG does not converge) shift-invert Lanczos.
    """
    return _connectivity(graph, guess)[0]


def fiedler_block(
    graph: sparse.sparray | np.ndarray, guess: np.ndarray | None = None
) -> np.ndarray | None:
    """The eigenvectors of ``lambda_2`` and ``lambda_3`` ((N, 2)), for warm-starting
    :func:`algebraic_connectivity` on a similar graph; None for small or split graphs."""
    return _connectivity(graph, guess)[1]


def _connectivity(
    graph: sparse.sparray | np.ndarray, guess: np.ndarray | None
) -> tuple[float, np.ndarray | None]:
    from scipy import sparse

    graph = sparse.csr_array(graph, dtype=float)
    graph.sort_indices()
    components = component_count(graph) if graph.shape[0] else 0
    return _spectrum(graph.indptr, graph.indices, components, None, guess)


def _spectrum(
    indptr: np.ndarray,
    indices: np.ndarray,
    components: int,
    positions: np.ndarray | None,
    guess: np.ndarray | None,
) -> tuple[float, np.ndarray | None]:
    """``lambda_2`` of the graph given by compressed rows (``components`` of it), and the
    Fiedler block for the next warm start. LOBPCG starts from ``guess``, else from the principal
    axes of ``positions`` ((N, 3), m) when given; without either, graphs of up to
    :data:`DIRECT_MAX_AGENTS` vertices are factorised (shift-invert) and larger ones start from
    random vectors."""
    from scipy.linalg import eigh
    from scipy.sparse.csgraph import laplacian

    count = len(indptr) - 1
    if count < 2 or components > 1:
        return 0.0, None
    if count <= DENSE_MAX_AGENTS:
        lap = laplacian(_adjacency(indptr, indices)).toarray()
        (value,) = eigh(lap, eigvals_only=True, subset_by_index=[1, 1])
        return float(max(value, 0.0)), None
    warm = guess is not None and guess.shape == (count, 2)
    if warm or positions is not None or count > DIRECT_MAX_AGENTS:
        if warm:
            start = guess
        elif positions is not None:
            start = principal_start(positions)
        else:
            start = np.random.default_rng(0).normal(size=(count, 2))
        value, _, block, converged, _ = fiedler_pair(indptr, indices, start)
        if converged:
            return max(value, 0.0), block
    value, block = _shift_invert_second(laplacian(_adjacency(indptr, indices)))
    return max(value, 0.0), block


def _shift_invert_second(lap: sparse.csr_array) -> tuple[float, np.ndarray]:
    """``lambda_2`` of a connected Laplacian by shift-invert Lanczos, with the eigenvectors of
    ``lambda_2`` and ``lambda_3`` (a warm start for the compiled LOBPCG)."""
    from scipy import sparse
    from scipy.sparse.linalg import eigsh

    shift = -1e-3  # L - shift*I is positive definite: eigenvalues nearest it are 0, lambda_2, ...
    values, vectors = eigsh(sparse.csc_matrix(lap), k=3, sigma=shift, which="LM", tol=1e-10)
    order = np.argsort(values)
    return float(values[order[1]]), np.ascontiguousarray(vectors[:, order[1:3]])


class MetricsTracker:
    """The mutual-graph metrics of one swarm frame after frame, keeping what the next frame
    reuses: the previous graph (unchanged: the same ``lambda_2``) and its Fiedler vectors
    (a warm start when it changed).

    ``sensing_radius`` (``rho``, m, (n+1,) with the leader's row ignored).
    """

    def __init__(self, sensing_radius: np.ndarray) -> None:
        self.rho = np.array(sensing_radius, dtype=float)
        self.rho[0] = np.inf
        self._graph: tuple[np.ndarray, np.ndarray] | None = None
        self._lam = float("nan")
        self._block: np.ndarray | None = None
        self._restricted: dict[bytes, MetricsTracker] = {}

    def restricted(self, alive: np.ndarray) -> MetricsTracker:
        """The tracker of the swarm of the agents ``alive`` (bool mask, the leader first),
        kept from call to call."""
        key = np.packbits(alive).tobytes() + len(alive).to_bytes(8, "little")
        if key not in self._restricted:
            self._restricted[key] = MetricsTracker(self.rho[alive])
        return self._restricted[key]

    def frame(self, positions: np.ndarray, spectrum: bool = True) -> tuple[float, int, float]:
        """``(lambda_2, components, min_pair_distance)`` at ``positions`` (m, (n+1, 3));
        ``lambda_2`` is NaN unless ``spectrum`` (and then the graph's links are not kept)."""
        indptr, indices, components, closest = mutual_graph(positions, self.rho, spectrum)
        if not np.isfinite(closest):
            closest = min_pair_distance(positions)
        if not spectrum:
            return float("nan"), components, closest
        previous = self._graph
        if previous is None or not (
            np.array_equal(previous[0], indptr) and np.array_equal(previous[1], indices)
        ):
            self._graph = (indptr, indices)
            self._lam, block = _spectrum(indptr, indices, components, positions, self._block)
            self._block = block if block is not None else self._block
        return self._lam, components, closest


def tree_depth(targets: np.ndarray) -> int:
    """Depth of the target tree: most links from a follower to the leader (agent 0).

    ``targets`` (shape (n+1,)): each agent's target, 0 the leader, -1 none (row 0, the
    leader's, is ignored). Followers without a target, or whose chain of targets does not reach
    the leader, are left out; 0 when no follower has a target.
    """
    depth, _ = _chain_depths(targets, np.zeros(len(targets)))
    return int(depth.max())


def _chain_depths(targets: np.ndarray, t_select: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per agent: the number of links to the leader along its targets (-1 when the chain does
    not reach it; 0 for the leader), and the time (s) from which the whole chain is held (the
    latest ``t_select`` along it). Followers with a non-finite ``t_select`` hold no target."""
    targets = np.asarray(targets, dtype=np.intp)
    t_select = np.asarray(t_select, dtype=float)
    depth = np.full(len(targets), -1, dtype=np.intp)
    depth[0] = 0
    held_from = np.full(len(targets), -np.inf)
    has = (targets >= 0) & np.isfinite(t_select)
    has[0] = False
    parent = np.where(has, targets, 0)
    for _ in range(len(targets)):
        ready = has & (depth < 0) & (depth[parent] >= 0)
        if not ready.any():
            break
        depth[ready] = depth[parent[ready]] + 1
        held_from[ready] = np.maximum(t_select[ready], held_from[parent[ready]])
    return depth, held_from


def min_pair_distance(positions: np.ndarray) -> float:
    """Smallest distance (m) between any two agents of ``positions`` (shape (N, 3), N >= 2)."""
    positions = np.asarray(positions, dtype=float)
    if len(positions) < 2:
        return float("nan")
    from scipy.spatial import cKDTree

    gaps, _ = cKDTree(positions).query(positions, k=2)
    return float(gaps[:, 1].min())


def swarm_metrics(
    positions: np.ndarray, sensing_radius: np.ndarray, targets: np.ndarray
) -> dict[str, float]:
    """Every metric of :data:`METRIC_NAMES` for one frame.

    ``positions`` (m, (n+1, 3)), ``sensing_radius`` (``rho``, m, (n+1,), leader row ignored),
    ``targets`` ((n+1,), 0 the leader, -1 none) as held at that frame.
    """
    lam, components, closest = MetricsTracker(sensing_radius).frame(positions)
    return {
        "algebraic_connectivity": lam,
        "components": float(components),
        "tree_depth": float(tree_depth(targets)),
        "min_pair_distance": closest,
    }


def scheduled(
    first: int, count: int, every: int, spectrum_every: int
) -> tuple[np.ndarray, np.ndarray]:
    """Which of the ``count`` frames from run frame ``first`` on get the metrics: their indices
    (from 0 at ``first``) where the run frame is a multiple of ``every`` (0: none), and whether
    ``lambda_2`` is evaluated there too (the run frame a multiple of ``spectrum_every``)."""
    frames = np.arange(first, first + count)
    chosen = frames % every == 0 if every else np.zeros(count, bool)
    if not spectrum_every:
        return np.flatnonzero(chosen), np.zeros(int(chosen.sum()), bool)
    return np.flatnonzero(chosen), frames[chosen] % spectrum_every == 0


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
    spectrum: np.ndarray | None = None,
    tracker: MetricsTracker | None = None,
    gone_at: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Every metric of :data:`METRIC_NAMES` at every given frame, each of shape (F,).

    ``times`` (s, (F,)), ``positions`` (m, (F, n+1, 3)), ``sensing_radius`` (``rho``, m,
    (n+1,) with the leader's row ignored, or (n,) for the followers only), ``targets`` and
    ``t_select`` (s) the final ones of the run ((n+1,)): at frame time ``t`` a follower holds
    its target when ``t_select <= t``. ``components`` and ``tree_depth`` are whole numbers
    stored as floats. ``spectrum`` (bool, (F,); default all) says at which frames
    ``algebraic_connectivity`` is evaluated (NaN at the others). ``gone_at`` (s, (n+1,);
    default never) is when each agent stops existing (a vanished robot): from then on it is
    not in the graph and not in any pair. Small swarms (up to :data:`BATCH_MAX_AGENTS`
    agents) are done for all frames at once with dense arrays; larger ones frame by frame by
    ``tracker`` (pass the same one for the frames of one run, in order, to reuse each frame's
    graph and Fiedler vectors in the next).
    """
    positions = np.asarray(positions, dtype=float)
    times = np.asarray(times, dtype=float)
    rho = np.array(sensing_radius, dtype=float)
    if len(rho) == positions.shape[1] - 1:
        rho = np.concatenate([[np.inf], rho])
    rho[0] = np.inf  # the leader links to every follower that senses it
    spectrum = np.ones(len(times), bool) if spectrum is None else np.asarray(spectrum, bool)
    out = {name: np.empty(len(times)) for name in METRIC_NAMES}
    out["tree_depth"][:] = _depth_over_time(times, targets, t_select)
    tracker = MetricsTracker(rho) if tracker is None else tracker
    for frames, alive in _alive_spans(times, gone_at):
        if alive is None:
            _mutual_metrics(positions[frames], rho, spectrum[frames], tracker, out, frames)
        else:
            _mutual_metrics(
                positions[frames][:, alive], rho[alive], spectrum[frames],
                tracker.restricted(alive), out, frames,
            )  # fmt: skip
    return out


def _alive_spans(times: np.ndarray, gone_at: np.ndarray | None):
    """Runs of consecutive frames in which the same agents exist: ``(frames, alive)`` with
    ``frames`` an index array and ``alive`` a boolean mask of agents, or ``None`` when every
    agent exists."""
    vanishing = np.sort(gone_at[np.isfinite(gone_at)]) if gone_at is not None else []
    if len(vanishing) == 0:
        yield np.arange(len(times)), None
        return
    gone_count = np.searchsorted(vanishing, times, side="right")
    for count in np.unique(gone_count):
        frames = np.flatnonzero(gone_count == count)
        alive = None if count == 0 else gone_at > times[frames[0]]
        yield frames, alive


def _mutual_metrics(
    positions: np.ndarray,
    rho: np.ndarray,
    spectrum: np.ndarray,
    tracker: MetricsTracker,
    out: dict[str, np.ndarray],
    frames: np.ndarray,
) -> None:
    """``algebraic_connectivity``, ``components`` and ``min_pair_distance`` of the frames
    ``positions`` ((F, N, 3), m) into ``out[name][frames]``."""
    if positions.shape[1] <= BATCH_MAX_AGENTS:
        step = max(1, _BATCH_CELLS // positions.shape[1] ** 2)
        for begin in range(0, len(frames), step):
            chunk = slice(begin, begin + step)
            lam, comp, gap = _dense_batch(positions[chunk], rho)
            out["algebraic_connectivity"][frames[chunk]] = lam
            out["components"][frames[chunk]] = comp
            out["min_pair_distance"][frames[chunk]] = gap
        out["algebraic_connectivity"][frames[~spectrum]] = np.nan
        return
    for k, frame in enumerate(frames):
        lam, components, closest = tracker.frame(positions[k], bool(spectrum[k]))
        out["algebraic_connectivity"][frame] = lam
        out["components"][frame] = components
        out["min_pair_distance"][frame] = closest


BATCH_MAX_AGENTS = 48
"""Up to this many agents :func:`frame_metrics` works on stacks of dense (N, N) matrices."""

_BATCH_CELLS = 2_000_000  # matrix entries per stack, to bound memory


def _depth_over_time(times: np.ndarray, targets: np.ndarray, t_select: np.ndarray) -> np.ndarray:
    """:func:`tree_depth` of the targets held at each time, from one pass over the tree.

    Follower ``i`` counts from the time its whole chain of targets is held (the latest
    ``t_select`` along the chain), with its depth in the final tree.
    """
    depth, held_from = _chain_depths(targets, t_select)
    counted = np.flatnonzero(depth > 0)
    order = counted[np.argsort(held_from[counted], kind="stable")]
    deepest = np.maximum.accumulate(depth[order]) if len(order) else np.zeros(0, dtype=np.intp)
    slot = np.searchsorted(held_from[order], times, side="right") - 1
    return np.where(slot >= 0, deepest[np.maximum(slot, 0)] if len(order) else 0, 0).astype(float)


def _dense_batch(positions: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, ...]:
    """``lambda_2``, component count and min pair distance for a stack (B, N, 3) of frames.

    The graph changes far less often than the frames, so the spectrum and the components are
    computed once per distinct adjacency matrix. Components: the reachability matrix ``R``
    (boolean closure of ``A + I`` by repeated squaring) gives
    ``sum_i 1 / |component(i)|`` = the number of components.
    """
    count = positions.shape[1]
    gap2 = _squared_gaps(positions)
    reach2 = np.minimum(rho[:, None], rho[None, :]) ** 2
    np.fill_diagonal(reach2, -1.0)  # no self-links
    linked = gap2 <= reach2
    np.einsum("bii->bi", gap2)[:] = np.inf
    packed = np.packbits(linked.reshape(len(linked), -1), axis=1)
    rows = packed.view(np.dtype((np.void, packed.shape[1]))).ravel()  # one bytes key per frame
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    adjacency = linked[first].astype(float)
    closure = adjacency + np.eye(count)
    for _ in range(max(1, int(np.ceil(np.log2(max(count - 1, 1)))))):
        closure = np.minimum(closure @ closure, 1.0)
    components = np.rint(np.sum(1.0 / closure.sum(axis=2), axis=1))
    lap = -adjacency
    np.einsum("bii->bi", lap)[:] = adjacency.sum(axis=2)
    second = np.linalg.eigvalsh(lap)[:, 1]
    lam = np.where(components == 1, np.maximum(second, 0.0), 0.0)
    inverse = inverse.reshape(-1)
    return lam[inverse], components[inverse], np.sqrt(gap2.min(axis=(1, 2)))


def _squared_gaps(positions: np.ndarray) -> np.ndarray:
    """``|x_i - x_j|^2`` (m^2) for a stack (B, N, 3) of frames, shape (B, N, N)."""
    gap2 = np.zeros((positions.shape[0], positions.shape[1], positions.shape[1]))
    for coordinate in np.ascontiguousarray(positions.transpose(2, 0, 1)):
        step = coordinate[:, :, None] - coordinate[:, None, :]
        step *= step
        gap2 += step
    return gap2


def stored_metrics(result: Any) -> dict[str, np.ndarray] | None:
    """The metric arrays a result holds (a ``swarm_metrics`` dict, or one attribute per name of
    :data:`METRIC_NAMES`), or None when it holds none."""
    stored = getattr(result, "swarm_metrics", None)
    if isinstance(stored, dict) and all(name in stored for name in METRIC_NAMES):
        return {name: np.asarray(stored[name]) for name in METRIC_NAMES}
    if all(isinstance(getattr(result, name, None), np.ndarray) for name in METRIC_NAMES):
        return {name: getattr(result, name) for name in METRIC_NAMES}
    return None


def result_metrics(result: Any, frames: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The metrics of a :class:`~swarmnav.results.result.SimulationResult` at ``frames`` (indices;
    all by default), each of shape (len(frames),): the stored ones (:func:`stored_metrics`)
    when the result holds them, else computed with :func:`frame_metrics`."""
    chosen = slice(None) if frames is None else np.asarray(frames)
    stored = stored_metrics(result)
    if stored is not None:
        return {name: values[chosen] for name, values in stored.items()}
    scenario = result.scenario
    rho = np.array([np.inf] + [f.sensing_radius for f in scenario.followers])
    gone_at = vanish_times(scenario.imperfections, scenario.n, scenario.dt)
    return frame_metrics(
        result.times[chosen], result.positions[chosen], rho, result.targets, result.t_select,
        gone_at=gone_at,
    )  # fmt: skip


def target_depths(targets: np.ndarray, t_select: np.ndarray) -> np.ndarray:
    """Per agent, the number of target links from it to the leader (0 for the leader, -1 when
    its chain of targets does not reach the leader or it never selects); ``targets`` and
    ``t_select`` (s, NaN if never) are a run's final ones, shape (n+1,)."""
    depth, _ = _chain_depths(targets, t_select)
    return depth
