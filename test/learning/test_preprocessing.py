"""Preprocessing: interpolation, segmentation, uniform scaling, per-action alignment, phases, jittering."""

from __future__ import annotations

import numpy as np
import pytest

from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.errors import DatasetError, LearningError
from bt_learner_ros.learning.preprocessing import (
    Segment,
    align_actions,
    interpolate_missing,
    jitter,
    postcondition_phase,
    precondition_phase,
    segment,
    stretch_to_longest,
    uniform_scale,
)


def _demo(name: str, labels: list[str], values: list[list[float]], features=("a", "b")) -> Demonstration:
    t = np.arange(len(labels)) * 0.1
    return Demonstration("p", name, t, np.array(labels, dtype=object), list(features), np.array(values, dtype=float))


def test_interpolate_missing_is_linear_in_time_and_holds_the_ends():
    t = np.array([0.0, 1.0, 3.0, 4.0])
    values = np.array([[np.nan, 1.0], [2.0, np.nan], [6.0, 5.0], [np.nan, 5.0]])
    filled = interpolate_missing(t, values, ["a", "b"], "p/d")
    # column a: held before the first (2.0) and after the last (6.0) observation
    assert filled[:, 0].tolist() == [2.0, 2.0, 6.0, 6.0]
    # column b at t=1: 1 + (5 - 1) * (1 - 0) / (3 - 0) = 2.333...
    assert filled[1, 1] == pytest.approx(1.0 + 4.0 / 3.0)
    assert np.isnan(values[1, 1])  # the input is left untouched


def test_interpolate_missing_rejects_a_never_observed_feature():
    values = np.array([[1.0, np.nan], [2.0, np.nan]])
    with pytest.raises(DatasetError, match=r"p/d: feature\(s\) b never observed"):
        interpolate_missing(np.array([0.0, 1.0]), values, ["a", "b"], "p/d")


def test_segment_by_label_merges_flicker_and_skips_unlabelled():
    labels = ["", "A", "A", "", "A", "B", "B", "", "", "C"]
    assert segment(labels) == [Segment("A", 1, 5), Segment("B", 5, 7), Segment("C", 9, 10)]
    assert segment(["", ""]) == []


def test_uniform_scale_interpolates_on_the_index():
    assert uniform_scale(np.array([0.0, 2.0]), 3).tolist() == [0.0, 1.0, 2.0]
    # positions 0, 0.5, 1, 1.5, 2 on [0, 1, 4]
    assert uniform_scale(np.array([0.0, 1.0, 4.0]), 5).tolist() == [0.0, 0.5, 1.0, 2.5, 4.0]
    assert uniform_scale(np.array([[7.0, 8.0]]), 3).tolist() == [[7.0, 8.0]] * 3
    two_d = uniform_scale(np.array([[0.0, 10.0], [1.0, 20.0]]), 3)
    assert two_d.tolist() == [[0.0, 10.0], [0.5, 15.0], [1.0, 20.0]]


def test_stretch_to_longest():
    out = stretch_to_longest([np.array([[0.0], [4.0]]), np.array([[1.0], [2.0], [3.0]])])
    assert out.shape == (2, 3, 1)
    assert out[0, :, 0].tolist() == [0.0, 2.0, 4.0]
    assert out[1, :, 0].tolist() == [1.0, 2.0, 3.0]


def test_phases_are_first_and_last_n_p_samples_clipped():
    assert precondition_phase(10, 3) == slice(0, 3)
    assert postcondition_phase(10, 3) == slice(7, 10)
    assert precondition_phase(2, 5) == slice(0, 2)
    assert postcondition_phase(2, 5) == slice(0, 2)


def test_align_actions_stretches_each_action_to_its_longest_instance():
    d1 = _demo("d1", ["", "A", "A", "B", "B", "B"], [[9, 0], [0, 0], [2, 0], [5, 1], [5, 2], [5, 3]])
    d2 = _demo("d2", ["A", "A", "A", "B", "B", ""], [[0, 0], [1, 0], [4, 0], [6, 1], [6, 3], [0, 0]])
    aligned = align_actions([d1, d2])
    assert aligned.actions == ["A", "B"]
    a = aligned.aligned["A"]
    assert a.length == 3 and a.values.shape == (2, 3, 2)
    assert a.values[0, :, 0].tolist() == [0.0, 1.0, 2.0]  # d1's A [0, 2] stretched to 3 samples
    assert a.values[1, :, 0].tolist() == [0.0, 1.0, 4.0]
    b = aligned.aligned["B"]
    assert b.values[1, :, 1].tolist() == [1.0, 2.0, 3.0]  # d2's B [1, 3] stretched to 3 samples
    assert [seg for _, seg in b.instances] == [Segment("B", 3, 6), Segment("B", 3, 5)]
    # initial state: the first labelled sample of each demonstration, averaged
    assert aligned.initial_values().tolist() == [0.0, 0.0]


def test_align_actions_reconciles_different_orders_and_subsets():
    d1 = _demo("d1", ["A", "B", "C"], [[0, 0]] * 3)
    d2 = _demo("d2", ["B", "A", "C"], [[0, 0]] * 3)
    assert align_actions([d1, d2]).actions == ["A", "B", "C"]  # orders conflict: the first demonstration's
    d3 = _demo("d3", ["A", "C"], [[0, 0]] * 2)
    aligned = align_actions([d1, d3])
    assert aligned.actions == ["A", "B", "C"] and len(aligned.aligned["B"].instances) == 1
    assert aligned.preceding() == {"A": set(), "B": {"A"}, "C": {"A", "B"}}
    d4 = _demo("d4", ["C", "D"], [[0, 0]] * 2)
    assert align_actions([d4, d1]).actions == ["A", "B", "C", "D"]  # one order consistent with both
    with pytest.raises(LearningError, match=r"^p/d1: action B has 1 instance\(s\) \(in p/d1\).*p/d3: A > C\)$"):
        align_actions([d1, d3], min_instances=2)


def test_align_actions_rejects_other_feature_columns_and_unlabelled_demonstrations():
    d1 = _demo("d1", ["A", "B"], [[0, 0]] * 2)
    d2 = _demo("d2", ["A", "B"], [[0, 0]] * 2, features=("a", "c"))
    with pytest.raises(LearningError, match=r"p/d2: lacks feature\(s\) b"):
        align_actions([d1, d2])
    d3 = _demo("d3", ["", ""], [[0, 0]] * 2)
    with pytest.raises(DatasetError, match="p/d3: no sample carries an action label"):
        align_actions([d1, d3])


def test_jitter_adds_copies_with_the_given_noise():
    demo = _demo("d1", ["A"] * 4000, [[1.0, np.nan]] * 4000)
    out = jitter([demo], copies=2, sigma=0.01, seed=3)
    assert [d.name for d in out] == ["d1", "d1~jitter1", "d1~jitter2"]
    noise = out[1].values[:, 0] - 1.0
    assert abs(noise.std() - 0.01) < 0.001 and abs(noise.mean()) < 0.001
    assert np.isnan(out[1].values[:, 1]).all()
    assert out[1].actions.tolist() == demo.actions.tolist()
    again = jitter([demo], copies=2, sigma=0.01, seed=3)
    assert np.array_equal(again[2].values[:, 0], out[2].values[:, 0])
    with pytest.raises(LearningError, match="copies must be >= 0"):
        jitter([demo], copies=-1, sigma=0.01)
