"""evaluation/metrics.py: N_cs, N_sbb and N_nbt on hand-made results."""

from __future__ import annotations

import math

import pytest

from bt_learner_ros.data.task import NecessaryCondition, TaskSpec
from bt_learner_ros.errors import LearningError
from bt_learner_ros.bt.tree import Action, Condition, Control
from bt_learner_ros.evaluation.metrics import (
    distractor_share,
    in_tree_score,
    mean_tree_size,
    missing_conditions,
    missing_from,
    necessary_condition_score,
    score_from,
    successful_build_rate,
)
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import LearnResult
from bt_learner_ros.learning.ranges import ActionConditions

TASK = TaskSpec(necessary_conditions=[
    NecessaryCondition("Grasp", "pre", "d_hand_trash"),
    NecessaryCondition("Grasp", "post", "dz_table_trash"),
    NecessaryCondition("Drop", "pre", "d_trash_bin"),
    NecessaryCondition("Drop", "post", "d_trash_bin"),
])


def _result(built: bool, n_nodes: int, conditions: dict[str, ActionConditions] | None = None) -> LearnResult:
    return LearnResult(built=built, reason="" if built else "empty goal", tree=None, conditions=conditions or {},
                       goal=[], actions=list(conditions or {}), features_selected=[], n_nodes=n_nodes, seconds=0.1,
                       config=LearnConfig())


def test_n_cs_is_found_over_all_necessary_conditions_kind_by_kind() -> None:
    learned = {"Grasp": {"pre": {"d_hand_trash", "dx_hand_trash"}, "post": {"d_hand_trash"}},  # post is missed
               "Drop": {"pre": {"d_trash_bin"}, "post": {"d_trash_bin"}}}
    assert score_from(learned, TASK) == 3 / 4
    assert missing_from(learned, TASK) == [("Grasp", "post", "dz_table_trash")]
    assert score_from({}, TASK) == 0.0  # an action not learned at all finds nothing
    assert missing_from({}, TASK) == [(c.action, c.kind, c.feature) for c in TASK.necessary_conditions]


def test_n_cs_of_a_learn_result_reads_its_condition_ranges() -> None:
    result = _result(True, 9, {
        "Grasp": ActionConditions("Grasp", pre={"d_hand_trash": (0.0, 0.05)}, post={"dz_table_trash": (0.1, 0.2)}),
        "Drop": ActionConditions("Drop", pre={}, post={"d_trash_bin": (0.0, 0.1)}),
    })
    assert necessary_condition_score(result, TASK) == 3 / 4
    assert missing_conditions(result, TASK) == [("Drop", "pre", "d_trash_bin")]


def test_n_cs_needs_necessary_conditions() -> None:
    with pytest.raises(LearningError, match="task.yaml defines no necessary_conditions"):
        score_from({}, TaskSpec())


def test_n_sbb_and_n_nbt_count_built_trees_only() -> None:
    results = [_result(True, 10), _result(False, 0), _result(True, 31), _result(False, 0)]
    assert successful_build_rate(results) == 0.5
    assert mean_tree_size(results) == 20.5  # (10 + 31) / 2: unbuilt trees do not count
    assert successful_build_rate([]) == 0.0 and mean_tree_size([_result(False, 0)]) == 0.0


def test_in_tree_score_counts_only_the_necessary_conditions_the_tree_checks() -> None:
    tree = Control("Fallback", [Condition("d_trash_bin", 0.0, 0.05),
                                Control("ReactiveSequence", [Condition("d_hand_trash", 0.0, 0.05), Action("Drop")])])
    result = _result(True, 5)
    result.tree = tree
    result.in_tree = {("Grasp", "pre", "d_hand_trash"), ("Drop", "post", "d_trash_bin"),
                      ("goal", "goal", "d_trash_bin")}
    assert in_tree_score(result, TASK) == 0.5  # Grasp pre and Drop post of the four
    result.tree = None
    assert in_tree_score(result, TASK) == 0.0


def test_distractor_share_is_the_share_of_condition_leaves_on_a_distractor() -> None:
    result = _result(True, 6)
    result.tree = Control("ReactiveSequence", [Condition("d_hand_trash", 0, 1), Condition("dz_trash_lamp", 0, 1),
                                               Condition("d_mug_lamp", 0, 1), Condition("speed", 0, 1), Action("A")])
    assert distractor_share(result, ["lamp", "mug"]) == 0.5
    assert distractor_share(result, []) == 0.0
    result.tree = None
    assert math.isnan(distractor_share(result, ["lamp"]))
