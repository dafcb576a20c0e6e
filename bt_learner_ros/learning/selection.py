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
from bt_learner_ros.learning.criteria import max_clusters, ssd, vad, vwd
from bt_learner_ros.learning.kmeans import kmeans_1d_wcss
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase, precondition_phase


class _PhaseSelector:
    """Common part: per action, evaluate a criterion on the pre- and the post-condition phase."""

    name = ""

    def __init__(self, threshold: float | None = None, n_p: int = DEFAULT_N_P) -> None:
        self.threshold = threshold
        self.n_p = n_p

    def _threshold(self) -> float:
        """M: the configured threshold, or the registry's default for this selector (m^2)."""
        return DEFAULT_THRESHOLDS[self.name] if self.threshold is None else float(self.threshold)

    def _select(self, values: np.ndarray, phase: slice, threshold: float) -> np.ndarray:
        """Boolean mask (F,) of the selected features; ``values`` is (n_instances, L, F)."""
        raise NotImplementedError

    def fit(self, aligned: AlignedDemonstrations, features: Sequence[str] | None = None) -> "_PhaseSelector":
        """Select pre- and post-condition features of every action.

        Args:
            aligned: the demonstrations on the per-action stretched axis.
            features: the candidate features (after pre-selection); default all.

        Returns:
            self, with ``pre_`` and ``post_``: action -> selected feature names (column order).

        Raises:
            LearningError: an action has fewer than 2 instances, or a bad parameter.
        """
        names, phases = self._phases(aligned, features)
        threshold = self._threshold()
        for action, target, values, phase in phases:
            mask = self._select(values, phase, threshold)
            target[action] = [n for n, keep in zip(names, mask) if keep]
        return self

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
    post-condition iff the same holds in ``p_post(a)`` (eq. 4).

    Args:
        threshold: M_VAD, m^2; ``None`` = 1e-3.
        n_p: phase length N_p, stretched samples.
    """

    name = "vad"

    def _select(self, values: np.ndarray, phase: slice, threshold: float) -> np.ndarray:
        return np.all(vad(values[:, phase]) < threshold, axis=0)


class SSDSelector(_PhaseSelector):
    """Average squared intra-cluster distance (eq. 5).

    The N data points of a phase are the feature's values at every stretched sample of the phase in
    every demonstration (N = N_d * N_p); ``f`` is selected iff ``SSD_f(K) < M_SSD`` for some
    ``K in 1 .. floor(sqrt(N)/2)``.

    Args:
        threshold: M_SSD, m^2; ``None`` = 1e-4.
        n_p: phase length N_p, stretched samples.
    """

    name = "ssd"

    def _select(self, values: np.ndarray, phase: slice, threshold: float) -> np.ndarray:
        points = values[:, phase].reshape(-1, values.shape[2])
        return np.any(ssd(points) < threshold, axis=0)

    def fit(self, aligned: AlignedDemonstrations, features: Sequence[str] | None = None) -> "SSDSelector":
        """As :meth:`_PhaseSelector.fit`; the K-means of all phases with the same N run as one batch."""
        names, phases = self._phases(aligned, features)
        threshold = self._threshold()
        batches: dict[int, list[tuple[str, dict[str, list[str]], np.ndarray]]] = {}
        for action, target, values, phase in phases:
            points = values[:, phase].reshape(-1, len(names))
            batches.setdefault(points.shape[0], []).append((action, target, points))
        for n_points, entries in batches.items():
            # The optimal WCSS never grows with K, so SSD(K) = WCSS(K) / (K N) strictly falls with K: "some K
            # in 1..K_max has SSD(K) < M" is "SSD(K_max) < M", and only K_max needs clustering.
            k_max = max_clusters(n_points)
            points = np.concatenate([e[2] for e in entries], axis=1)
            # WCSS(K_max) <= WCSS(1) = N var: a column already below the threshold at K = 1 needs no
            # clustering; the others stop at the first start that brings them below it
            limit = threshold * k_max * n_points
            selected = n_points * points.var(axis=0) < limit
            rest = np.flatnonzero(~selected)
            if rest.size:
                selected[rest] = kmeans_1d_wcss(points[:, rest], k_max, stop_below=limit) < limit
            for index, (action, target, _) in enumerate(entries):
                mask = selected[index * len(names):(index + 1) * len(names)]
                target[action] = [n for n, keep in zip(names, mask) if keep]
        self.pre_ = {a: self.pre_[a] for a in aligned.actions}
        self.post_ = {a: self.post_[a] for a in aligned.actions}
        return self


class VCASelector(_PhaseSelector):
    """Variance component analysis (eqs. 6-8).

    ``f`` is selected iff ``M_VCA < VWD_f(t) - VAD_f(t)`` for all t of the phase, VWD by :func:`vwd`
    over the whole stretched action (window clipped at the action's ends).

    Args:
        threshold: M_VCA, m^2 (negative); ``None`` = -1e-3.
        n_p: phase length N_p, stretched samples.
        window: omega, stretched samples.
    """

    name = "vca"

    def __init__(self, threshold: float | None = None, n_p: int = DEFAULT_N_P, window: int = DEFAULT_WINDOW) -> None:
        super().__init__(threshold, n_p)
        self.window = window

    def _select(self, values: np.ndarray, phase: slice, threshold: float) -> np.ndarray:
        within = vwd(values.mean(axis=0), self.window)[phase]
        across = vad(values[:, phase])
        return np.all(threshold < within - across, axis=0)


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
                  baseline_features: Sequence[str] | None = None) -> _PhaseSelector | BaselineSelector:
    """The selector called ``name``, one of :data:`~bt_learner_ros.learning.config.SELECTORS`.

    Raises:
        LearningError: ``name`` is not a selector of the registry.
    """
    if name == "vad":
        return VADSelector(threshold, n_p)
    if name == "ssd":
        return SSDSelector(threshold, n_p)
    if name == "vca":
        return VCASelector(threshold, n_p, window)
    if name == "baseline":
        return BaselineSelector(baseline_features)
    raise LearningError(f"unknown selector {name!r}; expected one of {', '.join(SELECTORS)}")
