"""learning/kmeans.py: 1-D K-means against the exhaustive optimum; the early stop of Lloyd's starts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bt_learner_ros.learning import kmeans
from bt_learner_ros.learning.kmeans import kmeans_1d_wcss


def test_kmeans_1d_matches_the_exhaustive_optimum():
    rng = np.random.default_rng(1)
    points = np.concatenate([rng.normal(0, 0.01, (12, 3)), rng.normal(0.3, 0.02, (8, 3)),
                             rng.normal(0.8, 0.01, (5, 3))])
    for k in (1, 2, 3):
        ours = kmeans_1d_wcss(points, k)
        for column in range(points.shape[1]):
            x = np.sort(points[:, column])
            best = min(
                sum(((part := x[a:b]) - part.mean()) @ (part - part.mean())
                    for a, b in zip((0, *cuts), (*cuts, len(x))))
                for cuts in itertools.combinations(range(1, len(x)), k - 1)
            )
            assert ours[column] == pytest.approx(best, rel=1e-9, abs=1e-15)


def test_kmeans_stop_below_gives_valid_bounds_and_changes_nothing_when_not_reached(monkeypatch):
    # 300 points (the Lloyd path) per column, columns from tight single clusters to wide multi-modal ones
    rng = np.random.default_rng(3)
    columns = [rng.normal(0, s, 300) + rng.choice([0.0, m], 300) for s in (1e-3, 5e-3, 2e-2) for m in (0, 0.1, 0.3)]
    points = np.stack(columns, axis=1)
    full = kmeans_1d_wcss(points, 8)
    assert np.array_equal(kmeans_1d_wcss(points, 8, stop_below=0.0), full)  # nothing stops: the same starts
    with monkeypatch.context() as patch:  # the exact optimum, by dynamic programming
        patch.setattr(kmeans, "EXACT_KMEANS_MAX_N", 1000)
        exact = kmeans.kmeans_1d_wcss_by_k(points, 8)[7]
    for limit in np.quantile(full, [0.25, 0.5, 0.75]):
        early = kmeans_1d_wcss(points, 8, stop_below=limit)
        assert np.all(early >= exact - 1e-12)  # every value is the WCSS of a real partition
        assert np.count_nonzero(early < limit) >= np.count_nonzero(full < limit) - 1
