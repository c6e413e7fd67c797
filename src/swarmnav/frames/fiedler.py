"""``lambda_2`` of a large connected graph: a compiled block LOBPCG on the Laplacian.

The Laplacian ``L = D - A`` of an unweighted graph is applied from the adjacency's compressed
rows, never formed. The iteration (Knyazev's LOBPCG, block of two: ``lambda_2`` and
``lambda_3``) works in the complement of the constant vector (the null space of a connected
``L``), with the Jacobi preconditioner ``D^-1``. Each step orthonormalises the basis
``[X, W, P]`` (modified Gram-Schmidt, twice) and solves the small Rayleigh-Ritz problem, so it
stays stable near convergence. Everything runs in compiled loops on one thread: no BLAS
threads, which on a loaded machine cost more than they gain for blocks this thin.

Every Ritz value over vectors orthogonal to the constant is at least ``lambda_2``, so the
result is an upper bound; it stops when each residual ``|L x - theta x|`` is within
``tolerance * theta``, and then (Kato-Temple) ``theta - lambda_2 <= |r|^2 / gap``: relative
errors near ``tolerance^2``.

The start matters most for large swarms. Cold, the block starts from the positions' two
principal axes (centred coordinates): for a swarm spread in space the Fiedler vector is close to
a smooth function along its longest extent. Warm, from the previous evaluation's vectors.
"""

from __future__ import annotations

import numpy as np
from numba import njit

TOLERANCE = 1e-2
"""Residual norm, relative to the Ritz value, at which the iteration stops."""

MAX_ITERATIONS = 5000


def principal_start(positions: np.ndarray) -> np.ndarray:
    """Two starting vectors ((N, 2)): the centred positions (m, (N, 3)) along their two
    principal axes (from a sample of at most about 5,000 agents)."""
    centred = np.asarray(positions, dtype=float) - np.mean(positions, axis=0)
    sample = centred[:: max(1, len(centred) // 5000)]
    _, _, axes = np.linalg.svd(sample, full_matrices=False)
    return np.ascontiguousarray(centred @ axes[:2].T)


def fiedler_pair(
    indptr: np.ndarray, indices: np.ndarray, start: np.ndarray, tolerance: float = TOLERANCE
) -> tuple[float, float, np.ndarray, bool, int]:
    """``(lambda_2, lambda_3, vectors (N, 2), converged, iterations)`` of the Laplacian of the
    connected, symmetric 0/1 adjacency given by its compressed rows (``indptr``, ``indices``),
    from the block ``start`` ((N, 2), e.g. :func:`principal_start` or a previous result)."""
    block = np.array(start, dtype=float, order="C")
    if block.shape != (len(indptr) - 1, 2):
        raise ValueError("start must have shape (N, 2)")
    if np.any(np.diff(indptr) == 0):
        raise ValueError("the graph must be connected (a vertex has no link)")
    rng = np.random.default_rng(0)
    block += 1e-6 * np.abs(block).max(initial=1.0) * rng.standard_normal(block.shape)
    order = _breadth_first_order(indptr.astype(np.int64), indices.astype(np.int64))
    local_indptr, local_indices = _relabelled(indptr.astype(np.int64), indices, order)
    second, third, local, converged, iterations = _lobpcg(
        local_indptr, local_indices, block[order], tolerance, MAX_ITERATIONS
    )
    vectors = np.empty_like(local)
    vectors[order] = local
    return second, third, vectors, converged, iterations


@njit(cache=True)
def _breadth_first_order(indptr, indices):
    """The vertices in breadth-first order from vertex 0 (then from each unreached one): a
    numbering in which linked vertices are close, so the iteration's reads stay in cache."""
    count = len(indptr) - 1
    order = np.empty(count, dtype=np.int64)
    placed = np.zeros(count, dtype=np.bool_)
    head = tail = 0
    for root in range(count):
        if placed[root]:
            continue
        placed[root] = True
        order[tail] = root
        tail += 1
        while head < tail:
            i = order[head]
            head += 1
            for k in range(indptr[i], indptr[i + 1]):
                j = indices[k]
                if not placed[j]:
                    placed[j] = True
                    order[tail] = j
                    tail += 1
    return order


@njit(cache=True)
def _relabelled(indptr, indices, order):
    """Compressed rows of the same graph with vertex ``order[r]`` renumbered ``r`` (32-bit
    column numbers: half the memory traffic)."""
    count = len(order)
    rank = np.empty(count, dtype=np.int64)
    for r in range(count):
        rank[order[r]] = r
    local_indptr = np.zeros(count + 1, dtype=np.int64)
    local_indices = np.empty(len(indices), dtype=np.int32)
    for r in range(count):
        i = order[r]
        start = local_indptr[r]
        for k in range(indptr[i], indptr[i + 1]):
            local_indices[start + k - indptr[i]] = rank[indices[k]]
        local_indptr[r + 1] = start + indptr[i + 1] - indptr[i]
    return local_indptr, local_indices


@njit(cache=True)
def _apply(indptr, indices, degree, vectors, out):
    """``out = L vectors`` for ``L = D - A`` (columns of ``vectors``)."""
    for i in range(len(degree)):
        for c in range(vectors.shape[1]):
            out[i, c] = degree[i] * vectors[i, c]
        for k in range(indptr[i], indptr[i + 1]):
            j = indices[k]
            for c in range(vectors.shape[1]):
                out[i, c] -= vectors[j, c]


@njit(cache=True)
def _orthonormalize(basis, count):
    """Orthonormalise the first ``count`` columns of ``basis`` (N, 6) in place, in the
    complement of the constant vector: two rounds of Cholesky QR, each two sweeps over the rows
    (column means and Gram matrix, then ``B <- (B - mean) R^-1``). A column that turns out
    dependent on the ones before it is dropped. Returns the number kept (they come first)."""
    n = basis.shape[0]
    for _ in range(2):
        mean = np.zeros(count)
        gram = np.zeros((count, count))
        for i in range(n):
            for a in range(count):
                mean[a] += basis[i, a]
                for b in range(a + 1):
                    gram[a, b] += basis[i, a] * basis[i, b]
        mean /= n
        for a in range(count):
            for b in range(a + 1):
                gram[a, b] -= n * mean[a] * mean[b]
        keep, inverse = _cholesky_inverse(gram)
        kept = len(keep)
        if kept == 0:
            return 0
        row = np.empty(count)
        for i in range(n):
            for a in range(count):
                row[a] = basis[i, a] - mean[a]
            for c in range(kept):
                total = 0.0
                for a in range(count):
                    total += row[a] * inverse[a, c]
                basis[i, c] = total
        count = kept
    return count


@njit(cache=True)
def _cholesky_inverse(gram):
    """For a Gram matrix (lower triangle used) of columns ``B``: the columns kept (those not
    within 1e-10, relatively, of the span of the ones before) and ``W`` (count x kept) with
    ``B W`` orthonormal: ``W = R^-1`` of the Cholesky factor of the kept columns' Gram."""
    count = gram.shape[0]
    factor = np.zeros((count, count))  # lower-triangular rows of R^T, kept columns only
    keep = np.empty(count, dtype=np.int64)
    kept = 0
    for a in range(count):
        row = np.zeros(kept)
        for c in range(kept):
            total = gram[a, keep[c]] if a >= keep[c] else gram[keep[c], a]
            for d in range(c):
                total -= row[d] * factor[c, d]
            row[c] = total / factor[c, c]
        rest = gram[a, a] - np.sum(row * row)
        if gram[a, a] <= 0.0 or rest <= 1e-20 * gram[a, a]:
            continue
        factor[kept, :kept] = row
        factor[kept, kept] = np.sqrt(rest)
        keep[kept] = a
        kept += 1
    inverse = np.zeros((count, kept))  # rows: all columns (dropped ones get 0)
    for c in range(kept):  # solve R^T-lower: column c of R^-1 by back-substitution
        unit = np.zeros(kept)
        unit[c] = 1.0
        solution = np.zeros(kept)
        for r in range(kept - 1, -1, -1):
            total = unit[r]
            for d in range(r + 1, kept):
                total -= factor[d, r] * solution[d]
            solution[r] = total / factor[r, r]
        for r in range(kept):
            inverse[keep[r], c] = solution[r]
    return keep[:kept], inverse


@njit(cache=True)
def _gram(basis, image, kept):
    """The symmetric Rayleigh-Ritz matrix ``basis^T L basis`` (kept x kept), one sweep."""
    small = np.zeros((kept, kept))
    for i in range(basis.shape[0]):
        for a in range(kept):
            for b in range(a + 1):
                small[a, b] += basis[i, a] * image[i, b] + basis[i, b] * image[i, a]
    for a in range(kept):
        for b in range(a + 1):
            small[a, b] *= 0.5
            small[b, a] = small[a, b]
    return small


@njit(cache=True)
def _lobpcg(indptr, indices, block, tolerance, max_iterations):
    n = len(indptr) - 1
    degree = np.empty(n)
    for i in range(n):
        degree[i] = indptr[i + 1] - indptr[i]
    basis = np.zeros((n, 6))
    basis[:, :2] = block
    image = np.zeros((n, 6))
    theta = np.zeros(2)
    step = np.zeros(6)
    columns, with_p = 2, False
    converged = False
    iterations = 0
    for _ in range(max_iterations):
        iterations += 1
        kept = _orthonormalize(basis, columns)
        if kept < 2:
            break
        _apply(indptr, indices, degree, basis[:, :kept], image[:, :kept])
        values, weights = np.linalg.eigh(_gram(basis, image, kept))
        theta[:] = values[:2]
        norm2 = np.zeros(2)
        for i in range(n):  # one sweep: Ritz vectors, residuals, new search directions
            for c in range(2):
                ritz = ritz_image = direction = 0.0
                for k in range(kept):
                    ritz += basis[i, k] * weights[k, c]
                    ritz_image += image[i, k] * weights[k, c]
                    if k >= 2:
                        direction += basis[i, k] * weights[k, c]
                step[c] = ritz
                step[2 + c] = (ritz_image - theta[c] * ritz) / degree[i]
                step[4 + c] = direction
                norm2[c] += (ritz_image - theta[c] * ritz) ** 2
            for c in range(6):
                basis[i, c] = step[c]
        if np.sqrt(norm2[0]) <= tolerance * theta[0] and np.sqrt(norm2[1]) <= tolerance * theta[1]:
            converged = True
            break
        columns = 6 if with_p else 4
        with_p = kept > 2
    return theta[0], theta[1], basis[:, :2].copy(), converged, iterations
