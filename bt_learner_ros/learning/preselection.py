"""Feature pre-selection (paper, section 2.1): reduce the feature set before condition selection.

Two estimators (configuration in ``__init__``, ``fit`` returns ``self``, results in trailing-underscore
attributes), each producing ``selected_`` -- the pre-selected feature names (F-hat), in column order:

- :class:`DecisionTreePreselector` -- a scikit-learn decision tree maps feature vectors of all
  labelled samples of all demonstrations to action labels; F-hat is the set of features its splits
  use (a traversal of the fitted tree), pruned by cost-complexity (:data:`DEFAULT_CCP_ALPHA`) so it
  keeps the splits that separate actions and not those that fit the noise at action boundaries.
- :class:`CorrelationPreselector` -- Kendall's tau between the stretched feature series, hierarchical
  clustering of the features on the distance ``1 - |tau|``, the number of clusters with the highest
  silhouette score, and per cluster the representative with the lowest mean distance to the other
  members. Near-constant features (:func:`near_constant_features`) are set aside first.
"""

from __future__ import annotations

import warnings
from typing import Sequence

import numpy as np

from bt_learner_ros.errors import LearningError

DEFAULT_MAX_POINTS = 200
"""Kendall's tau is computed on at most this many evenly spaced time steps of the series."""
DEFAULT_MAX_SAMPLES = 6000
"""The decision tree is fitted on at most this many evenly spaced labelled samples."""
DEFAULT_CCP_ALPHA = 0.005
"""Cost-complexity pruning of the decision tree (sklearn's ``ccp_alpha``, weighted Gini impurity).

The rule: pruning keeps a subtree only if it lowers the tree's weighted Gini impurity by at least
``ccp_alpha`` per leaf it adds. Moving m of N samples out of a node where they are a small minority
lowers it by about 2 m / N, so 0.005 asks every added leaf to put at least 0.25 % of the samples on the
right side. A tree grown until its leaves are pure also separates the few samples around each action
boundary, where the features of two actions overlap by the marker noise and the labelling jitter,
with splits on features that carry no information (on the simulated data the pure tree kept 33 of the
67 trash and 76 of the 97 stacking features). 0.005 is the smallest of 0.0005, 0.001, 0.002, 0.005
that removes every such split on a hand-made dataset of three demonstrations with 3 mm noise (two
features separate three actions, ten static features are noise; see the tests); the same for every
task, not tuned on the evaluation's figures."""
DEFAULT_CONSTANT_RATIO = 12.0
"""A feature whose smoothed series changes by less than this many times its noise in every
demonstration is near-constant (:func:`near_constant_features`). On the simulated tasks (1-3 mm marker
noise) the distances between objects nobody moves reach at most 9 times their noise, the least-moving
task feature (the trash's sideways offset) at least 15; 12 lies between, the same for every task."""
DEFAULT_CONSTANT_SMOOTHING = 9
"""Samples of the running median that separates the motion from the noise (0.3 s at 30 Hz: longer
than the noise's correlation, shorter than any demonstrated motion)."""


class DecisionTreePreselector:
    """Rule extraction from a decision tree (section 2.1).

    Args:
        max_depth: depth limit of the tree; ``None`` (the paper does not restrict it) grows it until
            the leaves are pure, before pruning.
        min_samples_leaf: sklearn's ``min_samples_leaf`` (a count >= 1 or a share in (0, 1)).
        ccp_alpha: sklearn's cost-complexity pruning parameter (:data:`DEFAULT_CCP_ALPHA`); 0 keeps the
            unpruned tree, which splits on noise.
        random_state: seed of the tree's feature permutation (ties between equally good splits).
        max_samples: fit on at most this many evenly spaced samples (consecutive samples of a 30 Hz
            recording are near-duplicates; this keeps the cost of many demonstrations bounded).

    Attributes:
        selected_: names of the features used by at least one split, in column order.
        importances_: feature -> sklearn's impurity-based importance, for the selected features.
        tree_: the fitted ``DecisionTreeClassifier``.
    """

    def __init__(self, max_depth: int | None = None, min_samples_leaf: int | float = 1,
                 ccp_alpha: float = DEFAULT_CCP_ALPHA, random_state: int = 0,
                 max_samples: int | None = DEFAULT_MAX_SAMPLES) -> None:
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.ccp_alpha = ccp_alpha
        self.random_state = random_state
        self.max_samples = max_samples

    def fit(self, X: np.ndarray, y: Sequence[str], feature_names: Sequence[str]) -> "DecisionTreePreselector":
        """Fit the tree and traverse it for the features of its splits.

        Args:
            X: feature values of the labelled samples, shape (n_samples, F), no NaN.
            y: the action label of each sample, shape (n_samples,).
            feature_names: the F names.

        Raises:
            LearningError: fewer than two distinct actions (nothing to distinguish), or shapes disagree.
        """
        from sklearn.tree import DecisionTreeClassifier

        X = np.asarray(X, dtype=float)
        labels = np.asarray(y, dtype=object)
        names = list(feature_names)
        if X.ndim != 2 or X.shape[1] != len(names) or X.shape[0] != labels.shape[0]:
            raise LearningError(f"decision-tree pre-selection: expected X of shape (n, {len(names)}) and n labels, "
                                f"got X {X.shape} and {labels.shape[0]} labels")
        if len(set(labels.tolist())) < 2:
            raise LearningError("decision-tree pre-selection needs at least 2 distinct actions to separate, got "
                                f"{sorted(set(labels.tolist()))}")
        if self.max_samples is not None and X.shape[0] > self.max_samples:
            rows = np.round(np.linspace(0, X.shape[0] - 1, self.max_samples)).astype(int)
            X, labels = X[rows], labels[rows]
        self.tree_ = DecisionTreeClassifier(max_depth=self.max_depth, min_samples_leaf=self.min_samples_leaf,
                                            ccp_alpha=self.ccp_alpha,
                                            random_state=self.random_state).fit(X, labels.astype(str))
        split_features = self.tree_.tree_.feature  # -2 marks a leaf
        used = sorted({int(i) for i in split_features if i >= 0})
        self.selected_ = [names[i] for i in used]
        self.importances_ = {names[i]: float(self.tree_.feature_importances_[i]) for i in used}
        return self


def kendall_tau_matrix(series: np.ndarray, max_points: int = DEFAULT_MAX_POINTS) -> np.ndarray:
    """Kendall's tau-b between every pair of columns, vectorised.

    With ``s_f`` the vector of ``sign(x_f[j] - x_f[i])`` over all sample pairs i < j,
    ``tau_b(f, g) = <s_f, s_g> / sqrt(<s_f, s_f> <s_g, s_g>)`` (concordant minus discordant pairs over
    the tie-corrected pair counts) -- one matrix product instead of F^2 calls of
    ``scipy.stats.kendalltau``. A constant column has tau 0 with every other column.

    Args:
        series: shape (T, F).
        max_points: if T is larger, tau is computed on ``max_points`` evenly spaced rows.

    Returns:
        Shape (F, F), symmetric, 1 on the diagonal (0 for a constant column).
    """
    x = np.asarray(series, dtype=float)
    if x.shape[0] > max_points:
        x = x[np.round(np.linspace(0, x.shape[0] - 1, max_points)).astype(int)]
    i, j = np.triu_indices(x.shape[0], k=1)
    signs = np.sign(x[j] - x[i]).astype(np.float32)  # (pairs, F)
    gram = (signs.T @ signs).astype(float)
    norms = np.sqrt(np.diag(gram))
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = gram / np.outer(norms, norms)
    tau[~np.isfinite(tau)] = 0.0
    np.fill_diagonal(tau, np.where(norms > 0, 1.0, 0.0))
    return np.clip(tau, -1.0, 1.0)


def silhouette_scores(distance: np.ndarray, labelings: np.ndarray) -> np.ndarray:
    """Mean silhouette coefficient of several clusterings of the same points, vectorised per clustering.

    ``s(i) = (b(i) - a(i)) / max(a(i), b(i))`` with ``a`` the mean distance to the other members of
    i's cluster and ``b`` the lowest mean distance to another cluster; ``s(i) = 0`` for a singleton
    (the convention of Rousseeuw and scikit-learn).

    Args:
        distance: shape (n, n), a distance matrix.
        labelings: shape (m, n): m clusterings, integer labels 0..k-1 each with 2 <= k <= n-1.

    Returns:
        Shape (m,).
    """
    n = distance.shape[0]
    scores = np.empty(labelings.shape[0])
    for row, labels in enumerate(labelings):
        k = int(labels.max()) + 1
        onehot = np.zeros((n, k))
        onehot[np.arange(n), labels] = 1.0
        sizes = onehot.sum(axis=0)
        sums = distance @ onehot  # (n, k): total distance of i to each cluster
        own = sizes[labels]
        a = np.where(own > 1, sums[np.arange(n), labels] / np.maximum(own - 1, 1), 0.0)
        other = np.where(onehot > 0, np.inf, sums / np.maximum(sizes, 1))
        b = other.min(axis=1)
        denominator = np.maximum(a, b)
        s = np.where((own > 1) & (denominator > 0), (b - a) / np.where(denominator > 0, denominator, 1.0), 0.0)
        scores[row] = s.mean()
    return scores


def near_constant_features(stretched: np.ndarray, ratio: float | None = DEFAULT_CONSTANT_RATIO,
                           smoothing: int = DEFAULT_CONSTANT_SMOOTHING) -> np.ndarray:
    """Which features do not change within any demonstration beyond their noise.

    The rule, per demonstration and feature: the running median of ``smoothing`` samples along time is
    the motion, the rest is noise with the robust standard deviation ``sigma = 1.4826 * median(|x -
    median_filter(x)|)``; the feature *changes* when the range (max - min) of the running median
    exceeds ``ratio * sigma``. A feature is near-constant when it changes in no demonstration -- e.g.
    the distance between two objects nobody moves. Such a feature carries no information about the
    task's progress, and its Kendall tau with every other feature is noise around 0. The rule is
    relative to the noise, so it holds for any marker noise and needs no length in metres.

    Args:
        stretched: shape (N_d, T, F) (or (T, F) for one demonstration), metres (stretched series are
            interpolated; NaN left over is ignored).
        ratio: the range of the motion, in units of the noise, a changing feature exceeds; ``None``
            marks no feature near-constant.
        smoothing: samples of the running median (>= 3).

    Returns:
        Shape (F,), bool. A feature without noise and without change (exactly constant) is
        near-constant; one never observed too.
    """
    from scipy.ndimage import median_filter

    x = np.asarray(stretched, dtype=float)
    if x.ndim == 2:
        x = x[None]
    if ratio is None:
        return np.zeros(x.shape[-1], dtype=bool)
    smooth = median_filter(x, size=(1, max(3, int(smoothing)), 1), mode="nearest")
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns
        sigma = 1.4826 * np.nanmedian(np.abs(x - smooth), axis=1)  # (N_d, F)
        motion = np.nanmax(smooth, axis=1) - np.nanmin(smooth, axis=1)  # (N_d, F)
    changes = motion > ratio * sigma  # False for NaN
    return ~changes.any(axis=0)


class CorrelationPreselector:
    """Correlation-based pre-selection (section 2.1).

    Args:
        linkage: the hierarchical clustering's linkage (scipy), ``average`` by default (the distance
            matrix is not Euclidean, so Ward does not apply).
        max_points: Kendall's tau on at most this many evenly spaced time steps.
        constant_ratio, constant_smoothing: the near-constant rule (:func:`near_constant_features`);
            those features are set aside before clustering: they are in no cluster and never a
            representative (each would otherwise be a singleton cluster of its own -- tau 0 with
            everything -- and take a representative's place). ``constant_ratio=None`` keeps them all.

    Attributes:
        selected_: the cluster representatives (F-hat), in column order.
        constant_: the near-constant features set aside, in column order.
        tau_: Kendall's tau matrix, shape (F, F) (all features).
        labels_: the cluster of each feature, shape (F,); -1 for a near-constant one.
        n_clusters_: the chosen number of clusters (highest silhouette score).
        silhouette_: number of clusters -> silhouette score, for every number tried.
    """

    def __init__(self, linkage: str = "average", max_points: int = DEFAULT_MAX_POINTS,
                 constant_ratio: float | None = DEFAULT_CONSTANT_RATIO,
                 constant_smoothing: int = DEFAULT_CONSTANT_SMOOTHING) -> None:
        self.linkage = linkage
        self.max_points = max_points
        self.constant_ratio = constant_ratio
        self.constant_smoothing = constant_smoothing

    def fit(self, stretched: np.ndarray, feature_names: Sequence[str]) -> "CorrelationPreselector":
        """Cluster the features and pick one representative per cluster.

        Args:
            stretched: the demonstrations stretched to the longest, shape (N_d, T_max, F) (or (T, F));
                the demonstrations are concatenated in time to one series per feature.
            feature_names: the F names.

        Raises:
            LearningError: shapes disagree, or every feature is near-constant.
        """
        from scipy.cluster.hierarchy import cut_tree, linkage
        from scipy.spatial.distance import squareform

        x = np.asarray(stretched, dtype=float)
        names = list(feature_names)
        if x.shape[-1] != len(names):
            raise LearningError(f"correlation pre-selection: expected {len(names)} feature columns, got {x.shape[-1]}")
        constant = near_constant_features(x, self.constant_ratio, self.constant_smoothing)
        self.constant_ = [name for name, c in zip(names, constant) if c]
        if constant.all():
            raise LearningError(f"correlation pre-selection: all {len(names)} features are near-constant (change by "
                                f"less than {self.constant_ratio} times their noise in every demonstration)")
        x = x.reshape(-1, x.shape[-1])
        self.tau_ = kendall_tau_matrix(x, self.max_points)
        kept = np.flatnonzero(~constant)  # indices of the clustered features
        n = len(kept)
        distance = 1.0 - np.abs(self.tau_[np.ix_(kept, kept)])
        np.fill_diagonal(distance, 0.0)
        distance = 0.5 * (distance + distance.T)
        self.labels_ = np.full(len(names), -1)
        if n < 3:
            # Silhouette needs 2 <= k <= n-1: with one or two features keep them all.
            self.labels_[kept] = np.arange(n)
            self.n_clusters_ = n
            self.silhouette_ = {}
            self.selected_ = [names[i] for i in kept]
            return self
        tree = linkage(squareform(distance, checks=False), method=self.linkage)
        candidates = np.arange(2, n)
        labelings = cut_tree(tree, n_clusters=candidates).T  # (m, n)
        scores = silhouette_scores(distance, labelings)
        self.silhouette_ = {int(k): float(s) for k, s in zip(candidates, scores)}
        best = int(np.argmax(scores))  # first maximum: the fewest clusters among ties
        self.n_clusters_ = int(candidates[best])
        labels = labelings[best]
        self.labels_[kept] = labels
        chosen = []
        for cluster in range(self.n_clusters_):
            members = np.flatnonzero(labels == cluster)  # positions in ``kept``
            if len(members) == 1:
                chosen.append(int(kept[members[0]]))
                continue
            within = distance[np.ix_(members, members)].sum(axis=1) / (len(members) - 1)
            chosen.append(int(kept[members[int(np.argmin(within))]]))
        self.selected_ = [names[i] for i in sorted(chosen)]
        return self
