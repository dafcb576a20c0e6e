"""Condition selection (paper, section 2.2): which features are an action's pre- and post-conditions.

Three variance-based selectors and the baseline, all with the estimator shape (configuration in
``__init__``, ``fit(aligned, features)`` returns ``self``, results in ``pre_`` / ``post_``):

- :class:`VADSelector` -- variance across demonstrations, eqs. (2)-(4);
- :class:`SSDSelector` -- average squared intra-cluster distance after 1-D K-means, eq. (5);
- :class:`VCASelector` -- variance component analysis, eqs. (6)-(8);
- :class:`BaselineSelector` -- a pre-defined feature list as every action's pre- and post-conditions
  (the ILBERT baseline of Scherf et al. 2023 the paper compares with).

They work on the per-action stretched axis of :func:`bt_learner_ros.learning.preprocessing.align_actions`:
the instances of action ``a`` have shape (n_instances, L_a, F), the pre-condition phase is its first
``N_p`` stretched samples, the post-condition phase its last ``N_p``.

The criteria themselves are in :mod:`bt_learner_ros.learning.criteria`, the default thresholds (and
why they are what they are) in :mod:`bt_learner_ros.learning.config`, the ranges of the selected
features in :mod:`bt_learner_ros.learning.ranges`.
"""

from __future__ import annotations

from typing import Iterator, Sequence

import numpy as np

from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.config import (
    DEFAULT_N_P,
    DEFAULT_THRESHOLDS,
    DEFAULT_WINDOW,
    MIN_DEMONSTRATIONS,
    SELECTORS,
)
from bt_learner_ros.learning.criteria import max_clusters, vad, vwd
from bt_learner_ros.learning.kmeans import kmeans_1d_wcss
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase, precondition_phase

AUTO_FLOOR = 1e-12
"""m^2: criterion values below this (exact agreement, noise-free data) count as this in :func:`auto_threshold`."""
AUTO_MIN_SEPARATION = 1.0
"""Decades between the two groups' mean log criterion below which :func:`auto_threshold` finds no split."""


def auto_threshold(scores: np.ndarray) -> float | None:
    """The automatic threshold: where the pooled criterion values split into two groups (Otsu's rule on
    their logarithm), or None when they do not split.

    Not in the paper (its thresholds were tuned by grid search; automatic tuning is its future work).
    A candidate feature's criterion value in a phase (its largest VAD, its SSD(K_max), its largest
    VAD - VWD) is either of the order of the noise and of one person's imprecision (millimetres: a
    relation the person reproduces) or of the scene's variation (centimetres to decimetres: a relation
    that depends on where things stood). On a log scale the two groups lie decades apart; Otsu's
    threshold (the cut that maximises the between-group variance of log10 values) separates them, and
    the threshold is the geometric mean of the two values next to the cut. The rule needs the two
    groups' means to lie :data:`AUTO_MIN_SEPARATION` decades apart; otherwise there is no split.

    Args:
        scores: criterion values of every (action, phase, feature), any shape, squared metres; NaN is
            ignored, values <= 0 (a feature that agrees exactly; always selected) count as 1e-12.

    Returns:
        The threshold (same unit as ``scores``), or None.
    """
    values = np.asarray(scores, dtype=float).ravel()
    values = np.sort(np.maximum(values[np.isfinite(values)], AUTO_FLOOR))
    if values.size < 2:
        return None
    x = np.log10(values)
    n = x.size
    k = np.arange(1, n)  # the low group is x[:k]
    prefix = np.cumsum(x)[:-1]
    low_mean = prefix / k
    high_mean = (x.sum() - prefix) / (n - k)
    between = k * (n - k) * (low_mean - high_mean) ** 2
    best = int(np.argmax(between))
    if high_mean[best] - low_mean[best] < AUTO_MIN_SEPARATION:
        return None
    return float(10.0 ** (0.5 * (x[best] + x[best + 1])))


class _PhaseSelector:
    """Common part: per action, evaluate a criterion on the pre- and the post-condition phase.

    A feature is selected in a phase when its score (:meth:`_score`) is below the cut
    (:meth:`_cut` of the threshold). ``threshold=None`` chooses the threshold from the data
    (:func:`auto_threshold`); when the data do not split, the selector's fixed default is used.
    """

    name = ""

    def __init__(self, threshold: float | None = None, n_p: int = DEFAULT_N_P) -> None:
        self.threshold = threshold
        self.n_p = n_p

    def _score(self, values: np.ndarray, phase: slice) -> np.ndarray:
        """Per feature, shape (F,): selected iff below the cut; ``values`` is (n_instances, L, F)."""
        raise NotImplementedError

    def _cut(self, threshold: float) -> float:
        """The score below which a feature is selected, for the threshold M."""
        return threshold

    def _threshold_of_cut(self, cut: float) -> float:
        return cut

    def fit(self, aligned: AlignedDemonstrations, features: Sequence[str] | None = None) -> "_PhaseSelector":
        """Select pre- and post-condition features of every action.

        Args:
            aligned: the demonstrations on the per-action stretched axis.
            features: the candidate features (after pre-selection); default all.

        Returns:
            self, with ``pre_`` and ``post_``: action -> selected feature names (column order),
            ``threshold_``: the threshold M used, ``automatic_``: whether it was chosen from the data,
            ``scores_``: (action, "pre" | "post") -> feature -> score.

        Raises:
            LearningError: an action has fewer than 2 instances, or a bad parameter.
        """
        names, phases = self._phases(aligned, features)
        entries = [(action, target, self._score(values, phase)) for action, target, values, phase in phases]
        self._finish(names, entries)
        return self

    def _finish(self, names: list[str], entries: list[tuple[str, dict[str, list[str]], np.ndarray]]) -> None:
        """Choose the threshold (given, or automatic), then the features of every phase."""
        self.scores_ = {(action, "pre" if target is self.pre_ else "post"): dict(zip(names, score.tolist()))
                        for action, target, score in entries}
        self.automatic_ = False
        if self.threshold is not None:
            self.threshold_ = float(self.threshold)
        else:
            cut = auto_threshold(np.concatenate([e[2] for e in entries])) if entries and names else None
            self.automatic_ = cut is not None
            self.threshold_ = self._threshold_of_cut(cut) if cut is not None else DEFAULT_THRESHOLDS[self.name]
        cut = self._cut(self.threshold_)
        for action, target, score in entries:
            target[action] = [n for n, value in zip(names, score) if value < cut]

    def _phases(self, aligned: AlignedDemonstrations, features: Sequence[str] | None
                ) -> tuple[list[str], Iterator[tuple[str, dict[str, list[str]], np.ndarray, slice]]]:
        """Check the parameters, empty ``pre_`` / ``post_``, and return the candidate names with the
        phases to evaluate: ``(action, pre_ or post_, values (n_instances, L, F) of the candidates,
        phase)`` for each action's pre- and post-condition phase, in demonstrated order."""
        if self.n_p < 1:
            raise LearningError(f"phase length N_p must be >= 1 sample, got {self.n_p}")
        names = list(aligned.feature_names) if features is None else list(features)
        columns = [aligned.feature_names.index(n) for n in names]
        self.pre_: dict[str, list[str]] = {}
        self.post_: dict[str, list[str]] = {}

        def phases() -> Iterator[tuple[str, dict[str, list[str]], np.ndarray, slice]]:
            for action in aligned.actions:
                block = aligned.aligned[action]
                if len(block.instances) < MIN_DEMONSTRATIONS:
                    raise LearningError(
                        f"selector {self.name} compares demonstrations: action {action} needs at least "
                        f"{MIN_DEMONSTRATIONS} demonstrations, got {len(block.instances)}"
                    )
                values = block.values[:, :, columns]
                yield action, self.pre_, values, precondition_phase(block.length, self.n_p)
                yield action, self.post_, values, postcondition_phase(block.length, self.n_p)

        return names, phases()


class VADSelector(_PhaseSelector):
    """Variance across demonstrations (eqs. 2-4).

    ``f`` is a pre-condition of ``a`` iff ``M_VAD > VAD_f(t)`` for all t in ``p_pre(a)`` (eq. 3), a
    post-condition iff the same holds in ``p_post(a)`` (eq. 4). Score: ``max_t VAD_f(t)`` over the phase.

    Args:
        threshold: M_VAD, m^2; ``None`` = automatic (:func:`auto_threshold`), else 1e-3.
        n_p: phase length N_p, stretched samples.
    """

    name = "vad"

    def _score(self, values: np.ndarray, phase: slice) -> np.ndarray:
        return vad(values[:, phase]).max(axis=0)


class SSDSelector(_PhaseSelector):
    """Average squared intra-cluster distance (eq. 5).

    The N data points of a phase are the feature's values at every stretched sample of the phase in
    every demonstration (N = N_d * N_p); ``f`` is selected iff ``SSD_f(K) < M_SSD`` for some
    ``K in 1 .. floor(sqrt(N)/2)``. With jittered copies (``n_sources`` real demonstrations), K_max is
    computed from the real demonstrations' points, ``floor(sqrt(n_sources * N_p) / 2)``: noisy copies add
    points but no new ways of doing the action, and counting them lets K-means give every
    demonstration's cloud of copies a cluster of its own (SSD then selects every feature).

    Args:
        threshold: M_SSD, m^2; ``None`` = automatic (:func:`auto_threshold`), else 1e-4.
        n_p: phase length N_p, stretched samples.
        n_sources: how many of the demonstrations are real (the rest jittered copies); None = all.
    """

    name = "ssd"

    def __init__(self, threshold: float | None = None, n_p: int = DEFAULT_N_P, n_sources: int | None = None) -> None:
        super().__init__(threshold, n_p)
        self.n_sources = n_sources

    def _k_max(self, n_points: int, n_instances: int) -> int:
        if self.n_sources is None or self.n_sources >= n_instances:
            return max_clusters(n_points)
        return min(max_clusters(n_points), max_clusters(n_points * self.n_sources // n_instances))

    def fit(self, aligned: AlignedDemonstrations, features: Sequence[str] | None = None) -> "SSDSelector":
        """As :meth:`_PhaseSelector.fit`; the K-means of all phases with the same N run as one batch."""
        names, phases = self._phases(aligned, features)
        batches: dict[tuple[int, int], list[tuple[str, dict[str, list[str]], np.ndarray]]] = {}
        for action, target, values, phase in phases:
            points = values[:, phase].reshape(-1, len(names))
            batches.setdefault((points.shape[0], values.shape[0]), []).append((action, target, points))
        entries: list[tuple[str, dict[str, list[str]], np.ndarray]] = []
        fixed = self.threshold is not None
        for (n_points, n_instances), batch in batches.items():
            # The optimal WCSS never grows with K, so SSD(K) = WCSS(K) / (K N) strictly falls with K: "some K
            # in 1..K_max has SSD(K) < M" is "SSD(K_max) < M", and only K_max needs clustering.
            k_max = self._k_max(n_points, n_instances)
            points = np.concatenate([e[2] for e in batch], axis=1)
            scale = k_max * n_points
            if fixed:
                # WCSS(K_max) <= WCSS(1) = N var: a column already below the threshold at K = 1 needs no
                # clustering; the others stop at the first start that brings them below it
                limit = float(self.threshold) * scale
                wcss = n_points * points.var(axis=0)
                rest = np.flatnonzero(~(wcss < limit))
                if rest.size and k_max > 1:
                    wcss[rest] = kmeans_1d_wcss(points[:, rest], k_max, stop_below=limit)
            else:
                wcss = kmeans_1d_wcss(points, k_max) if k_max > 1 else n_points * points.var(axis=0)
            score = wcss / scale
            for index, (action, target, _) in enumerate(batch):
                entries.append((action, target, score[index * len(names):(index + 1) * len(names)]))
        self._finish(names, entries)
        self.pre_ = {a: self.pre_[a] for a in aligned.actions}
        self.post_ = {a: self.post_[a] for a in aligned.actions}
        return self


class VCASelector(_PhaseSelector):
    """Variance component analysis (eqs. 6-8).

    ``f`` is selected iff ``M_VCA < VWD_f(t) - VAD_f(t)`` for all t of the phase, VWD by :func:`vwd`
    over the whole stretched action (window clipped at the action's ends). Score:
    ``max_t (VAD_f(t) - VWD_f(t))``, selected iff below ``-M_VCA``.

    Args:
        threshold: M_VCA, m^2 (negative); ``None`` = automatic (:func:`auto_threshold` on the scores),
            else -1e-3.
        n_p: phase length N_p, stretched samples.
        window: omega, stretched samples.
    """

    name = "vca"

    def __init__(self, threshold: float | None = None, n_p: int = DEFAULT_N_P, window: int = DEFAULT_WINDOW) -> None:
        super().__init__(threshold, n_p)
        self.window = window

    def _score(self, values: np.ndarray, phase: slice) -> np.ndarray:
        within = vwd(values.mean(axis=0), self.window)[phase]
        across = vad(values[:, phase])
        return (across - within).max(axis=0)

    def _cut(self, threshold: float) -> float:
        return -threshold

    def _threshold_of_cut(self, cut: float) -> float:
        return -cut


class BaselineSelector:
    """The baseline: every feature of a pre-defined list is a pre- and post-condition of every action.

    Args:
        features: the pre-defined feature list (ILBERT used seven hand-picked features).
    """

    name = "baseline"

    def __init__(self, features: Sequence[str] | None = None) -> None:
        self.features = features

    def fit(self, aligned: AlignedDemonstrations, features: Sequence[str] | None = None) -> "BaselineSelector":
        """Set ``pre_`` and ``post_`` of every action to the feature list (``features`` is ignored).

        Raises:
            LearningError: no list given, or it names features the demonstrations do not have.
        """
        if not self.features:
            raise LearningError("the baseline needs a pre-defined feature list (--baseline-features a,b,c or "
                                "baseline_features in task.yaml), got none")
        unknown = [f for f in self.features if f not in aligned.feature_names]
        if unknown:
            raise LearningError(f"baseline features {', '.join(unknown)} are not features of the demonstrations "
                                f"(they have {len(aligned.feature_names)} features, e.g. "
                                f"{', '.join(aligned.feature_names[:4])})")
        chosen = [f for f in aligned.feature_names if f in set(self.features)]
        self.pre_ = {a: list(chosen) for a in aligned.actions}
        self.post_ = {a: list(chosen) for a in aligned.actions}
        return self


def make_selector(name: str, threshold: float | None = None, n_p: int = DEFAULT_N_P, window: int = DEFAULT_WINDOW,
                  baseline_features: Sequence[str] | None = None,
                  n_sources: int | None = None) -> _PhaseSelector | BaselineSelector:
    """The selector called ``name``, one of :data:`~bt_learner_ros.learning.config.SELECTORS`
    (``n_sources``: how many demonstrations are real, for SSD's K_max).

    Raises:
        LearningError: ``name`` is not a selector of the registry.
    """
    if name == "vad":
        return VADSelector(threshold, n_p)
    if name == "ssd":
        return SSDSelector(threshold, n_p, n_sources)
    if name == "vca":
        return VCASelector(threshold, n_p, window)
    if name == "baseline":
        return BaselineSelector(baseline_features)
    raise LearningError(f"unknown selector {name!r}; expected one of {', '.join(SELECTORS)}")
