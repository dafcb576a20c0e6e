"""The tree replayed on its demonstrations: agreement with the person, skipped actions, early success,
the goal's parts in a demonstration's own order, and leaving one demonstration out."""

from __future__ import annotations

import numpy as np
import pytest
from tiny_world import demonstrations

from bt_learner_ros.bt.tree import Action, Condition, Control
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import build_from_conditions, learn
from bt_learner_ros.learning.preprocessing import align_actions, prepare
from bt_learner_ros.learning.ranges import ActionConditions
from bt_learner_ros.learning.replay import (
    in_demonstrated_order,
    leave_one_out,
    orders_differ,
    replay,
    replay_demonstration,
)

FEATURES = ["d_hand_cube", "dz_table_cube", "d_cube_target"]
TAIL = 3  # unlabelled samples after the last action


def _ramp(start: float, end: float, n: int) -> np.ndarray:
    """n samples from ``start`` towards ``end``; ``end`` is reached at the sample after the last."""
    return start + (end - start) * np.arange(n) / n


def reach_grasp_carry(lengths: tuple[int, int, int], name: str) -> Demonstration:
    """Reach the cube (the hand-cube distance 0.3 m -> 0), Grasp it (lift it 0.05 m, the hand stays at
    the cube), Carry it to the target (0.3 m -> 0); each value is reached at the first sample of the next
    action, then ``TAIL`` unlabelled samples at the goal."""
    reach, grasp, carry = lengths
    n = reach + grasp + carry + TAIL
    values = np.zeros((n, 3))
    values[:, 2] = 0.3
    values[:reach, 0] = _ramp(0.3, 0.0, reach)
    values[reach:reach + grasp, 1] = _ramp(0.0, 0.05, grasp)
    values[reach + grasp:, 1] = 0.05
    values[reach + grasp:reach + grasp + carry, 2] = _ramp(0.3, 0.0, carry)
    values[reach + grasp + carry:, 2] = 0.0
    labels = ["Reach"] * reach + ["Grasp"] * grasp + ["Carry"] * carry + [""] * TAIL
    return Demonstration("p", name, np.arange(n) / 10.0, labels, FEATURES, values)


DEMOS = [reach_grasp_carry((10, 10, 10), "d1"), reach_grasp_carry((12, 10, 11), "d2"),
         reach_grasp_carry((10, 13, 12), "d3")]
AT_CUBE = (0.0, 0.02)
LIFTED = (0.049, 0.06)
AT_TARGET = (0.0, 0.02)


def _built(demos: list[Demonstration], conditions: dict[str, ActionConditions]):  # noqa: ANN202
    result = build_from_conditions(align_actions(demos), conditions, LearnConfig())
    assert result.built, result.reason
    return result


def test_a_tree_whose_conditions_discriminate_picks_the_persons_action_at_every_sample() -> None:
    conditions = {
        "Reach": ActionConditions("Reach", {}, {"d_hand_cube": AT_CUBE}),
        "Grasp": ActionConditions("Grasp", {"d_hand_cube": AT_CUBE}, {"dz_table_cube": LIFTED}),
        "Carry": ActionConditions("Carry", {"d_hand_cube": AT_CUBE, "dz_table_cube": LIFTED},
                                  {"d_cube_target": AT_TARGET}),
    }
    result = _built(DEMOS, conditions)
    assert result.replay is not None
    assert result.replay.agreement() == {"Reach": 1.0, "Grasp": 1.0, "Carry": 1.0}
    assert result.replay.counts() == {"Reach": (32, 32), "Grasp": (33, 33), "Carry": (33, 33)}
    assert result.replay.skipped() == [] and result.replay.early_success() == []
    assert result.replay.passes()
    first = result.replay.demonstrations[0]
    assert list(first.tree[:30]) == ["Reach"] * 10 + ["Grasp"] * 10 + ["Carry"] * 10
    assert list(first.root[30:]) == ["SUCCESS"] * TAIL and "SUCCESS" not in set(first.root[:30])
    summary = result.report()["replay"]
    assert summary["agreement"] == {"Reach": 1.0, "Grasp": 1.0, "Carry": 1.0}
    assert summary["skipped"] == [] and summary["leave_one_out"] is None  # learn() does not leave one out


def test_a_grasp_whose_post_condition_holds_before_it_is_skipped() -> None:
    """The issue's case: "lifted" widened until it also covers "lying on the table", so the carry's
    pre-condition holds before the grasp and the tree goes from the reach straight to the carry."""
    lifted_or_on_the_table = (-0.01, 0.06)
    conditions = {
        "Reach": ActionConditions("Reach", {}, {"d_hand_cube": AT_CUBE}),
        "Grasp": ActionConditions("Grasp", {"d_hand_cube": AT_CUBE}, {"dz_table_cube": lifted_or_on_the_table}),
        "Carry": ActionConditions("Carry", {"d_hand_cube": AT_CUBE, "dz_table_cube": lifted_or_on_the_table},
                                  {"d_cube_target": AT_TARGET}),
    }
    replayed = _built(DEMOS, conditions).replay
    assert replayed is not None
    assert replayed.skipped() == [("p/d1", "Grasp", 1.0), ("p/d2", "Grasp", 1.2), ("p/d3", "Grasp", 1.0)]
    # the carry starts when the reach ends, and runs through the person's grasp until the carry ends
    assert replayed.agreement() == {"Reach": 1.0, "Grasp": 0.0, "Carry": 1.0}
    assert list(replayed.demonstrations[0].tree[:30]) == ["Reach"] * 10 + ["Carry"] * 20
    assert not replayed.passes()
    assert replayed.summary()["skipped"][0] == {"demonstration": "p/d1", "action": "Grasp", "t": 1.0}
    table = "\n".join(replayed.table())
    assert "Grasp" in table and "0.000" in table and "3 of 3 demonstrations" in table


def test_a_goal_that_holds_from_the_start_is_an_early_success() -> None:
    """(Learning refuses such a goal; a tree edited by hand can still have one.)"""
    on_table_or_lifted = Condition("dz_table_cube", 0.0, 0.06)
    tree = Control("ReactiveFallback", [on_table_or_lifted, Control("ReactiveSequence", [
        Control("ReactiveFallback", [Condition("d_hand_cube", *AT_CUBE), Action("Reach")]), Action("Carry")])])
    replayed = replay(tree, prepare(DEMOS), FEATURES, ["Reach", "Grasp", "Carry"])
    assert replayed.early_success() == [("p/d1", 20, 0.0), ("p/d2", 22, 0.0), ("p/d3", 23, 0.0)]
    assert {action for _, action, _ in replayed.skipped()} == {"Reach", "Grasp", "Carry"}
    assert replayed.agreement() == {"Reach": 0.0, "Grasp": 0.0, "Carry": 0.0}


def _two_goals(order: tuple[str, str], name: str) -> Demonstration:
    """A brings ``ga`` from 1 to 0, B brings ``gb`` from 1 to 0, in ``order``; 10 samples each."""
    values = np.ones((20 + TAIL, 2))
    labels: list[str] = []
    for k, action in enumerate(order):
        column = 0 if action == "A" else 1
        values[10 * k:10 * k + 10, column] = _ramp(1.0, 0.0, 10)
        values[10 * k + 10:, column] = 0.0
        labels += [action] * 10
    return Demonstration("p", name, np.arange(20 + TAIL) / 10.0, labels + [""] * TAIL, ["ga", "gb"], values)


def test_a_demonstration_in_another_order_is_replayed_with_the_goals_parts_in_its_order() -> None:
    demos = [_two_goals(("A", "B"), "ab1"), _two_goals(("B", "A"), "ba1"), _two_goals(("A", "B"), "ab2"),
             _two_goals(("B", "A"), "ba2")]
    assert orders_differ([["A", "B"], ["B", "A"]]) and not orders_differ([["A", "B"], ["B"]])
    done = (-0.01, 0.01)
    tree = Control("ReactiveSequence", [Control("ReactiveFallback", [Condition("ga", *done), Action("A")]),
                                        Control("ReactiveFallback", [Condition("gb", *done), Action("B")])])
    prepared = prepare(demos)
    # as the executor would run it: A first, whatever the person does
    plain = replay_demonstration(tree, prepared[1], ["ga", "gb"])
    # (A, started during the person's B, runs until the person's A ends)
    assert plain.agreement_counts() == {"B": (0, 10), "A": (10, 10)} and plain.skipped() == [("B", 0.0)]
    reordered = in_demonstrated_order(tree, prepared[1], ["ga", "gb"])
    assert [child.children[1].action for child in reordered.children] == ["B", "A"]
    assert in_demonstrated_order(tree, prepared[0], ["ga", "gb"]) is tree
    replayed = replay(tree, prepared, ["ga", "gb"], ["A", "B"])
    assert replayed.goal_order_followed and replayed.summary()["goal_order_followed"]
    assert replayed.agreement() == {"A": 1.0, "B": 1.0} and replayed.skipped() == []


def test_a_goal_part_is_replayed_where_the_person_ran_its_achiever_even_if_the_end_lies_outside_its_range() -> None:
    # B first, then A; B's object comes to rest 8 mm beyond the edge of its goal range (learned from other
    # demonstrations; beyond the 5 mm noise margin): the person still ran B first, so B's part goes first
    done = (-0.01, 0.01)
    tree = Control("ReactiveSequence", [Control("ReactiveFallback", [Condition("ga", *done), Action("A")]),
                                        Control("ReactiveFallback", [Condition("gb", *done), Action("B")])])
    demo = _two_goals(("B", "A"), "ba")
    demo.values[10:, 1] = 0.018
    reordered = in_demonstrated_order(tree, prepare([demo])[0], ["ga", "gb"])
    assert [child.children[1].action for child in reordered.children] == ["B", "A"]


def test_a_goal_part_whose_achiever_is_not_shown_that_strays_within_the_noise_margin_keeps_its_order() -> None:
    # parts whose actions the demonstration does not show are keyed by their conditions. B first, then A; at
    # the second-last sample B's value strays 4 mm over its range's edge (noise, within the 5 mm margin): B
    # was still achieved first. 8 mm over (beyond the margin) is B undone and redone last.
    done = (-0.01, 0.01)
    tree = Control("ReactiveSequence", [Control("ReactiveFallback", [Condition("ga", *done), Action("Other-A")]),
                                        Control("ReactiveFallback", [Condition("gb", *done), Action("Other-B")])])
    for stray, first in ((0.014, "Other-B"), (0.018, "Other-A")):
        demo = _two_goals(("B", "A"), "ba")
        demo.values[-2, 1] = stray
        reordered = in_demonstrated_order(tree, prepare([demo])[0], ["ga", "gb"])
        assert [child.children[1].action for child in reordered.children][0] == first, stray


def test_leave_one_out_replays_each_demonstration_on_the_tree_learned_without_it() -> None:
    demos = demonstrations(3, seed=0)
    config = LearnConfig()
    replayed = leave_one_out(demos, config)
    assert replayed is not None and replayed.leave_one_out
    assert [r.demonstration for r in replayed.demonstrations] == [d.label for d in demos]
    assert replayed.actions == ["Reach", "Lift", "Carry", "Place", "Release"]
    assert replayed.not_built() == [] and replayed.skipped() == []
    assert replayed.worst_agreement() >= 0.9, replayed.agreement()
    assert leave_one_out(demos[:2], config) is None  # two demonstrations: nothing to leave out


def test_a_fold_that_cannot_be_learned_replays_no_tree_and_says_why() -> None:
    demos = demonstrations(3, seed=0)
    third = demos[2]
    labels = np.where(third.actions == "Reach", "", third.actions).astype(object)  # starts at the lift
    demos[2] = Demonstration(third.participant, third.name, third.t, labels, third.feature_names, third.values)
    replayed = leave_one_out(demos, LearnConfig())
    assert replayed is not None
    failed = dict(replayed.not_built())
    assert set(failed) == {demos[0].label, demos[1].label}  # each leaves one Reach
    assert all("Reach" in reason for reason in failed.values()), failed
    skipped = {(d, a) for d, a, _ in replayed.skipped()}
    assert {(demos[0].label, a) for a in ["Reach", "Lift", "Carry", "Place", "Release"]} <= skipped
    assert not replayed.passes()
    assert replayed.summary()["not_built"][0]["demonstration"] == demos[0].label


def test_learn_replays_the_tree_on_its_demonstrations() -> None:
    result = learn(demonstrations(6, seed=0))
    assert result.built and result.replay is not None
    assert [r.demonstration for r in result.replay.demonstrations] == [f"p01/demo{i}" for i in range(6)]
    assert result.replay.skipped() == [] and result.replay.worst_agreement() >= 0.9
    assert result.report()["replay"]["samples"] == {a: t for a, (_, t) in result.replay.counts().items()}
    assert learn(demonstrations(6, seed=0), replay=False).replay is None


@pytest.mark.parametrize("task", ["stacking", "tidy"])
def test_leaving_out_the_ticks_whose_outcome_is_known_changes_nothing(task: str) -> None:
    from bt_learner_ros.simulation.demonstrations import simulate_demonstration
    from bt_learner_ros.simulation.tasks import get_task

    definition = get_task(task)
    demos = [simulate_demonstration(definition, 0, k, 0) for k in range(4)]
    result = learn(demos, replay=False)
    assert result.tree is not None, result.reason
    aligned = align_actions(demos)
    for demo in aligned.demos:
        tree = in_demonstrated_order(result.tree, demo, aligned.feature_names)
        fast = replay_demonstration(tree, demo, aligned.feature_names)
        every = replay_demonstration(tree, demo, aligned.feature_names, every_sample=True)
        assert list(fast.tree) == list(every.tree) and list(fast.root) == list(every.root)


def test_a_rerun_of_an_action_the_person_finished_lasts_as_long_as_the_persons_then_the_tree_goes_on() -> None:
    # the reach's condition never holds, so the tree runs the reach again after the person's reach ended
    # (sample 10); the person never reaches again: the re-run lasts the reach's 10 samples, then the carry
    # starts, and the reactive root re-runs the reach at the next tick
    tree = Control("ReactiveSequence", [Control("Fallback", [Condition("dz_table_cube", 0.1, 0.2), Action("Reach")]),
                                        Action("Carry")])
    demo = prepare([DEMOS[0]])[0]  # reach 0-9, grasp 10-19, carry 20-29, 3 unlabelled samples
    expected = ["Reach"] * 10 + ["Carry"] + ["Reach"] * 10 + ["Carry"] + ["Reach"] * 10 + ["Carry"]
    for every_sample in (False, True):
        replayed = replay_demonstration(tree, demo, FEATURES, every_sample=every_sample)
        assert list(replayed.tree) == expected
    counts = replayed.agreement_counts()
    assert counts["Reach"] == (10, 10) and counts["Carry"] == (1, 10) and counts["Grasp"] == (0, 10)
    assert [action for action, _ in replayed.skipped()] == ["Grasp"]  # the carry ran; the grasp never did
