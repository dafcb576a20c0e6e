"""Demonstrations in different orders, of a subset, and without a common goal (issue 12, part 3).

A constructed two-switch task: ``Set-A`` moves feature ``a`` from 0 to 1, ``Set-B`` moves ``b`` from 0
to 1, independently; the goal is both at 1. Half of the demonstrations set A first, half B first.
"""

from __future__ import annotations

import numpy as np
import pytest

from bt_learner_ros.bt import behaviours
from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn
from bt_learner_ros.learning.preprocessing import align_actions, demonstrated_order, prepare

NAMES = ["a", "b", "noise", "lift"]
STEPS = 20


def _demo(name: str, order: list[str], rng: np.random.Generator, start: dict[str, float] | None = None,
          noise: float = 0.004) -> Demonstration:
    state = {"a": 0.0, "b": 0.0, **(start or {})}
    rows, labels = [], []
    for action in order:
        feature = action[-1].lower()
        ramp = np.linspace(state[feature], 1.0, STEPS)
        for k, value in enumerate(ramp):
            state[feature] = float(value)
            lift = 0.5 * np.sin(np.pi * k / (STEPS - 1))  # 0 between actions, up while either runs
            rows.append([state["a"], state["b"], rng.uniform(0.0, 1.0), lift])
            labels.append(action)
    values = np.asarray(rows)
    values[:, [0, 1, 3]] += rng.normal(0.0, noise, (len(rows), 3))
    t = np.arange(len(rows)) * 0.1
    return Demonstration("p01", name, t, np.asarray(labels, dtype=object), list(NAMES), values)


def _mixed(n: int = 6, seed: int = 0) -> list[Demonstration]:
    rng = np.random.default_rng(seed)
    orders = [["Set-A", "Set-B"], ["Set-B", "Set-A"]]
    return [_demo(f"demo{i + 1}", orders[i % 2], rng) for i in range(n)]


class SwitchWorld:
    """Two switches; a running ``Set-X`` moves ``x`` up by 0.25 per step to 1 (SkillRunner protocol)."""

    def __init__(self, a: float = 0.0, b: float = 0.0) -> None:
        self.state = {"a": a, "b": b, "noise": 0.5, "lift": 0.0}
        self.running: str | None = None
        self.history: list[str] = []

    def feature(self, name: str) -> float:
        return self.state[name]

    def start(self, action: str) -> None:
        self.running = action
        self.history.append(action)

    def poll(self, action: str) -> SkillState:
        if self.running != action:
            return SkillState.FAILED
        feature = action[-1].lower()
        return SkillState.SUCCEEDED if self.state[feature] >= 1.0 else SkillState.RUNNING

    def cancel(self, action: str) -> None:
        if self.running == action:
            self.running = None

    def step(self) -> None:
        if self.running is not None:
            feature = self.running[-1].lower()
            self.state[feature] = min(1.0, self.state[feature] + 0.25)


def _run(tree, world: SwitchWorld, ticks: int = 100) -> bool:  # noqa: ANN001
    root = behaviours.build(tree, world.feature, world)
    for _ in range(ticks):
        root.tick_once()
        if root.status.name == "SUCCESS":
            return True
        world.step()
    return False


def test_mixed_orders_learn_a_tree_that_reaches_the_goal_from_any_start():
    demos = _mixed()
    result = learn(demos, LearnConfig(preselect="none"))
    assert result.built, result.reason
    assert result.actions == ["Set-A", "Set-B"]  # the first demonstration's order
    # each action's conditions from all its instances: its own switch, not the other one (0 or 1)
    assert "a" in result.conditions["Set-A"].post and "b" in result.conditions["Set-B"].post
    assert "b" not in result.conditions["Set-A"].pre and "a" not in result.conditions["Set-B"].pre
    # the goal: what holds at the end of every demonstration, whichever action ended it
    goal = {g.feature: (g.min, g.max) for g in result.goal}
    assert set(goal) == {"a", "b"} and all(lo < 1.0 < hi for lo, hi in goal.values())
    for start, runs in (((0.0, 0.0), ["Set-A", "Set-B"]), ((1.0, 0.0), ["Set-B"]), ((0.0, 1.0), ["Set-A"])):
        world = SwitchWorld(*start)
        assert _run(result.tree, world), start
        assert sorted(world.history) == runs, start  # each needed action once, in either order


def test_a_subset_of_the_actions_works_when_a_step_is_already_done():
    rng = np.random.default_rng(3)
    demos = _mixed(4) + [_demo("demo5", ["Set-B"], rng, start={"a": 1.0})]
    prepared = prepare(demos)
    assert demonstrated_order(prepared) == ["Set-A", "Set-B"]
    aligned = align_actions(demos, min_instances=2)
    assert [len(aligned.aligned[a].instances) for a in aligned.actions] == [4, 5]
    # the initial state is the task's (demonstrations of every action), not the subset's a = 1
    assert abs(aligned.initial_values()[0]) < 0.02
    result = learn(demos, LearnConfig(preselect="none"))
    assert result.built, result.reason
    assert {g.feature for g in result.goal} == {"a", "b"}
    world = SwitchWorld(0.0, 0.0)
    assert _run(result.tree, world) and world.history == ["Set-A", "Set-B"]


def test_a_common_order_of_subsets_is_found():
    rng = np.random.default_rng(4)
    demos = [_demo("d1", ["Set-A", "Set-B"], rng), _demo("d2", ["Set-B"], rng, start={"a": 1.0})]
    assert demonstrated_order(prepare(demos)) == ["Set-A", "Set-B"]
    demos = [_demo("d1", ["Set-B"], rng, start={"a": 1.0}), _demo("d2", ["Set-A", "Set-B"], rng)]
    assert demonstrated_order(prepare(demos)) == ["Set-A", "Set-B"]  # consistent with both, not appearance


def test_an_action_shown_once_is_a_one_line_error_naming_it():
    rng = np.random.default_rng(5)
    demos = [_demo("d1", ["Set-B"], rng, start={"a": 1.0}), _demo("d2", ["Set-B"], rng, start={"a": 1.0}),
             _demo("d3", ["Set-A", "Set-B"], rng)]
    once = r"^p01/d3: action Set-A has 1 instance\(s\) \(in p01/d3\).* at least 2"
    with pytest.raises(LearningError, match=once) as err:
        learn(demos, LearnConfig(preselect="none"))
    assert "\n" not in str(err.value)
    # the baseline does not compare instances
    assert align_actions(demos).actions == ["Set-A", "Set-B"]


def test_demonstrations_without_a_common_goal_name_the_demonstration_and_the_action():
    rng = np.random.default_rng(6)
    demos = _mixed(4) + [_demo("demo5", ["Set-A"], rng), _demo("demo6", ["Set-A"], rng)]
    with pytest.raises(LearningError) as err:
        learn(demos, LearnConfig(preselect="none"))
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith("p01/demo5: the demonstrations do not end in a common goal: p01/demo5 ends with Set-A")
    assert "without the effect of Set-B (the last action of p01/demo1): b in [" in message


def test_a_condition_made_true_by_whichever_action_came_last_is_left_out():
    """``lift`` is back at 0 after either action (like two resting objects' height difference): a
    post-condition of both, but at the end of a demonstration it was made true by the last action, Set-A
    or Set-B depending on the order -- an artefact of the order, neither goal nor pre-condition."""
    result = learn(_mixed(), LearnConfig(preselect="none"))
    assert result.built, result.reason
    assert "lift" in result.conditions["Set-A"].post and "lift" in result.conditions["Set-B"].post
    assert "lift" in result.conditions["Set-B"].pre
    assert "lift" not in {g.feature for g in result.goal}
    assert "lift" in result.order_dependent["Set-B"]
    assert ("Set-B", "pre", "lift") not in result.in_tree
    # in one order it is a plain condition: Set-A makes it true before Set-B, and the goal has it
    rng = np.random.default_rng(7)
    fixed = learn([_demo(f"d{i}", ["Set-A", "Set-B"], rng) for i in range(6)], LearnConfig(preselect="none"))
    assert "lift" in {g.feature for g in fixed.goal} and fixed.order_dependent["Set-B"] == []
