"""learning/action_models.py: what backchaining knows of each action, on hand-made and constructed data."""

from __future__ import annotations

import numpy as np
import pytest
from constructed_demos import constructed

from bt_learner_ros.learning.action_models import action_models, goal_conditions, in_range_since
from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.learning.ranges import condition_ranges


def test_in_range_since_is_the_start_of_the_last_in_range_run() -> None:
    series = np.array([[5.0, 0.0], [0.0, 0.0], [0.0, 0.0], [5.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    low, high = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    assert in_range_since(series, 5, low, high).tolist() == [4, 0]  # column 0 left the range at sample 3
    assert in_range_since(series, 2, low, high).tolist() == [1, 0]
    assert in_range_since(series, 3, low, high).tolist() == [4, 0]  # out of range at the index itself: index + 1


def test_action_models_tell_stable_from_transient_preconditions_and_record_effects() -> None:
    aligned = align_actions(constructed())
    conditions = condition_ranges(aligned, {"A": ["pre_a"], "B": ["ramp"]}, {"A": ["post_a"], "B": ["ramp"]}, n_p=5,
                                  margin=0.01)
    models = {m.action: m for m in action_models(aligned, conditions, n_p=5)}
    assert list(models) == ["A", "B"]
    a = models["A"]
    assert [(p.condition.feature, p.stable) for p in a.pre] == [("pre_a", False)]  # noise after 5 samples
    assert a.pre[0].condition.min == pytest.approx(0.49) and a.pre[0].condition.max == pytest.approx(0.51)
    assert a.post == {"post_a": conditions["A"].post["post_a"]}
    assert a.effects == {"post_a": pytest.approx(0.2)}  # the value A leaves post_a at
    assert a.start["post_a"] != pytest.approx(0.2) and a.end["post_a"] == pytest.approx(0.2)
    b = models["B"]
    assert [(p.condition.feature, p.stable) for p in b.pre] == [("ramp", False)]  # B's own motion moves the ramp
    assert b.effects["ramp"] == pytest.approx(np.mean(0.02 * np.arange(35, 40)))  # offsets +-0.04 cancel


def test_the_goal_is_the_last_actions_post_conditions() -> None:
    aligned = align_actions(constructed())
    conditions = condition_ranges(aligned, {}, {"A": ["post_a"], "B": ["ramp"]}, n_p=5, margin=0.0)
    goal = goal_conditions(aligned, conditions)
    assert [g.condition.feature for g in goal] == ["ramp"]
    assert (goal[0].condition.min, goal[0].condition.max) == conditions["B"].post["ramp"]
    assert 0.0 < goal[0].order < 1.0  # in range only near the end: late in the demonstration
    assert goal_conditions(aligned, condition_ranges(aligned, {}, {}, n_p=5)) == []
