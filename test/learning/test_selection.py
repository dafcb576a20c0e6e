"""learning/selection.py: the selectors on a constructed dataset whose conditions are known by construction."""

from __future__ import annotations

import numpy as np
import pytest
from constructed_demos import constructed

from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.preprocessing import align_actions, jitter
from bt_learner_ros.learning.selection import (
    BaselineSelector,
    SSDSelector,
    VADSelector,
    VCASelector,
    auto_threshold,
)


def test_vad_selects_exactly_the_features_that_agree_in_the_phase():
    aligned = align_actions(constructed())
    selector = VADSelector(threshold=1e-3, n_p=5).fit(aligned, ["noise", "pre_a", "post_a", "modes_b"])
    assert selector.pre_ == {"A": ["pre_a"], "B": []}
    assert selector.post_ == {"A": ["post_a"], "B": []}
    # ramp: VAD = 0.04^2 = 0.0016 -> selected at 2e-3 everywhere, not at 1e-3
    assert VADSelector(1e-3).fit(aligned, ["ramp"]).pre_ == {"A": [], "B": []}
    assert VADSelector(2e-3).fit(aligned, ["ramp"]).pre_ == {"A": ["ramp"], "B": ["ramp"]}


def test_ssd_also_selects_a_feature_shown_in_two_ways():
    aligned = align_actions(constructed())
    selector = SSDSelector(threshold=1e-4, n_p=5).fit(aligned, ["noise", "pre_a", "post_a", "modes_b"])
    # N = 4 demonstrations x 5 samples = 20 -> K_max = 2: modes_b has SSD(2) = 0
    assert selector.pre_ == {"A": ["pre_a"], "B": ["modes_b"]}
    assert selector.post_ == {"A": ["post_a"], "B": []}


def test_vca_lets_within_demonstration_variance_offset_the_variance_across():
    aligned = align_actions(constructed())
    # ramp: VAD = 0.0016 > 1e-3 (VAD rejects it), but VWD - VAD >= 0.00117 - 0.0016 > -1e-3 everywhere
    # in the phases (at the clipped first sample VWD = 0.0004 * (6^2 - 1) / 12 = 0.00117)
    selector = VCASelector(threshold=-1e-3, n_p=5, window=10).fit(aligned, ["noise", "pre_a", "post_a", "ramp"])
    assert selector.pre_ == {"A": ["pre_a", "ramp"], "B": ["ramp"]}
    assert selector.post_ == {"A": ["post_a", "ramp"], "B": ["ramp"]}
    # a stricter threshold (VWD - VAD must exceed +0.01) rejects everything
    assert VCASelector(threshold=0.01).fit(aligned).pre_ == {"A": [], "B": []}


def test_selectors_need_two_demonstrations():
    aligned = align_actions(constructed(n_demos=1))
    for selector in (VADSelector(), SSDSelector(), VCASelector()):
        with pytest.raises(LearningError, match="action A needs at least 2 demonstrations, got 1"):
            selector.fit(aligned)


def test_baseline_uses_the_list_for_every_action():
    aligned = align_actions(constructed())
    selector = BaselineSelector(["post_a", "pre_a"]).fit(aligned)
    assert selector.pre_ == {"A": ["pre_a", "post_a"], "B": ["pre_a", "post_a"]}
    assert selector.post_ == selector.pre_
    with pytest.raises(LearningError, match="baseline features nope are not features"):
        BaselineSelector(["nope"]).fit(aligned)
    with pytest.raises(LearningError, match="needs a pre-defined feature list"):
        BaselineSelector(None).fit(aligned)


def test_auto_threshold_cuts_between_two_groups_decades_apart_and_not_within_one():
    low = [1e-6, 2e-6, 4e-6, 3e-6]
    high = [1e-2, 3e-2, 5e-3]
    cut = auto_threshold(np.array(low + high + [np.nan]))  # NaN is ignored
    assert cut == pytest.approx(np.sqrt(4e-6 * 5e-3))  # geometric mean of the two values next to the cut
    assert auto_threshold(np.array([0.0, 0.0] + high)) == pytest.approx(np.sqrt(1e-12 * 5e-3))  # exact agreement
    assert auto_threshold(np.array([1e-4, 2e-4, 3e-4, 5e-4])) is None  # one group: no split
    assert auto_threshold(np.array([1e-4])) is None


def test_an_automatic_threshold_selects_the_features_that_agree():
    aligned = align_actions(constructed())
    selector = VADSelector(threshold=None).fit(aligned, ["noise", "pre_a", "post_a", "modes_b"])
    assert selector.automatic_ and 0.0 < selector.threshold_ < 0.08  # between 0 (agree) and ~1/12 (noise)
    assert selector.pre_ == {"A": ["pre_a"], "B": []} and selector.post_ == {"A": ["post_a"], "B": []}
    assert selector.scores_[("A", "pre")]["pre_a"] == 0.0
    fixed = VADSelector(threshold=1e-3).fit(aligned, ["noise", "pre_a"])
    assert not fixed.automatic_ and fixed.threshold_ == 1e-3


def test_ssd_counts_only_the_real_demonstrations_for_k_max():
    demos = constructed(n_demos=4)
    copies = jitter(demos, 3, 0.001, seed=1)  # 16 demonstrations, 12 of them noisy copies
    aligned = align_actions(copies)
    # 16 x 5 = 80 points give K_max 4: every demonstration's cloud of copies gets a cluster -> noise selected
    assert "noise" in SSDSelector(threshold=1e-3).fit(aligned, ["noise"]).pre_["A"]
    # from the 4 real demonstrations' 20 points, K_max = 2: noise is not selected
    assert SSDSelector(threshold=1e-3, n_sources=4).fit(aligned, ["noise"]).pre_["A"] == []
    assert SSDSelector(threshold=1e-3, n_sources=4)._k_max(80, 16) == 2
