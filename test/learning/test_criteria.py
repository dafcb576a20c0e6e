"""learning/criteria.py: every formula (eqs. 2-8) against a hand-computed case."""

from __future__ import annotations

import numpy as np
import pytest

from bt_learner_ros.learning import kmeans
from bt_learner_ros.learning.criteria import max_clusters, ssd, vad, vwd


def test_vad_is_the_population_variance_across_demonstrations():
    # two demonstrations, one time step, two features: values (1, 3) and (10, 14)
    values = np.array([[[1.0, 10.0]], [[3.0, 14.0]]])
    # mean 2: ((1-2)^2 + (3-2)^2) / 2 = 1;  mean 12: (4 + 4) / 2 = 4
    assert vad(values).tolist() == [[1.0, 4.0]]


def test_vwd_is_the_rolling_variance_of_the_mean_series():
    mu = np.array([[0.0], [2.0], [4.0], [6.0]])
    # window 2 -> one sample each side, clipped at the ends:
    # t0 {0,2}: 1;  t1 {0,2,4}: 8/3;  t2 {2,4,6}: 8/3;  t3 {4,6}: 1
    assert vwd(mu, 2)[:, 0] == pytest.approx([1.0, 8.0 / 3.0, 8.0 / 3.0, 1.0])
    assert vwd(mu, 1)[:, 0] == pytest.approx([0.0, 0.0, 0.0, 0.0])


def test_max_clusters_is_floor_sqrt_n_over_two_at_least_one():
    assert [max_clusters(n) for n in (1, 4, 15, 16, 30, 36, 300)] == [1, 1, 1, 2, 2, 3, 8]


def test_ssd_hand_computed():
    # N = 4 -> K_max = 1: SSD(1) = variance = 0.25
    assert ssd(np.array([[0.0], [0.0], [1.0], [1.0]]))[:, 0] == pytest.approx([0.25])
    # N = 16: 8 x 0, 4 x 1, 4 x 3 -> K_max = 2.
    points = np.array([0.0] * 8 + [1.0] * 4 + [3.0] * 4)[:, None]
    # K = 1: mean 1, variance (8*1 + 0 + 4*4) / 16 = 1.5
    # K = 2: the best split is {0 x 8, 1 x 4} (mean 1/3) | {3 x 4}: W = 8/9 + 4*4/9 = 24/9,
    #        SSD(2) = W / (2 * 16) = 1/12  (the split {0 x 8} | {1, 3} has W = 8, i.e. worse)
    assert ssd(points)[:, 0] == pytest.approx([1.5, 1.0 / 12.0])


def test_ssd_lloyd_path_for_large_n_agrees_with_the_hand_computed_case(monkeypatch):
    monkeypatch.setattr(kmeans, "EXACT_KMEANS_MAX_N", 0)  # force Lloyd's algorithm
    points = np.array([0.0] * 8 + [1.0] * 4 + [3.0] * 4)[:, None]
    assert ssd(points)[:, 0] == pytest.approx([1.5, 1.0 / 12.0])
