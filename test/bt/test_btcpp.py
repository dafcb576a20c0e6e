"""The exported XML loads and runs to SUCCESS in the real BehaviorTree.CPP engine (behaviortreepy).

behaviortreepy cannot declare ports for simple nodes, so the test rewrites every ``FeatureInRange``
leaf to an ID of its own (``Condition_<k>``, a registered condition reading the world) and every
``RunAction`` to ``Action_<label>`` (a registered stateful action driving the world's skill). The
control structure -- what the test is about -- is the exported one, untouched.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
from tiny_world import PickPlaceWorld, demonstrations

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.tree import ACTION_TAG, CONDITION_TAG, Condition, to_xml
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn

bt = pytest.importorskip("behaviortreepy")


def _load(xml_text: str, world: PickPlaceWorld):
    """A behaviortreepy tree for the exported XML, its leaves bound to ``world``."""
    root = ET.fromstring(xml_text)
    assert root.get("BTCPP_format") == "4" and root.find("TreeNodesModel") is not None
    root.remove(root.find("TreeNodesModel"))
    factory = bt.BehaviorTreeFactory()
    conditions: list[Condition] = []
    actions: set[str] = set()
    for element in root.iter():
        if element.tag == CONDITION_TAG:
            condition = Condition(element.get("feature"), float(element.get("min")), float(element.get("max")))
            element.tag = f"Condition_{len(conditions)}"
            element.attrib.clear()
            conditions.append(condition)

            def check(node, condition=condition):
                ok = condition.holds(world.feature(condition.feature))
                return bt.NodeStatus.SUCCESS if ok else bt.NodeStatus.FAILURE

            factory.register_simple_condition(element.tag, check)
        elif element.tag == ACTION_TAG:
            label = element.get("action")
            element.tag = f"Action_{label}"
            element.attrib.clear()
            if label in actions:
                continue
            actions.add(label)

            def on_start(node, label=label):
                world.start(label)
                return bt.NodeStatus.RUNNING

            def on_running(node, label=label):
                state = world.poll(label)
                if state is SkillState.RUNNING:
                    return bt.NodeStatus.RUNNING
                return bt.NodeStatus.SUCCESS if state is SkillState.SUCCEEDED else bt.NodeStatus.FAILURE

            def on_halted(node, label=label):
                world.cancel(label)

            factory.register_simple_stateful_action(element.tag, on_start, on_running, on_halted)
    return factory.create_tree_from_text(ET.tostring(root, encoding="unicode")), len(conditions)


def _tick_to_success(tree, world: PickPlaceWorld, max_ticks: int = 2000) -> int:
    for tick in range(1, max_ticks + 1):
        status = tree.tick_exactly_once()
        if status == bt.NodeStatus.SUCCESS and world.goal_reached():
            return tick
        world.step()
    return max_ticks


@pytest.mark.parametrize("selector", ["vad", "baseline"])
def test_exported_tree_runs_to_success_in_behaviortree_cpp(selector):
    demos = demonstrations(6, seed=0)
    result = learn(demos, LearnConfig(selector=selector,
                                      baseline_features=["d_hand_cube", "dz_table_cube", "dx_cube_target"]))
    assert result.built, result.reason
    world = PickPlaceWorld()
    tree, n_conditions = _load(to_xml(result.tree), world)
    assert n_conditions > 0
    assert _tick_to_success(tree, world) < 2000
    assert world.starts == {a: 1 for a in result.actions}
    # perturbed: the cube is back on the table; the same engine tree reaches the goal again
    world.cube_x, world.cube_z, world.holding = 0.05, 0.0, False
    assert _tick_to_success(tree, world) < 2000
    assert world.starts == {a: 2 for a in result.actions}
