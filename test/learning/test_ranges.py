"""learning/ranges.py: the ranges of eq. 1 on a constructed dataset."""

from __future__ import annotations

import numpy as np
import pytest
from constructed_demos import constructed

from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.learning.config import PAPER_STEPS
from bt_learner_ros.learning.ranges import condition_ranges, exclude_counter_examples, tolerance_factor

PAPER = {k: PAPER_STEPS[k] for k in ("relative_margin", "tolerance_interval", "discriminate")}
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


def _held_demos() -> list[Demonstration]:
    """Reach (hand from 0.3 m down to 0.085 m over the cube), Grasp (a pause, down to the cube: 0.033 /
    0.040 / 0.047 m, closing),
    Carry (held); ``dz_hand_cube`` ends at -0.04 and starts the grasp at -0.045 (within the 5 mm noise
    margin of the held values: it cannot tell "held" from "above")."""
    demos = []
    for i, held in enumerate((0.033, 0.040, 0.047)):
        d = np.concatenate([np.linspace(0.3, 0.085, 20), np.full(5, 0.085), np.linspace(0.085, held, 10),
                            np.full(25, held)])
        dz = np.concatenate([np.linspace(-0.3, -0.045, 20), np.full(5, -0.045), np.linspace(-0.045, -0.04, 10),
                             np.full(25, -0.04)])
        labels = np.array(["Reach"] * 20 + ["Grasp"] * 20 + ["Carry"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(60) * 0.1, labels, ["d_hand_cube", "dz_hand_cube"],
                                   np.stack([d, dz], axis=1)))
    return demos


def test_a_widened_pre_condition_stops_half_way_to_the_state_before_the_action_that_achieved_it():
    # Carry's "held": d_hand_cube 0.033 .. 0.047; the tolerance interval of three instances (mean 0.040, s 0.007,
    # k 5.85) widens it to 0.040 +- 0.041 + 0.005 -- past the 0.085 of the grasp's start, where the hand is
    # only above the cube. dz_hand_cube (-0.045 there) cannot exclude that state, so d is clipped half-way
    # between the demonstrated 0.047 and 0.085: 0.066. The low side (no counter-example below) keeps its widening.
    aligned = align_actions(_held_demos())
    wide = condition_ranges(aligned, {"Carry": ["d_hand_cube", "dz_hand_cube"]}, {}, n_p=5, margin=0.005,
                            relative_margin=0.25, tolerance_interval=True, discriminate=False)
    assert wide["Carry"].pre["d_hand_cube"][1] == pytest.approx(0.040 + tolerance_factor(3) * 0.007 + 0.005)
    assert wide["Carry"].pre["d_hand_cube"][1] > 0.085
    apart = condition_ranges(aligned, {"Carry": ["d_hand_cube", "dz_hand_cube"]}, {}, n_p=5, margin=0.005,
                             relative_margin=0.25, tolerance_interval=True, discriminate=True)
    assert apart["Carry"].pre["d_hand_cube"][1] == pytest.approx(0.5 * (0.047 + 0.085))
    assert apart["Carry"].pre["d_hand_cube"][0] == pytest.approx(wide["Carry"].pre["d_hand_cube"][0])
    assert apart["Carry"].pre["dz_hand_cube"] == pytest.approx(wide["Carry"].pre["dz_hand_cube"])


def test_a_widened_post_condition_excludes_the_state_at_the_start_of_its_action():
    # Grasp's post-condition is the same "held"; its counter-example is the grasp's own start (0.085)
    aligned = align_actions(_held_demos())
    ranges = condition_ranges(aligned, {}, {"Grasp": ["d_hand_cube"]}, n_p=5, margin=0.005,
                              relative_margin=0.25, tolerance_interval=True, discriminate=True)
    assert ranges["Grasp"].post["d_hand_cube"][1] == pytest.approx(0.5 * (0.047 + 0.085))


def test_exclude_counter_examples_clips_the_feature_with_the_largest_share_of_its_widening():
    # two features widened by 0.10 on each side of [0, 0.1]; the state (0.15, 0.12) lies inside both: it is
    # 0.05 beyond feature 0 (half its widening) and 0.02 beyond feature 1 -- feature 0 is clipped to 0.125
    low, high = np.array([-0.1, -0.1]), np.array([0.2, 0.2])
    shown_low, shown_high = np.array([0.0, 0.0]), np.array([0.1, 0.1])
    new_low, new_high = exclude_counter_examples(low, high, shown_low, shown_high, np.array([[0.15, 0.12]]), 0.005)
    assert new_high.tolist() == pytest.approx([0.125, 0.2])
    assert new_low.tolist() == pytest.approx([-0.1, -0.1])
    # a state the set already excludes, or one within the margin of the demonstrated values, changes nothing
    for state in ([0.3, 0.05], [0.104, 0.05]):
        same_low, same_high = exclude_counter_examples(low, high, shown_low, shown_high, np.array([state]), 0.005)
        assert same_high.tolist() == high.tolist() and same_low.tolist() == low.tolist()
    # below the range, and never closer than the margin: -0.008 is 0.008 below -> clipped to -0.005, not -0.004
    new_low, _ = exclude_counter_examples(low, high, shown_low, shown_high, np.array([[-0.008, 0.05]]), 0.005)
    assert new_low.tolist() == pytest.approx([-0.005, -0.1])


def test_a_range_that_stops_short_of_a_counter_example_but_beyond_half_way_is_clipped_half_way():
    # "held": the hand 0.040-0.055 from the cube, widened to 0.076; the grasp started 0.080 away. The widened
    # range excludes that start, but a new demonstration whose reach ends at 0.071 would read "held" -- the
    # range may reach only half-way to the nearest "not yet", (0.055 + 0.080) / 2 = 0.0675
    low, high = np.array([0.020]), np.array([0.076])
    shown_low, shown_high = np.array([0.040]), np.array([0.055])
    _, new_high = exclude_counter_examples(low, high, shown_low, shown_high, np.array([[0.080], [0.092]]), 0.005)
    assert new_high.tolist() == pytest.approx([0.0675])
    # a range that ends at or before half-way already excludes with the maximum margin: left as it is
    _, same_high = exclude_counter_examples(np.array([0.020]), np.array([0.066]), shown_low, shown_high,
                                            np.array([[0.080]]), 0.005)
    assert same_high.tolist() == pytest.approx([0.066])
    # with two features, one that ends half-way to the state suffices: the other keeps its widening
    low2, high2 = np.array([0.020, -0.2]), np.array([0.066, 0.2])
    _, both = exclude_counter_examples(low2, high2, np.array([0.040, -0.1]), np.array([0.055, 0.1]),
                                       np.array([[0.080, 0.15]]), 0.005)
    assert both.tolist() == pytest.approx([0.066, 0.2])
