"""learning/effects.py: an action's post-conditions fail at its start; the goal fails at the start."""

from __future__ import annotations

import numpy as np
import pytest

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.effects import (
    check_goal,
    consistent_enablers,
    effect_scores,
    ensure_effects,
    ensure_goal_effect,
    ensure_needs,
    starts_accepted,
)
from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.learning.ranges import condition_ranges

NAMES = ["d_hand_cup", "dz_table_cup", "d_hand_lamp"]


def _lift_demos(lifts=(0.030, 0.032, 0.028)) -> list[Demonstration]:
    """Reach (the hand from 0.30 m to the cup's grasp pose, 0.04 m), then Grasp: the hand closes and lifts
    the cup by ``lift`` -- its offset to the cup stays 0.04 m, its height over the table goes from 0.03 to
    0.03 + lift. ``d_hand_lamp`` changes by a different amount in every demonstration (+0.02, -0.01, +0.04):
    not consistent."""
    demos = []
    for i, lift in enumerate(lifts):
        s = np.linspace(0.0, 1.0, 20)
        hand_cup = np.concatenate([0.30 - 0.26 * s, np.full(20, 0.04)])
        table_cup = np.concatenate([np.full(20, 0.03), 0.03 + lift * s])
        lamp = np.concatenate([np.full(20, 0.5), 0.5 + (0.02, -0.01, 0.04)[i] * s])
        labels = np.array(["Reach"] * 20 + ["Grasp"] * 20, dtype=object)
        demos.append(Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels, NAMES,
                                   np.stack([hand_cup, table_cup, lamp], axis=1)))
    return demos


def test_effect_scores_rank_consistent_changes_against_their_spread():
    aligned = align_actions(_lift_demos())
    scores = effect_scores(aligned, "Grasp", NAMES, n_p=5, margin=0.005)
    # dz_table_cup: the post-phase mean (the last five of 20 samples, s = 15/19 .. 19/19, mean 17/19) minus the
    # start (the median of the first five, s = 2/19): 15/19 of each lift; their spread is below the 5 mm margin
    changes = 15 / 19 * np.array([0.030, 0.032, 0.028])
    expected = abs(changes.mean()) / max(changes.std(ddof=1), 0.005)
    assert list(scores) == ["dz_table_cup"]  # d_hand_cup does not change, d_hand_lamp not the same way
    assert scores["dz_table_cup"] == pytest.approx(expected)


def test_an_action_whose_post_conditions_held_at_its_start_gets_its_effect():
    # selection left the grasp only the hand's offset to the cup, which the reach already brought about
    aligned = align_actions(_lift_demos())
    conditions = condition_ranges(aligned, {}, {"Reach": ["d_hand_cup"], "Grasp": ["d_hand_cup"]}, n_p=5,
                                  margin=0.005, relative_margin=0.25, tolerance_interval=True, discriminate=True)
    assert starts_accepted(aligned, "Grasp", conditions["Grasp"].post, 5).all()  # the tree would skip it
    added, unseparated = ensure_effects(aligned, conditions, NAMES, n_p=5, margin=0.005, relative_margin=0.25,
                                        tolerance_interval=True)
    assert added == {"Grasp": ["dz_table_cup"]} and unseparated == {}
    low, high = conditions["Grasp"].post["dz_table_cup"]
    assert not starts_accepted(aligned, "Grasp", conditions["Grasp"].post, 5).any()
    # its range is the post-condition range the same widening gives it: from the lowest lifted value (the
    # smallest lift at s = 15/19) down by 25 % of the feature's mean value -- which stops above the highest
    # start (the largest lift's median start, at s = 2/19) but beyond half-way to it, so it is clipped
    # half-way: the maximum-margin boundary between the lifted values and the nearest "not yet lifted"
    shown_low, nearest = 0.03 + 0.028 * 15 / 19, 0.03 + 0.032 * 2 / 19
    scale = np.mean([0.03 + lift * np.arange(15, 20) / 19 for lift in (0.030, 0.032, 0.028)])
    assert shown_low - 0.25 * scale < 0.5 * (shown_low + nearest)
    assert low == pytest.approx(0.5 * (shown_low + nearest))
    assert low > nearest and high > 0.03 + 0.032
    assert "dz_table_cup" not in conditions["Reach"].post  # the reach's own post-condition already separated


def test_an_action_that_changes_nothing_consistently_is_a_one_line_error_naming_it_and_the_demonstration():
    demos = _lift_demos(lifts=(0.03, -0.02, 0.0))  # up, down, not at all: no consistent effect
    aligned = align_actions(demos)
    conditions = condition_ranges(aligned, {}, {"Reach": ["d_hand_cup"], "Grasp": ["d_hand_cup"]}, n_p=5,
                                  margin=0.005)
    with pytest.raises(LearningError) as err:
        ensure_effects(aligned, conditions, NAMES, n_p=5, margin=0.005, relative_margin=0.0,
                       tolerance_interval=False)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith("p/d0: Grasp has no consistent observable effect")
    assert "already hold at its start in p/d0" in message


def test_a_goal_that_holds_at_the_start_is_a_one_line_error_naming_the_demonstration_and_the_last_action():
    aligned = align_actions(_lift_demos())
    check_goal(aligned, [Condition("dz_table_cup", 0.05, 0.07)])  # lifted: false at every start
    with pytest.raises(LearningError) as err:
        check_goal(aligned, [Condition("d_hand_lamp", 0.45, 0.55)])
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith("p/d0: the goal already holds at the start of p/d0 (d_hand_lamp in [0.45, 0.55])")
    assert "its last action Grasp" in message


def test_the_goal_without_the_hand_gets_the_effect_that_fails_it_where_each_demonstration_starts():
    # the grasp's post-conditions: the hand at the cup (the actor's: left out of the goal) and the cup's
    # sideways offset to the table, 0.10 m before and after -- so the goal (that offset) held at every start
    demos = [Demonstration(d.participant, d.name, d.t, d.actions, [*NAMES, "dx_table_cup"],
                           np.column_stack([d.values, np.full(d.n_samples, 0.10)])) for d in _lift_demos()]
    aligned = align_actions(demos)
    conditions = condition_ranges(aligned, {}, {"Reach": ["d_hand_cup"], "Grasp": ["d_hand_cup", "dx_table_cup"]},
                                  n_p=5, margin=0.005, relative_margin=0.25, tolerance_interval=True)
    world_goal = [Condition("dx_table_cup", *conditions["Grasp"].post["dx_table_cup"])]
    with pytest.raises(LearningError):
        check_goal(aligned, world_goal)
    added = ensure_goal_effect(aligned, conditions, NAMES, n_p=5, margin=0.005, relative_margin=0.25,
                               tolerance_interval=True, actor="hand")
    assert added == {"Grasp": ["dz_table_cup"]}  # the lift: the one world feature the grasp changes the same way
    low, high = conditions["Grasp"].post["dz_table_cup"]
    check_goal(aligned, [*world_goal, Condition("dz_table_cup", low, high)])  # fails at every start now
    assert low > 0.03 + 0.005  # above the cup lying on the table, where every demonstration starts
    # the hand's relations are never what is added (they are not part of the goal)
    assert "d_hand_lamp" not in conditions["Grasp"].post


def _carry_demos() -> list[Demonstration]:
    """:func:`_lift_demos`, then Carry: the cup, held 0.04 m from the hand, rises from its lifted height to
    0.20 m over the table."""
    demos = []
    for demo, lift in zip(_lift_demos(), (0.030, 0.032, 0.028)):
        s = np.linspace(0.0, 1.0, 20)
        carry = np.stack([np.full(20, 0.04), 0.03 + lift + (0.17 - lift) * s, np.full(20, demo.values[-1, 2])], axis=1)
        labels = np.concatenate([demo.actions, np.array(["Carry"] * 20, dtype=object)])
        demos.append(Demonstration("p", demo.name, np.arange(60) * 0.1, labels, NAMES,
                                   np.concatenate([demo.values, carry])))
    return demos


def test_a_precondition_set_that_holds_where_its_enabler_starts_gets_the_enablers_effect():
    # the lift-style carry needs the cup held 4 cm from the hand -- which the reach already gave, so the
    # grasp could be skipped; the grasp's effect, the cup off the table, is what the carry needs
    aligned = align_actions(_carry_demos())
    assert consistent_enablers(aligned) == {"Grasp": "Reach", "Carry": "Grasp"}
    conditions = condition_ranges(aligned, {"Grasp": ["d_hand_cup"], "Carry": ["d_hand_cup"]},
                                  {"Reach": ["d_hand_cup"], "Grasp": ["d_hand_cup", "dz_table_cup"]}, 5, 0.005)
    added = ensure_needs(aligned, conditions, NAMES, 5, 0.005, 0.5, True, actor="hand")
    assert added == {"Carry": ["dz_table_cup"]}
    low, high = conditions["Carry"].pre["dz_table_cup"]
    # the lifted cup in (the carry starts at 0.058-0.062 m and rises), the cup on the table (0.03 m, where the grasp
    # starts) out: the range ends half-way between the two
    assert high > 0.06 and 0.04 < low < 0.05
    assert list(conditions["Carry"].pre) == ["d_hand_cup", "dz_table_cup"]
    # already failing where the grasp starts (the cup on the table): nothing to add
    assert ensure_needs(aligned, conditions, NAMES, 5, 0.005, 0.5, True, actor="hand") == {}


def test_an_action_that_follows_different_actions_has_no_enabler():
    demos = _carry_demos()
    first, second = demos[0], demos[1]
    # the second demonstration grasps without a reach first: the grasp follows nothing there
    second = Demonstration("p", second.name, second.t[20:] - second.t[20], second.actions[20:], NAMES,
                           second.values[20:])
    assert consistent_enablers(align_actions([first, second, demos[2]])) == {"Carry": "Grasp"}
