"""The executor core when the tree is stuck: which condition blocks, with its range and live value."""

from __future__ import annotations

import math

import pytest

from bt_learner_ros.bt.executor import (
    STATUS_FAILURE,
    STATUS_RUNNING,
    STATUS_SUCCESS,
    TreeExecutor,
    blocking_condition,
    condition_owner,
)
from bt_learner_ros.bt.executor import _depth_first as depth_first
from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.tree import Action, Condition, Control
from bt_learner_ros.errors import ConfigError

GOAL = Condition("d_trash_trashcan", 0.0, 0.05)
NEAR_CAN = Condition("dz_trash_trashcan", -0.37, -0.33)  # a pre-condition of Drop, achieved by Move
HOLDING = Condition("d_hand_trash", 0.0, 0.03)  # a pre-condition of Move, no achiever


def trash_tree() -> Control:
    """Fallback(goal, PPA(Drop)), PPA(Drop) = ReactiveSequence(Fallback(near can, PPA(Move)), Drop),
    PPA(Move) = ReactiveSequence(holding, Move) -- the backchaining layout."""
    move = Control("ReactiveSequence", [HOLDING, Action("Move")])
    drop = Control("ReactiveSequence", [Control("Fallback", [NEAR_CAN, move]), Action("Drop")])
    return Control("Fallback", [GOAL, drop])


class Skills:
    """Skills that run until the test says how they end; ``instant`` ones succeed at their first poll."""

    def __init__(self, instant: tuple[str, ...] = ()) -> None:
        self.instant = instant
        self.states: dict[str, SkillState] = {}
        self.started: list[str] = []

    def start(self, action: str) -> None:
        self.started.append(action)
        self.states[action] = SkillState.RUNNING

    def poll(self, action: str) -> SkillState:
        if action in self.instant and self.states.get(action) is SkillState.RUNNING:
            self.states[action] = SkillState.SUCCEEDED
            return SkillState.RUNNING  # running for one tick, then done
        return self.states.get(action, SkillState.FAILED)

    def cancel(self, action: str) -> None:
        self.states[action] = SkillState.FAILED


def test_owner_of_each_condition_follows_the_ppa_layout() -> None:
    nodes, parents = depth_first(trash_tree())
    owners = {n.feature: condition_owner(nodes, parents, i) for i, n in enumerate(nodes) if isinstance(n, Condition)}
    assert owners == {"d_trash_trashcan": "goal", "dz_trash_trashcan": "Drop", "d_hand_trash": "Move"}


def test_recovery_group_conditions_belong_to_the_action_that_needs_them() -> None:
    # Fallback(Sequence(c1, c2), PPA(Grasp)) under PPA(Carry): c1, c2 are Carry's pre-conditions
    c1, c2 = Condition("d_hand_cube", 0, 0.01), Condition("dz_table_cube", 0.09, 0.11)
    grasp = Control("ReactiveSequence", [Condition("dz_hand_cube", 0, 0.2), Action("Grasp")])
    tree = Control("ReactiveSequence", [Control("Fallback", [Control("Sequence", [c1, c2]), grasp]), Action("Carry")])
    nodes, parents = depth_first(tree)
    owners = {n.feature: condition_owner(nodes, parents, i) for i, n in enumerate(nodes) if isinstance(n, Condition)}
    assert owners == {"d_hand_cube": "Carry", "dz_table_cube": "Carry", "dz_hand_cube": "Grasp"}


def test_a_pre_condition_of_an_action_with_its_retry_belongs_to_that_action() -> None:
    # PPA(Carry) whose leaf has its retry (learning/retries.py): Fallback(Carry, Sequence(Grasp, Carry))
    held = Condition("d_hand_cube", 0, 0.01)
    retry = Control("Fallback", [Action("Carry"), Control("Sequence", [Action("Grasp"), Action("Carry")])])
    tree = Control("Fallback", [GOAL, Control("ReactiveSequence", [held, retry])])
    nodes, parents = depth_first(tree)
    owners = {n.feature: condition_owner(nodes, parents, i) for i, n in enumerate(nodes) if isinstance(n, Condition)}
    assert owners == {"d_trash_trashcan": "goal", "d_hand_cube": "Carry"}


def test_the_deepest_failing_condition_blocks_when_nothing_runs() -> None:
    tree = trash_tree()
    nodes, _ = depth_first(tree)
    # goal fails, near-can fails, holding fails (so Move cannot run): holding is the root cause
    statuses = [STATUS_FAILURE] * len(nodes)
    values = {"d_trash_trashcan": 0.4, "dz_trash_trashcan": -0.29, "d_hand_trash": 0.2}
    found = blocking_condition(tree, statuses, values)
    assert found is not None and found.owner == "Move" and found.condition == HOLDING
    assert found.text() == "blocked: Move pre d_hand_trash in [0, 0.03], is 0.2"
    # no failing condition: nothing to name
    assert blocking_condition(tree, [STATUS_SUCCESS] * len(nodes), values) is None


def test_a_restarted_action_points_at_the_condition_it_fails_to_achieve() -> None:
    tree = trash_tree()
    nodes, _ = depth_first(tree)
    index = {(type(n).__name__, getattr(n, "feature", getattr(n, "action", ""))): i for i, n in enumerate(nodes)}
    statuses = [STATUS_RUNNING] * len(nodes)
    statuses[index[("Condition", "d_trash_trashcan")]] = STATUS_FAILURE
    statuses[index[("Condition", "dz_trash_trashcan")]] = STATUS_FAILURE
    statuses[index[("Condition", "d_hand_trash")]] = STATUS_SUCCESS
    found = blocking_condition(tree, statuses, {"dz_trash_trashcan": -0.29}, restarted="Move")
    assert found is not None
    assert found.text() == "blocked: Drop pre dz_trash_trashcan in [-0.37, -0.33], is -0.29"
    assert math.isnan(blocking_condition(tree, statuses, {}, restarted="Move").value)  # type: ignore[union-attr]
    assert blocking_condition(tree, statuses, {}, restarted="Move").text().endswith("is unknown")  # type: ignore[union-attr]


def _executor(skills: Skills, **kwargs: object) -> tuple[TreeExecutor, list[float]]:
    clock = [0.0]
    executor = TreeExecutor(skills, feature_timeout_s=100.0, clock=lambda: clock[0], **kwargs)  # type: ignore[arg-type]
    executor.set_tree(trash_tree())
    return executor, clock


def test_executor_reports_blocked_after_the_stuck_timeout_and_not_before() -> None:
    executor, clock = _executor(Skills(), stuck_timeout_s=2.0)
    values = {"d_trash_trashcan": 0.4, "dz_trash_trashcan": -0.29, "d_hand_trash": 0.2}
    executor.features.update(values, 0.0)
    reports = []
    for t in (0.0, 1.0, 1.9, 2.0, 3.0):
        clock[0] = t
        reports.append(executor.tick())
    assert [r.blocked for r in reports[:3]] == ["", "", ""]
    assert reports[3].blocked == "blocked: Move pre d_hand_trash in [0, 0.03], is 0.2"
    assert reports[3].stuck_reason == "no action running for 2.0 s"
    # the hand holds the trash again: Move runs, nothing is blocked
    values = dict(values, d_hand_trash=0.01)
    executor.features.update(values, 3.0)
    clock[0] = 3.1
    report = executor.tick()
    assert report.current_action == "Move" and report.blocked == "" and report.stuck_reason == ""


def test_executor_reports_blocked_when_one_action_keeps_being_restarted() -> None:
    # Move succeeds at once but the trash never gets near the can: Move, Drop, Move, Drop, ...
    skills = Skills(instant=("Move",))
    executor, clock = _executor(skills, stuck_timeout_s=1000.0, stuck_restarts=3)
    executor.features.update({"d_trash_trashcan": 0.4, "dz_trash_trashcan": -0.29, "d_hand_trash": 0.01}, 0.0)
    blocked = []
    for tick in range(12):
        clock[0] = tick * 0.1
        blocked.append(executor.tick().blocked)
    assert skills.started.count("Move") >= 3, skills.started
    first = next(i for i, b in enumerate(blocked) if b)
    assert skills.started[:2] == ["Move", "Drop"]
    assert blocked[first] == "blocked: Drop pre dz_trash_trashcan in [-0.37, -0.33], is -0.29"
    assert all(b == blocked[first] for b in blocked[first:])


def test_success_clears_the_stuck_state() -> None:
    executor, clock = _executor(Skills(), stuck_timeout_s=1.0)
    executor.features.update({"d_trash_trashcan": 0.4, "dz_trash_trashcan": -0.29, "d_hand_trash": 0.2}, 0.0)
    clock[0] = 0.0
    executor.tick()
    clock[0] = 1.5
    assert executor.tick().blocked
    executor.features.update({"d_trash_trashcan": 0.01}, 1.5)
    clock[0] = 1.6
    report = executor.tick()
    assert report.blocked == "" and report.stuck_reason == ""


@pytest.mark.parametrize("kwargs", [{"stuck_timeout_s": 0.0}, {"stuck_restarts": -1}])
def test_bad_stuck_settings_are_refused(kwargs: dict) -> None:
    with pytest.raises(ConfigError, match="stuck"):
        TreeExecutor(Skills(), **kwargs)
