"""1-D K-means: the within-cluster sum of squares for many independent 1-D problems at once (SSD, eq. 5).

In one dimension a cluster of an optimal partition is a contiguous run of the sorted points: small
problems are solved exactly by dynamic programming over runs, larger ones by Lloyd's algorithm on
sorted data from several starting partitions (like scikit-learn's ``n_init``).
"""

from __future__ import annotations

import numpy as np

from bt_learner_ros.errors import LearningError

EXACT_KMEANS_MAX_N = 64
"""Up to this many points per problem, 1-D K-means is solved exactly by dynamic programming."""
KMEANS_RANDOM_STARTS = 2
"""Above, Lloyd's algorithm runs from 3 deterministic and this many seeded random partitions."""


def _prefix_sums(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sorted, per-column normalised points: (u, prefix sums of u, of u^2, scale), u of shape (B, N)."""
    x = np.sort(np.asarray(points, dtype=float), axis=0).T  # (B, N)
    low = x[:, :1]
    span = x[:, -1:] - low
    scale = np.where(span > 0, span, 1.0)[:, 0]
    u = (x - low) / scale[:, None]  # in [0, 1], numerically friendly
    zeros = np.zeros((x.shape[0], 1))
    return u, np.concatenate([zeros, np.cumsum(u, axis=1)], axis=1), np.concatenate(
        [zeros, np.cumsum(u * u, axis=1)], axis=1), scale


def _dp_wcss(p1: np.ndarray, p2: np.ndarray, positions: np.ndarray, k_max: int) -> tuple[np.ndarray, np.ndarray]:
    """Optimal WCSS for K = 1..k_max over partitions whose cuts lie at ``positions``.

    Dynamic programming over contiguous runs of sorted points: ``D_K(j) = min_i D_{K-1}(i) + SSE(i, j)``.

    Args:
        p1, p2: prefix sums of the sorted points and their squares, shape (B, N+1).
        positions: the allowed cut positions, shape (M+1,), increasing from 0 to N.
        k_max: the largest K.

    Returns:
        WCSS of shape (k_max, B), and the optimal bounds for k_max of shape (B, k_max+1) (point indices).
    """
    m = len(positions) - 1
    a1, a2 = p1[:, positions], p2[:, positions]  # (B, M+1)
    i = np.arange(m + 1)[:, None]
    j = np.arange(m + 1)[None, :]
    length = np.where(j > i, positions[None, :] - positions[:, None], 1)
    seg1 = a1[:, None, :] - a1[:, :, None]  # (B, i, j): sum over the run [pos_i, pos_j)
    seg2 = a2[:, None, :] - a2[:, :, None]
    cost = np.where(j > i, np.maximum(seg2 - seg1 * seg1 / length, 0.0), np.inf)
    best = cost[:, 0, :]  # K = 1: one run [0, pos_j)
    results = [best[:, m]]
    choices = []
    for _ in range(2, k_max + 1):
        total = best[:, :, None] + cost
        choice = np.argmin(total, axis=1)  # (B, j): where the last run starts
        best = np.take_along_axis(total, choice[:, None, :], axis=1)[:, 0, :]
        choices.append(choice)
        results.append(best[:, m])
    rows = np.arange(p1.shape[0])
    cut = np.full(p1.shape[0], m)
    bounds = [cut]
    for choice in reversed(choices):
        cut = choice[rows, cut]
        bounds.append(cut)
    bounds.append(np.zeros(p1.shape[0], int))
    return np.stack(results), positions[np.stack(bounds[::-1], axis=1)]


def _lloyd_wcss(u: np.ndarray, p1: np.ndarray, p2: np.ndarray, bounds: np.ndarray, max_iterations: int) -> np.ndarray:
    """WCSS after Lloyd's algorithm on sorted 1-D data from the partition ``bounds`` (B, k+1), shape (B,).

    Assignment by a search of the midpoints between centroids, update from prefix sums; all columns at
    once. Lloyd never increases the WCSS of its starting partition.
    """
    n_columns, n = u.shape
    k = bounds.shape[1] - 1
    rows = np.arange(n_columns)[:, None]
    offsets = 2.0 * np.arange(n_columns)[:, None]
    keys = (u + offsets).ravel()  # rows kept apart -> one sorted array for all columns
    first = np.zeros((n_columns, 1), int)
    last = np.full((n_columns, 1), n)

    def wcss(b: np.ndarray) -> np.ndarray:
        counts = np.diff(b, axis=1)
        sums = p1[rows, b[:, 1:]] - p1[rows, b[:, :-1]]
        squares = p2[rows, b[:, 1:]] - p2[rows, b[:, :-1]]
        return np.maximum(np.where(counts > 0, squares - sums * sums / np.maximum(counts, 1), 0.0).sum(axis=1), 0.0)

    best = wcss(bounds)
    centroids = np.zeros((n_columns, k))
    for _ in range(max_iterations):
        counts = np.diff(bounds, axis=1)
        sums = p1[rows, bounds[:, 1:]] - p1[rows, bounds[:, :-1]]
        centroids = np.where(counts > 0, sums / np.maximum(counts, 1), centroids)
        centroids = np.maximum.accumulate(centroids, axis=1)  # keep them ordered
        midpoints = 0.5 * (centroids[:, :-1] + centroids[:, 1:])
        found = np.searchsorted(keys, (midpoints + offsets).ravel(), side="right").reshape(midpoints.shape)
        new_bounds = np.concatenate([first, found - n * np.arange(n_columns)[:, None], last], axis=1)
        if np.array_equal(new_bounds, bounds):
            break
        bounds = new_bounds
        best = np.minimum(best, wcss(bounds))
    return best


def _starts(u: np.ndarray, k: int) -> list[np.ndarray]:
    """Starting partitions for Lloyd, each (B, k+1): equal counts, equal widths, the widest gaps, and
    :data:`KMEANS_RANDOM_STARTS` seeded random cuts."""
    n_columns, n = u.shape
    first = np.zeros((n_columns, 1), int)
    last = np.full((n_columns, 1), n)
    widths = np.stack([np.count_nonzero(u <= c / k - 1e-12, axis=1) for c in range(1, k)], axis=1)
    gaps = np.sort(np.argsort(-np.diff(u, axis=1), axis=1, kind="stable")[:, : k - 1], axis=1) + 1
    starts = [np.tile(np.round(np.linspace(0, n, k + 1)).astype(int), (n_columns, 1)),
              np.concatenate([first, widths, last], axis=1), np.concatenate([first, gaps, last], axis=1)]
    rng = np.random.default_rng(0)
    for _ in range(KMEANS_RANDOM_STARTS):
        cuts = np.sort(np.argsort(rng.random((n_columns, n - 1)), axis=1)[:, : k - 1], axis=1) + 1
        starts.append(np.concatenate([first, cuts, last], axis=1))
    return starts


def kmeans_1d_wcss_by_k(points: np.ndarray, k_max: int, max_iterations: int = 50) -> np.ndarray:
    """Within-cluster sum of squares of 1-D K-means for K = 1..k_max, for many columns at once.

    In one dimension a cluster of an optimal partition is a contiguous run of the sorted points. Up to
    :data:`EXACT_KMEANS_MAX_N` points (six demonstrations x N_p = 5 gives 30) the optimum is found
    exactly by dynamic programming over runs. Above (whose cost grows as K N^2), Lloyd's algorithm on
    sorted data runs from several starting partitions (equal counts, equal widths, the widest gaps,
    seeded random cuts) and the best is kept, like scikit-learn's ``n_init`` -- a local optimum, so
    an upper bound of the optimum. All columns are computed together: no Python loop per column or
    per sample. Deterministic.

    Args:
        points: shape (N, B): N data points for each of B independent problems (features).
        k_max: the largest K, 1 <= k_max <= N.
        max_iterations: Lloyd iterations at most per start.

    Returns:
        Shape (k_max, B): row K-1 is ``sum_c sum_i dist(v_i^c, mu_c)^2`` for K clusters, in the squared
        unit of ``points``.
    """
    points = np.asarray(points, dtype=float)
    n = points.shape[0]
    if not 1 <= k_max <= n:
        raise LearningError(f"K-means needs 1 <= K <= N, got K={k_max}, N={n}")
    if points.shape[1] == 0:
        return np.zeros((k_max, 0))
    u, p1, p2, scale = _prefix_sums(points)
    if n <= EXACT_KMEANS_MAX_N:
        positions = np.arange(n + 1)
        chunk = max(1, 4_000_000 // (len(positions) ** 2))  # bound the (B, N+1, N+1) arrays to ~32 MB each
        wcss = np.concatenate([_dp_wcss(p1[c:c + chunk], p2[c:c + chunk], positions, k_max)[0]
                               for c in range(0, u.shape[0], chunk)], axis=1)
    else:
        rows = [np.maximum(p2[:, -1] - p1[:, -1] ** 2 / n, 0.0)]
        for k in range(2, k_max + 1):
            rows.append(np.minimum.reduce([_lloyd_wcss(u, p1, p2, b, max_iterations) for b in _starts(u, k)]))
        wcss = np.stack(rows)
    return wcss * scale**2


def kmeans_1d_wcss(points: np.ndarray, k: int, max_iterations: int = 50,
                   stop_below: float | None = None) -> np.ndarray:
    """Within-cluster sum of squares of 1-D K-means with ``k`` clusters, shape (B,); see
    :func:`kmeans_1d_wcss_by_k` (exact up to :data:`EXACT_KMEANS_MAX_N` points, else Lloyd for this K only).

    ``stop_below`` (squared unit of ``points``): with Lloyd, a column whose WCSS is already below it gets
    no further starts (its value is then an upper bound below ``stop_below``, not the best found) --
    enough when only "below or not" matters, as for SSD's threshold.
    """
    points = np.asarray(points, dtype=float)
    n = points.shape[0]
    if n <= EXACT_KMEANS_MAX_N or k == 1:
        return kmeans_1d_wcss_by_k(points, k, max_iterations)[k - 1]
    if points.shape[1] == 0:
        return np.zeros(0)
    u, p1, p2, scale = _prefix_sums(points)
    starts = _starts(u, k)
    best = np.full(u.shape[0], np.inf)
    open_ = np.ones(u.shape[0], bool)
    limit = -np.inf if stop_below is None else stop_below / scale**2
    for bounds in starts:
        rows = np.flatnonzero(open_)
        if not rows.size:
            break
        best[rows] = np.minimum(best[rows], _lloyd_wcss(u[rows], p1[rows], p2[rows], bounds[rows], max_iterations))
        open_ &= ~(best < limit)
    return best * scale**2
