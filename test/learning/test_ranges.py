"""learning/ranges.py: the ranges of eq. 1 on a constructed dataset."""

from __future__ import annotations

import numpy as np
import pytest
from constructed_demos import constructed

from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.learning.config import PAPER_STEPS
from bt_learner_ros.learning.ranges import condition_ranges, tolerance_factor

PAPER = {k: PAPER_STEPS[k] for k in ("relative_margin", "tolerance_interval")}
"""The paper's ranges (eq. 1: min/max plus the margin); the defaults widen them."""


def test_condition_ranges_are_min_max_over_the_phase_plus_margin():
    aligned = align_actions(constructed())
    ranges = condition_ranges(aligned, {"A": ["pre_a", "ramp"]}, {"A": ["post_a"], "B": ["ramp"]}, n_p=5,
                              margin=0.01, **PAPER)
    assert ranges["A"].pre["pre_a"] == pytest.approx((0.49, 0.51))
    # ramp in A's first 5 samples: 0.00 .. 0.08 plus offsets -0.04 / +0.04
    assert ranges["A"].pre["ramp"] == pytest.approx((-0.05, 0.13))
    assert ranges["A"].post == {"post_a": pytest.approx((0.19, 0.21))}
    # ramp in B's last 5 samples (35..39): 0.70 .. 0.78, offsets +-0.04
    assert ranges["B"].post["ramp"] == pytest.approx((0.65, 0.83))
    assert ranges["B"].pre == {}
    assert list(ranges) == ["A", "B"]


def test_tolerance_factor_is_howes_two_sided_normal_tolerance_interval():
    # Howe's (1969) approximation, 90 % coverage at 90 % confidence: 5.85 (n=3), 3.13 (n=6), 2.15 (n=20;
    # the exact table value is 2.13)
    assert tolerance_factor(3) == pytest.approx(5.85, abs=0.01)
    assert tolerance_factor(6) == pytest.approx(3.13, abs=0.01)
    assert tolerance_factor(20) == pytest.approx(2.15, abs=0.01)
    assert tolerance_factor(1) == 0.0


def test_relative_margin_grows_with_the_distance_between_the_objects():
    # two features of the same pair a-b: d (0.4 m apart) and dz; the tolerance is 25 % of d = 0.1 m
    demos = []
    for i, z in enumerate((0.39, 0.40, 0.41)):
        values = np.tile([z, -z], (40, 1))
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, np.array(["A"] * 20 + ["B"] * 20, dtype=object),
                                   ["d_a_b", "dz_a_b"], values))
    aligned = align_actions(demos)
    paper = condition_ranges(aligned, {"A": ["d_a_b", "dz_a_b"]}, {}, n_p=5, margin=0.005, **PAPER)
    assert paper["A"].pre["d_a_b"] == pytest.approx((0.385, 0.415))
    ours = condition_ranges(aligned, {"A": ["d_a_b", "dz_a_b"]}, {}, n_p=5, margin=0.005, relative_margin=0.25,
                            tolerance_interval=False)
    assert ours["A"].pre["d_a_b"] == pytest.approx((0.29, 0.51))
    assert ours["A"].pre["dz_a_b"] == pytest.approx((-0.51, -0.29))  # scaled by d_a_b, not by |dz|
    # the tolerance interval of 3 demonstrations: mean 0.40 +- 5.85 * 0.01 (+ margin)
    interval = condition_ranges(aligned, {"A": ["d_a_b"]}, {}, n_p=5, margin=0.005, relative_margin=0.0,
                                tolerance_interval=True)
    assert interval["A"].pre["d_a_b"] == pytest.approx((0.40 - tolerance_factor(3) * 0.01 - 0.005,
                                                        0.40 + tolerance_factor(3) * 0.01 + 0.005))
