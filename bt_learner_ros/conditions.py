"""Condition selection (paper, section 2.2): which features are an action's pre- and post-conditions.

Three variance-based selectors and the baseline, all with the estimator shape (configuration in
``__init__``, ``fit(aligned, features)`` returns ``self``, results in ``pre_`` / ``post_``):

- :class:`VADSelector` -- variance across demonstrations, eqs. (2)-(4);
- :class:`SSDSelector` -- average squared intra-cluster distance after 1-D K-means, eq. (5);
- :class:`VCASelector` -- variance component analysis, eqs. (6)-(8);
- :class:`BaselineSelector` -- a pre-defined feature list as every action's pre- and post-conditions
  (the ILBERT baseline of Scherf et al. 2023 the paper compares with).

They work on the per-action stretched axis of :func:`bt_learner_ros.preprocessing.align_actions`:
the instances of action ``a`` have shape (n_instances, L_a, F), the pre-condition phase is its first
``N_p`` stretched samples, the post-condition phase its last ``N_p``.

Default thresholds are for features in metres (distances and coordinate differences). The paper's
thresholds (VAD 0.025 / 0.2, SSD 2.0 / 15, VCA -0.005 / -0.075) belong to its own feature scales. Ours:
``M_VAD = 1e-3 m^2`` (a feature whose spread across demonstrations stays below ~3 cm standard
deviation in the phase), ``M_SSD = 1e-4 m^2`` (SSD(1) is the variance, but more clusters lower it:
for a feature spread evenly over its range SSD(2) is an eighth of the variance, so 1e-4 matches the
VAD default at the K_max = 2 of six demonstrations), ``M_VCA = -1e-3 m^2`` (VAD may exceed the
within-demonstration variance by at most 1e-3).

:func:`condition_ranges` turns the selected features into the paper's ranges (eq. 1):
``[min, max]`` of the feature over the phase across all instances, widened by a margin.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterator, Sequence

import numpy as np

from bt_learner_ros.errors import LearningError
from bt_learner_ros.preprocessing import AlignedDemonstrations, postcondition_phase, precondition_phase

DEFAULT_N_P = 5
"""Phase length N_p, stretched samples (at 30 Hz about 0.17 s at each end of an action)."""
DEFAULT_WINDOW = 10
"""VCA rolling window omega, stretched samples: VWD(t) uses samples t-5 .. t+5."""
DEFAULT_MARGIN = 0.005
"""Margin added on both sides of every learned range, metres (tolerates sensor noise at run time)."""

DEFAULT_THRESHOLDS: dict[str, float] = {"vad": 1e-3, "ssd": 1e-4, "vca": -1e-3}
"""The selectors' default thresholds M (m^2), see the module doc."""

MIN_DEMONSTRATIONS = 2
"""VAD, SSD and VCA compare demonstrations: each action needs at least this many instances."""


@dataclass
class ActionConditions:
    """The learned conditions of one action (eq. 1): ``feature -> (min, max)``, metres."""

    action: str
    pre: dict[str, tuple[float, float]] = field(default_factory=dict)
    post: dict[str, tuple[float, float]] = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------
# The formulas, on plain arrays.
# ---------------------------------------------------------------------------------------------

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


# ---------------------------------------------------------------------------------------------
# Selectors.
# ---------------------------------------------------------------------------------------------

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
        scores: criterion values of every (action, phase, feature), any shape, squared metres; values
            <= 0 (always selected) and NaN are ignored.

    Returns:
        The threshold (same unit as ``scores``), or None.
    """
    values = np.asarray(scores, dtype=float).ravel()
    values = np.sort(values[np.isfinite(values) & (values > 0)])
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
    """The selector called ``name`` (``vad``, ``ssd``, ``vca`` or ``baseline``)."""
    if name == "vad":
        return VADSelector(threshold, n_p)
    if name == "ssd":
        return SSDSelector(threshold, n_p, n_sources)
    if name == "vca":
        return VCASelector(threshold, n_p, window)
    if name == "baseline":
        return BaselineSelector(baseline_features)
    raise LearningError(f"unknown selector {name!r}; expected vad, ssd, vca or baseline")


# ---------------------------------------------------------------------------------------------
# Ranges.
# ---------------------------------------------------------------------------------------------

TOLERANCE_COVERAGE = 0.9
"""Share of a person's (or robot's) outcomes a tolerance interval is to cover (see :func:`tolerance_factor`)."""
TOLERANCE_CONFIDENCE = 0.9
"""Confidence with which it covers them."""


def tolerance_factor(n: int, coverage: float = TOLERANCE_COVERAGE, confidence: float = TOLERANCE_CONFIDENCE) -> float:
    """k of the two-sided normal tolerance interval ``mean +- k s`` from ``n`` samples (Howe 1969):
    ``k = sqrt((n - 1) (1 + 1/n) z^2 / chi2_{1-confidence}(n - 1))``, z the ``(1 + coverage) / 2``
    normal quantile. 5.85 for 3 samples, 3.13 for 6, 2.1 for 20 (90 % / 90 %); 0 below 2 samples."""
    from scipy.stats import chi2, norm

    if n < 2:
        return 0.0
    z = norm.ppf(0.5 * (1.0 + coverage))
    return float(np.sqrt((n - 1) * (1.0 + 1.0 / n) * z * z / chi2.ppf(1.0 - confidence, n - 1)))


def condition_ranges(aligned: AlignedDemonstrations, pre: dict[str, list[str]], post: dict[str, list[str]],
                     n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN,
                     relative_margin: float = 0.0, tolerance_interval: bool = False) -> dict[str, ActionConditions]:
    """The ranges of eq. (1): ``[min - m, max + m]`` of each selected feature over its phase.

    ``m = max(margin, relative_margin * s)``: with ``relative_margin = 0`` (the paper's ranges) a fixed
    margin for sensor noise; above, a tolerance that grows with the scale ``s`` of the relation -- the
    mean distance between the feature's two objects over the phase (``d_<a>_<b>``; ``|value|`` for a
    feature without one). Not in the paper: a person's and a robot's motions differ by more than a
    person's own repetitions do, and by more the farther apart the two objects are (the hand 8 cm over the
    trash is placed to a centimetre, a carried object 30 cm over a container to several), so ranges as
    tight as one person's spread stop a robot whose skill ends a little elsewhere.

    Args:
        aligned: the demonstrations on the per-action stretched axis.
        pre, post: action -> selected feature names.
        n_p: phase length N_p, stretched samples.
        margin: metres added on both sides (>= 0).
        relative_margin: the tolerance's share of the relation's distance (>= 0).
        tolerance_interval: also widen each range to the tolerance interval ``mean +- k s`` of the
            instances' phase means (:func:`tolerance_factor` of the number of instances): the range a
            few demonstrations support for the outcomes of the action *in general* (the paper's min/max
            of three demonstrations covers those three). Not in the paper.

    Returns:
        action -> its conditions, in demonstrated order.
    """
    from bt_learner_ros.relevance import feature_objects

    if margin < 0:
        raise LearningError(f"range margin must be >= 0 metres, got {margin}")
    if relative_margin < 0:
        raise LearningError(f"relative range margin must be >= 0, got {relative_margin}")
    result: dict[str, ActionConditions] = {}
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    for action in aligned.actions:
        block = aligned.aligned[action]
        conditions = ActionConditions(action)
        for names, phase, target in ((pre.get(action, []), precondition_phase(block.length, n_p), conditions.pre),
                                     (post.get(action, []), postcondition_phase(block.length, n_p), conditions.post)):
            if not names:
                continue
            columns = [index[n] for n in names]
            window = block.values[:, phase][:, :, columns]
            tolerance = np.full(len(names), float(margin))
            if relative_margin > 0:
                scale = np.abs(window).mean(axis=(0, 1))
                for k, name in enumerate(names):
                    objects = feature_objects(name)
                    distance = f"d_{objects[0]}_{objects[1]}" if objects else ""
                    if distance in index:
                        scale[k] = float(block.values[:, phase, index[distance]].mean())
                tolerance = np.maximum(tolerance, relative_margin * scale)
            lows = window.min(axis=(0, 1)) - tolerance
            highs = window.max(axis=(0, 1)) + tolerance
            if tolerance_interval and window.shape[0] > 1:
                means = window.mean(axis=1)  # (n_instances, m)
                centre = means.mean(axis=0)
                spread = tolerance_factor(window.shape[0]) * means.std(axis=0, ddof=1)
                lows = np.minimum(lows, centre - spread - margin)
                highs = np.maximum(highs, centre + spread + margin)
            for name, low, high in zip(names, lows, highs):
                target[name] = (float(low), float(high))
        result[action] = conditions
    return result
