"""The paper's selection criteria on plain arrays (section 2.2): VAD, VWD and SSD.

- :func:`vad` -- variance across demonstrations, eq. (2) (used by eqs. 3-4 and 8);
- :func:`vwd` -- variance within a demonstration, eq. (6) (VCA, eqs. 6-8);
- :func:`ssd` -- average squared intra-cluster distance after 1-D K-means, eq. (5), with
  ``K_max = floor(sqrt(N) / 2)`` (:func:`max_clusters`; the clustering is :mod:`bt_learner_ros.learning.kmeans`).

The selectors that apply them to each action's phases are in :mod:`bt_learner_ros.learning.selection`.
"""

from __future__ import annotations

import numpy as np

from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.kmeans import kmeans_1d_wcss_by_k


def vad(values: np.ndarray) -> np.ndarray:
    """Variance across demonstrations at every time step, eq. (2) as corrected in DESIGN.md.

    ``VAD_f(t) = 1/N_d * sum_i (psi_t^{f,d_i} - mu_t^f)^2`` (population variance).

    Args:
        values: shape (N_d, T, F), the stretched series of N_d demonstrations.

    Returns:
        Shape (T, F), m^2 for features in metres.
    """
    return np.var(np.asarray(values, dtype=float), axis=0)


def vwd(mean_series: np.ndarray, window: int) -> np.ndarray:
    """Variance within a demonstration, eq. (6): rolling variance of the mean series.

    We read ``mu_f`` in eq. (6) as the same ``mu_t^f`` as in eq. (2), the mean of the feature across
    demonstrations at stretched time t, so ``VWD_f(t) = Var(mu_f(t - w/2), ..., mu_f(t + w/2))`` with
    ``w/2 = window // 2`` samples on each side (population variance); the window is clipped at the
    ends of the series (fewer samples near the ends, as a centred rolling window with
    ``min_periods=1``).

    Args:
        mean_series: shape (T, F), ``mu_t^f``.
        window: omega, stretched samples, >= 1.

    Returns:
        Shape (T, F).
    """
    mu = np.asarray(mean_series, dtype=float)
    if window < 1:
        raise LearningError(f"VCA window must be >= 1 sample, got {window}")
    n = mu.shape[0]
    half = window // 2
    centred = mu - mu.mean(axis=0, keepdims=True)
    zeros = np.zeros((1,) + mu.shape[1:])
    s1 = np.concatenate([zeros, np.cumsum(centred, axis=0)])
    s2 = np.concatenate([zeros, np.cumsum(centred * centred, axis=0)])
    index = np.arange(n)
    low = np.maximum(index - half, 0)
    high = np.minimum(index + half + 1, n)
    count = (high - low).reshape((n,) + (1,) * (mu.ndim - 1)).astype(float)
    mean = (s1[high] - s1[low]) / count
    return np.maximum((s2[high] - s2[low]) / count - mean * mean, 0.0)


def max_clusters(n_points: int) -> int:
    """K_max = floor(sqrt(N) / 2), at least 1 (the heuristic of Mardia et al., section 2.2)."""
    return max(1, int(np.floor(np.sqrt(n_points) / 2.0)))


def ssd(points: np.ndarray) -> np.ndarray:
    """Average squared intra-cluster distance, eq. (5), for K = 1 .. K_max.

    ``SSD_f(K) = 1/(K N) * sum_c sum_i dist(v_i^c, mu_c)^2`` with K-means clusters and
    ``K_max = floor(sqrt(N) / 2)``.

    Args:
        points: shape (N, F): the N data points (all samples of a phase, all demonstrations) per feature.

    Returns:
        Shape (K_max, F); row K-1 is SSD_f(K).
    """
    points = np.asarray(points, dtype=float)
    n = points.shape[0]
    k_max = max_clusters(n)
    return kmeans_1d_wcss_by_k(points, k_max) / (np.arange(1, k_max + 1)[:, None] * n)
