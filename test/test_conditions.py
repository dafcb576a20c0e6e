"""Condition selection: every formula against a hand-computed case; selectors on a constructed dataset."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning import kmeans
from bt_learner_ros.learning.criteria import max_clusters, ssd, vad, vwd
from bt_learner_ros.learning.kmeans import kmeans_1d_wcss
from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.learning.ranges import condition_ranges
from bt_learner_ros.learning.selection import BaselineSelector, SSDSelector, VADSelector, VCASelector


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


def _constructed(n_demos: int = 4, seed: int = 0) -> list[Demonstration]:
    """Two actions A, B of 20 samples each; every feature is uniform noise in [0, 1] except:

    - ``pre_a``: 0.5 in every demonstration during the first 5 samples of A (pre-condition of A);
    - ``post_a``: 0.2 in the last 5 samples of A (post-condition of A);
    - ``modes_b``: in the first 5 samples of B, 0.0 in half of the demonstrations and 0.5 in the
      other half (high variance, but two tight clusters: SSD finds it, VAD does not);
    - ``ramp``: the same ramp (0.02 per sample) in every demonstration plus an offset of +-0.04
      per demonstration: VAD = 0.0016 everywhere, VWD = 0.004 inside the action.
    """
    rng = np.random.default_rng(seed)
    names = ["noise", "pre_a", "post_a", "modes_b", "ramp"]
    demos = []
    for i in range(n_demos):
        values = rng.uniform(0, 1, (40, len(names)))
        values[:5, 1] = 0.5
        values[15:20, 2] = 0.2
        values[20:25, 3] = 0.0 if i % 2 else 0.5
        values[:, 4] = 0.02 * np.arange(40) + (0.04 if i % 2 else -0.04)
        labels = np.array(["A"] * 20 + ["B"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels, names, values))
    return demos


def test_vad_selects_exactly_the_features_that_agree_in_the_phase():
    aligned = align_actions(_constructed())
    selector = VADSelector(threshold=1e-3, n_p=5).fit(aligned, ["noise", "pre_a", "post_a", "modes_b"])
    assert selector.pre_ == {"A": ["pre_a"], "B": []}
    assert selector.post_ == {"A": ["post_a"], "B": []}
    # ramp: VAD = 0.04^2 = 0.0016 -> selected at 2e-3 everywhere, not at 1e-3
    assert VADSelector(1e-3).fit(aligned, ["ramp"]).pre_ == {"A": [], "B": []}
    assert VADSelector(2e-3).fit(aligned, ["ramp"]).pre_ == {"A": ["ramp"], "B": ["ramp"]}


def test_ssd_also_selects_a_feature_shown_in_two_ways():
    aligned = align_actions(_constructed())
    selector = SSDSelector(threshold=1e-4, n_p=5).fit(aligned, ["noise", "pre_a", "post_a", "modes_b"])
    # N = 4 demonstrations x 5 samples = 20 -> K_max = 2: modes_b has SSD(2) = 0
    assert selector.pre_ == {"A": ["pre_a"], "B": ["modes_b"]}
    assert selector.post_ == {"A": ["post_a"], "B": []}


def test_vca_lets_within_demonstration_variance_offset_the_variance_across():
    aligned = align_actions(_constructed())
    # ramp: VAD = 0.0016 > 1e-3 (VAD rejects it), but VWD - VAD >= 0.00117 - 0.0016 > -1e-3 everywhere
    # in the phases (at the clipped first sample VWD = 0.0004 * (6^2 - 1) / 12 = 0.00117)
    selector = VCASelector(threshold=-1e-3, n_p=5, window=10).fit(aligned, ["noise", "pre_a", "post_a", "ramp"])
    assert selector.pre_ == {"A": ["pre_a", "ramp"], "B": ["ramp"]}
    assert selector.post_ == {"A": ["post_a", "ramp"], "B": ["ramp"]}
    # a stricter threshold (VWD - VAD must exceed +0.01) rejects everything
    assert VCASelector(threshold=0.01).fit(aligned).pre_ == {"A": [], "B": []}


def test_selectors_need_two_demonstrations():
    aligned = align_actions(_constructed(n_demos=1))
    for selector in (VADSelector(), SSDSelector(), VCASelector()):
        with pytest.raises(LearningError, match="action A needs at least 2 demonstrations, got 1"):
            selector.fit(aligned)


def test_baseline_uses_the_list_for_every_action():
    aligned = align_actions(_constructed())
    selector = BaselineSelector(["post_a", "pre_a"]).fit(aligned)
    assert selector.pre_ == {"A": ["pre_a", "post_a"], "B": ["pre_a", "post_a"]}
    assert selector.post_ == selector.pre_
    with pytest.raises(LearningError, match="baseline features nope are not features"):
        BaselineSelector(["nope"]).fit(aligned)
    with pytest.raises(LearningError, match="needs a pre-defined feature list"):
        BaselineSelector(None).fit(aligned)


def test_condition_ranges_are_min_max_over_the_phase_plus_margin():
    aligned = align_actions(_constructed())
    ranges = condition_ranges(aligned, {"A": ["pre_a", "ramp"]}, {"A": ["post_a"], "B": ["ramp"]}, n_p=5,
                              margin=0.01)
    assert ranges["A"].pre["pre_a"] == pytest.approx((0.49, 0.51))
    # ramp in A's first 5 samples: 0.00 .. 0.08 plus offsets -0.04 / +0.04
    assert ranges["A"].pre["ramp"] == pytest.approx((-0.05, 0.13))
    assert ranges["A"].post == {"post_a": pytest.approx((0.19, 0.21))}
    # ramp in B's last 5 samples (35..39): 0.70 .. 0.78, offsets +-0.04
    assert ranges["B"].post["ramp"] == pytest.approx((0.65, 0.83))
    assert ranges["B"].pre == {}
    assert list(ranges) == ["A", "B"]


def test_ssd_lloyd_path_for_large_n_agrees_with_the_hand_computed_case(monkeypatch):
    monkeypatch.setattr(kmeans, "EXACT_KMEANS_MAX_N", 0)  # force Lloyd's algorithm
    points = np.array([0.0] * 8 + [1.0] * 4 + [3.0] * 4)[:, None]
    assert ssd(points)[:, 0] == pytest.approx([1.5, 1.0 / 12.0])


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
