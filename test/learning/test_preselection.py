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
    near_constant_features,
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


def _reach_grasp_carry(seed: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Three demonstrations of Reach (the hand's distance falls 0.4 -> 0 m), Grasp (nothing moves),
    Carry (the object rises 0 -> 0.3 m), 3 mm noise on every feature; ten static features (distances
    between objects nobody moves). Only ``reach`` and ``lift`` separate the actions; at each action
    boundary a few samples of the two actions overlap within the noise."""
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for _ in range(3):
        n = (rng.integers(90, 110), rng.integers(40, 60), rng.integers(90, 110))
        reach = np.concatenate([np.linspace(0.4, 0.0, n[0]), np.zeros(n[1] + n[2])])
        lift = np.concatenate([np.zeros(n[0] + n[1]), np.linspace(0.0, 0.3, n[2])])
        labels = np.repeat(["Reach", "Grasp", "Carry"], n)
        static = np.full((len(labels), 10), 0.5)
        xs.append(np.column_stack([reach, lift, static]) + rng.normal(0, 0.003, (len(labels), 12)))
        ys.append(labels)
    return np.concatenate(xs), np.concatenate(ys), ["reach", "lift"] + [f"static{i}" for i in range(10)]


@pytest.mark.parametrize("seed", range(6))
def test_decision_tree_keeps_the_separating_features_not_the_noise(seed):
    X, y, names = _reach_grasp_carry(seed)
    dt = DecisionTreePreselector().fit(X, y, names)
    assert dt.selected_ == ["reach", "lift"]
    # the unpruned tree (the old behaviour) splits on the noise of the static features at the boundaries
    unpruned = DecisionTreePreselector(ccp_alpha=0.0).fit(X, y, names)
    assert len(unpruned.selected_) >= 8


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
    x1, x2, x3 = rng.normal(size=t).cumsum(), rng.normal(size=t).cumsum(), rng.normal(size=t).cumsum()
    # group 1: monotone transforms of x1 (tau = +-1); group 2: of x2; x3 alone (all three move: random walks)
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


def test_near_constant_features_change_by_less_than_twelve_times_their_noise_in_every_demonstration():
    rng = np.random.default_rng(5)
    t = 150
    noise = rng.normal(0, 0.003, (2, t, 6))
    noise[..., 4:] = 0.0  # the last two columns without noise
    still = np.full((2, t), 0.8)
    moved_once = np.stack([np.full(t, 0.3), np.linspace(0.3, 0.36, t)])  # 6 cm (20 sigma) in the second demo
    nudged = np.stack([np.full(t, 0.2), np.r_[np.full(t // 2, 0.2), np.full(t - t // 2, 0.203)]])  # 3 mm step
    moving = np.stack([np.linspace(0.5, 0.0, t)] * 2)
    exact = np.full((2, t), 0.4)
    clean_ramp = np.stack([np.linspace(0.1, 0.101, t)] * 2)  # 1 mm, but no noise at all
    x = np.stack([still, moved_once, nudged, moving, exact, clean_ramp], axis=-1) + noise
    assert near_constant_features(x).tolist() == [True, False, True, False, True, False]
    # relative to the noise: ten times the noise and ten times the motion give the same answer
    assert near_constant_features(10 * x).tolist() == [True, False, True, False, True, False]
    assert near_constant_features(x, ratio=None).tolist() == [False] * 6
    assert near_constant_features(x[1]).tolist() == near_constant_features(x).tolist()  # one (T, F) demonstration


def test_correlation_never_picks_a_near_constant_feature_as_a_representative():
    rng = np.random.default_rng(6)
    t = 200
    x1, x2 = rng.normal(0, 0.01, t).cumsum(), rng.normal(0, 0.01, t).cumsum()
    columns = {"a1": x1, "a2": 2 * x1 + 1, "b1": x2, "b2": np.exp(x2),
               "d_mug_lamp": 0.6 + rng.normal(0, 0.002, t), "d_box_book": np.full(t, 0.4)}
    names = list(columns)
    series = np.stack([columns[n] for n in names], axis=1)
    pre = CorrelationPreselector().fit(series[None], names)
    assert pre.constant_ == ["d_mug_lamp", "d_box_book"]
    assert pre.selected_ == ["a1", "b1"]
    assert pre.labels_[4:].tolist() == [-1, -1]
    # without setting them aside each is a singleton cluster and its own representative
    old = CorrelationPreselector(constant_ratio=None).fit(series[None], names)
    assert {"d_mug_lamp", "d_box_book"} <= set(old.selected_)


def test_correlation_with_only_near_constant_features_says_so():
    with pytest.raises(LearningError, match="all 2 features are near-constant"):
        CorrelationPreselector().fit(np.full((1, 50, 2), 0.3), ["d_mug_lamp", "d_box_book"])
