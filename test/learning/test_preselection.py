"""Pre-selection: decision-tree rule extraction and Kendall-tau correlation clustering."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import kendalltau
from sklearn.metrics import silhouette_score

from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.preselection import (
    CorrelationPreselector,
    DecisionTreePreselector,
    kendall_tau_matrix,
    silhouette_scores,
)


def test_decision_tree_uses_exactly_the_separating_features():
    rng = np.random.default_rng(0)
    labels = np.array(["A"] * 30 + ["B"] * 30 + ["C"] * 30, dtype=object)
    X = np.zeros((90, 4))
    X[:, 0] = 1.0  # constant: never split on
    X[:, 1] = np.where(labels == "A", 0.0, 1.0) + rng.normal(0, 0.01, 90)  # A vs the rest
    X[:, 2] = np.where(labels == "C", 1.0, 0.0) + rng.normal(0, 0.01, 90)  # B vs C
    X[:, 3] = 5.0
    dt = DecisionTreePreselector().fit(X, labels, ["const", "a_vs_rest", "b_vs_c", "const2"])
    assert dt.selected_ == ["a_vs_rest", "b_vs_c"]
    assert sum(dt.importances_.values()) == pytest.approx(1.0)


def test_decision_tree_needs_two_actions_and_matching_shapes():
    with pytest.raises(LearningError, match="at least 2 distinct actions"):
        DecisionTreePreselector().fit(np.zeros((3, 1)), ["A"] * 3, ["f"])
    with pytest.raises(LearningError, match=r"expected X of shape \(n, 2\)"):
        DecisionTreePreselector().fit(np.zeros((3, 1)), ["A", "B", "A"], ["f", "g"])


def test_kendall_tau_matrix_equals_scipy_tau_b_with_ties():
    rng = np.random.default_rng(2)
    x = np.round(rng.normal(size=(40, 4)), 1)  # rounding makes ties
    x[:, 3] = 7.0  # constant column
    tau = kendall_tau_matrix(x)
    for i in range(3):
        for j in range(3):
            assert tau[i, j] == pytest.approx(kendalltau(x[:, i], x[:, j]).statistic, abs=1e-6)
    assert tau[3].tolist() == [0.0, 0.0, 0.0, 0.0]


def test_silhouette_scores_equal_sklearn():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(12, 2))
    distance = np.linalg.norm(points[:, None] - points[None], axis=-1)
    labelings = np.array([[0] * 6 + [1] * 6, [0, 1, 2] * 4, [0] * 11 + [1]])
    ours = silhouette_scores(distance, labelings)
    expected = [silhouette_score(distance, labels, metric="precomputed") for labels in labelings]
    assert ours == pytest.approx(expected)


def test_correlation_preselection_keeps_one_representative_per_group():
    rng = np.random.default_rng(4)
    t = 200
    x1, x2, x3 = rng.normal(size=t).cumsum(), rng.normal(size=t).cumsum(), rng.normal(size=t)
    # group 1: monotone transforms of x1 (tau = +-1); group 2: of x2; x3 alone
    columns = {"a1": x1, "a2": 2 * x1 + 1, "a3": -x1 ** 3, "b1": np.exp(x2 / 10), "b2": x2, "c": x3}
    names = list(columns)
    series = np.stack([columns[n] for n in names], axis=1)
    pre = CorrelationPreselector().fit(series[None], names)
    assert pre.n_clusters_ == 3
    groups = {frozenset(np.array(names)[pre.labels_ == c]) for c in range(3)}
    assert groups == {frozenset({"a1", "a2", "a3"}), frozenset({"b1", "b2"}), frozenset({"c"})}
    # ties inside a group (all distances 0) go to the first member
    assert pre.selected_ == ["a1", "b1", "c"]
    assert pre.silhouette_[3] == max(pre.silhouette_.values())
