"""learning/ranges.py: the ranges of eq. 1 on a constructed dataset."""

from __future__ import annotations

import pytest
from constructed_demos import constructed

from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.learning.ranges import condition_ranges


def test_condition_ranges_are_min_max_over_the_phase_plus_margin():
    aligned = align_actions(constructed())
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
