"""bt/behaviours.py: the model as a py_trees tree -- composites, the two leaves, halting and cancelling."""

from __future__ import annotations

import math

import py_trees
import pytest
from recording_skills import RecordingSkills

from bt_learner_ros.bt.behaviours import FeatureInRange, RunAction, SkillState, build, halt
from bt_learner_ros.bt.tree import Action, Condition, Control
from bt_learner_ros.errors import InvalidTreeError

Status = py_trees.common.Status


@pytest.mark.parametrize(("kind", "composite", "memory"), [
    ("ReactiveSequence", py_trees.composites.Sequence, False),
    ("ReactiveFallback", py_trees.composites.Selector, False),
    ("Sequence", py_trees.composites.Sequence, True),
    ("Fallback", py_trees.composites.Selector, True),
])
def test_controls_map_to_py_trees_composites_with_the_right_memory(kind, composite, memory) -> None:
    model = Control(kind, [Condition("d", 0.0, 1.0), Action("Grasp")], name="n")
    root = build(model, lambda f: 0.5, RecordingSkills())
    assert type(root) is composite and root.memory is memory and root.name == "n"
    assert [type(c) for c in root.children] == [FeatureInRange, RunAction]
    assert root.model is model and root.children[1].model is model.children[1]


def test_feature_in_range_is_success_inside_the_closed_range_and_failure_outside_or_unknown() -> None:
    values = {"d": 0.0}
    leaf = FeatureInRange(Condition("d", 0.1, 0.2), values.__getitem__)
    outcomes = []
    for value in (0.1, 0.15, 0.2, 0.0999, 0.2001, math.nan):
        values["d"] = value
        leaf.tick_once()
        outcomes.append(leaf.status)
    assert outcomes == [Status.SUCCESS] * 3 + [Status.FAILURE] * 3
    assert leaf.name == "d in [0.1, 0.2]" and leaf.feedback_message == "d unknown"


def test_run_action_starts_once_polls_and_reports_the_skills_outcome() -> None:
    skills = RecordingSkills()
    leaf = RunAction(Action("Grasp"), skills)
    leaf.tick_once()
    leaf.tick_once()
    assert leaf.status == Status.RUNNING and skills.calls == [("start", "Grasp")]
    assert leaf.feedback_message == "Grasp: running"
    skills.states["Grasp"] = SkillState.SUCCEEDED
    leaf.tick_once()
    assert leaf.status == Status.SUCCESS and skills.calls == [("start", "Grasp")]  # finished: nothing to cancel
    leaf.tick_once()  # a new tick after SUCCESS starts the skill again
    skills.states["Grasp"] = SkillState.FAILED
    leaf.tick_once()
    assert leaf.status == Status.FAILURE and skills.calls == [("start", "Grasp")] * 2


def test_a_failing_condition_halts_the_running_action_of_a_reactive_sequence() -> None:
    values = {"d": 0.5}
    skills = RecordingSkills()
    root = build(Control("ReactiveSequence", [Condition("d", 0.0, 1.0), Action("Carry")]), values.__getitem__,
                 skills)
    root.tick_once()
    assert root.status == Status.RUNNING
    values["d"] = 2.0
    root.tick_once()
    assert root.status == Status.FAILURE and skills.calls == [("start", "Carry"), ("cancel", "Carry")]
    assert root.children[1].feedback_message == "Carry: cancelled"


def test_halt_stops_every_running_node_and_cancels_its_skill() -> None:
    skills = RecordingSkills()
    root = build(Control("Sequence", [Action("Reach"), Action("Grasp")]), lambda f: 0.0, skills)
    root.tick_once()
    halt(root)
    assert root.status == Status.INVALID and all(c.status == Status.INVALID for c in root.children)
    assert skills.calls == [("start", "Reach"), ("cancel", "Reach")]
    halt(root)  # nothing running: no second cancel
    assert skills.calls == [("start", "Reach"), ("cancel", "Reach")]


def test_building_something_that_is_not_a_tree_node_is_an_invalid_tree_error() -> None:
    with pytest.raises(InvalidTreeError, match="not a tree node: 'Grasp'"):
        build(Control("Sequence", ["Grasp"]), lambda f: 0.0, RecordingSkills())  # type: ignore[list-item]


def test_condition_leaf_follows_py_trees_status_transitions_and_reports_its_value() -> None:
    """FeatureInRange ticks without py_trees' debug formatting; its statuses must match a plain py_trees
    leaf's under the same reactive composite, including the halt (INVALID) of a sibling after a failure."""
    class PlainCondition(py_trees.behaviour.Behaviour):
        def __init__(self, name: str) -> None:
            super().__init__(name)

        def update(self) -> py_trees.common.Status:
            return py_trees.common.Status.SUCCESS if values[self.name] <= 1.0 else py_trees.common.Status.FAILURE

    values = {"a": 0.5, "b": 0.5}
    ours = py_trees.composites.Sequence("ours", memory=False, children=[
        FeatureInRange(Condition("a", 0.0, 1.0), lambda f: values[f]),
        FeatureInRange(Condition("b", 0.0, 1.0), lambda f: values[f])])
    plain = py_trees.composites.Sequence("plain", memory=False, children=[PlainCondition("a"), PlainCondition("b")])
    assert ours.children[0].feedback_message == ""  # not ticked yet
    seen = []
    for a, b in ((0.5, 0.5), (2.0, 0.5), (0.5, 2.0), (math.nan, 0.5)):
        values.update(a=a if not math.isnan(a) else math.inf, b=b)
        plain.tick_once()
        values["a"] = a
        ours.tick_once()
        assert [c.status for c in ours.children] == [c.status for c in plain.children]
        assert ours.status == plain.status
        seen.append([c.status.name for c in ours.children])
    assert seen == [["SUCCESS", "SUCCESS"], ["FAILURE", "INVALID"], ["SUCCESS", "FAILURE"], ["FAILURE", "INVALID"]]
    assert ours.children[0].feedback_message == "a unknown" and ours.children[1].feedback_message == "b = 2"
    ours.stop(py_trees.common.Status.INVALID)
    assert [c.status for c in ours.children] == [py_trees.common.Status.INVALID] * 2
