"""learning/ranges.py: the ranges of eq. 1 on a constructed dataset."""

from __future__ import annotations

import numpy as np
import pytest
from constructed_demos import constructed

from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.learning.ranges import condition_ranges, tolerance_factor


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
    paper = condition_ranges(aligned, {"A": ["d_a_b", "dz_a_b"]}, {}, n_p=5, margin=0.005)
    assert paper["A"].pre["d_a_b"] == pytest.approx((0.385, 0.415))
    ours = condition_ranges(aligned, {"A": ["d_a_b", "dz_a_b"]}, {}, n_p=5, margin=0.005, relative_margin=0.25)
    assert ours["A"].pre["d_a_b"] == pytest.approx((0.29, 0.51))
    assert ours["A"].pre["dz_a_b"] == pytest.approx((-0.51, -0.29))  # scaled by d_a_b, not by |dz|
    # the tolerance interval of 3 demonstrations: mean 0.40 +- 5.85 * 0.01 (+ margin)
    interval = condition_ranges(aligned, {"A": ["d_a_b"]}, {}, n_p=5, margin=0.005, tolerance_interval=True)
    assert interval["A"].pre["d_a_b"] == pytest.approx((0.40 - tolerance_factor(3) * 0.01 - 0.005,
                                                        0.40 + tolerance_factor(3) * 0.01 + 0.005))


def test_keep_apart_stops_a_widened_range_half_way_to_where_the_previous_action_started():
    # Grasp brings the hand from 0.085 m over the cube down to it (0.04); Carry's pre-condition "held" is
    # d_hand_cube around 0.04. Three grasps 7 mm apart widen it to +-4 cm -- past the 0.085 of the grasp's
    # start -- unless kept apart: then it stops at the midpoint between 0.085 and the demonstrated values.
    demos = []
    for i, held in enumerate((0.033, 0.040, 0.047)):
        d = np.concatenate([np.linspace(0.3, 0.085, 20), np.linspace(0.085, held, 20), np.full(20, held)])
        dz = -d  # a component of the same pair: never kept apart
        labels = np.array(["Reach"] * 20 + ["Grasp"] * 20 + ["Carry"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(60) * 0.1, labels, ["d_hand_cube", "dz_hand_cube"],
                                   np.stack([d, dz], axis=1)))
    aligned = align_actions(demos)
    wide = condition_ranges(aligned, {"Carry": ["d_hand_cube", "dz_hand_cube"]}, {}, n_p=5, margin=0.005,
                            relative_margin=0.25, tolerance_interval=True)
    assert wide["Carry"].pre["d_hand_cube"][1] > 0.085  # "held" would hold with the hand above the cube
    apart = condition_ranges(aligned, {"Carry": ["d_hand_cube", "dz_hand_cube"]}, {}, n_p=5, margin=0.005,
                             relative_margin=0.25, tolerance_interval=True, keep_apart=True)
    assert apart["Carry"].pre["d_hand_cube"][1] == pytest.approx(0.5 * (0.047 + 0.085))
    assert apart["Carry"].pre["d_hand_cube"][0] == wide["Carry"].pre["d_hand_cube"][0]
    assert apart["Carry"].pre["dz_hand_cube"] == wide["Carry"].pre["dz_hand_cube"]
