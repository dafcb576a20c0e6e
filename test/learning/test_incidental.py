"""learning/incidental.py: where the hand happened to start from is no pre-condition (hand-made demonstrations)."""

from __future__ import annotations

import numpy as np

from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.learning.incidental import drop_incidental_preconditions
from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.learning.ranges import ActionConditions
from bt_learner_ros.learning.relevance import TaskRelevancePreselector

NAMES = ["d_hand_a", "d_hand_b", "d_a_b"]


def _demo(k: int, shift: float, start: float = 0.3, stop: float = 0.02) -> Demonstration:
    """On a line: the hand (from x ``start``) touches a (x 0), then reaches to ``stop`` from b (x 0.6 + shift);
    a and b never move. During ``Touch-A`` the hand's distance to b grows from 0.3 to 0.6: "far from b" holds
    when ``Reach-B`` starts only because touching a took the hand there."""
    b = 0.6 + shift
    hand = np.concatenate([np.linspace(start, 0.02, 30), np.linspace(0.02, b - stop, 30)])
    values = np.stack([np.abs(hand), np.abs(b - hand), np.full(60, b)], axis=1)
    labels = np.array(["Touch-A"] * 30 + ["Reach-B"] * 30, dtype=object)
    return Demonstration("p", f"d{k}", np.arange(60) / 30.0, labels, NAMES, values)


def _setup(starts: tuple[float, ...] = (0.3, 0.3, 0.3), stop: float = 0.02) -> tuple:
    demos = [_demo(k, s, x, stop) for k, (s, x) in enumerate(zip((0.0, 0.03, -0.02), starts))]
    recorded = align_actions(demos)
    relevance = TaskRelevancePreselector().fit([(d.values, d.actions) for d in demos], NAMES)
    return recorded, relevance


def test_a_start_that_an_action_on_another_object_left_is_dropped_and_one_it_relies_on_is_kept() -> None:
    recorded, relevance = _setup()
    assert relevance.action_objects("Touch-A") == {"hand", "a"}  # touching a never comes near b
    conditions = {
        "Touch-A": ActionConditions("Touch-A", pre={}, post={"d_hand_a": (0.0, 0.05)}),
        # far from b (made true by Touch-A, which never touches b; Reach-B ends near b: rule 2 holds) and at a
        # (made true by Touch-A, which touches a)
        "Reach-B": ActionConditions("Reach-B", pre={"d_hand_b": (0.45, 0.75), "d_hand_a": (0.0, 0.06)},
                                    post={"d_hand_b": (0.0, 0.06)}),
    }
    removed = drop_incidental_preconditions(recorded, conditions, relevance, "hand")
    assert removed == {"Reach-B": ["d_hand_b"]}
    assert list(conditions["Reach-B"].pre) == ["d_hand_a"]


def test_a_start_the_action_keeps_in_range_is_kept_and_without_an_actor_nothing_goes() -> None:
    def conditions() -> dict[str, ActionConditions]:
        return {"Touch-A": ActionConditions("Touch-A"),
                "Reach-B": ActionConditions("Reach-B", pre={"d_hand_b": (0.45, 0.75)}, post={"d_hand_b": (0.0, 0.06)})}

    # rule 2: every demonstration ends Reach-B 0.5 from b, inside the start range -- it relies on it (its
    # post-condition range says otherwise: the demonstrated end values decide)
    recorded, relevance = _setup(stop=0.5)
    kept = conditions()
    assert drop_incidental_preconditions(recorded, kept, relevance, "hand") == {}
    assert "d_hand_b" in kept["Reach-B"].pre
    recorded, relevance = _setup()
    assert drop_incidental_preconditions(recorded, conditions(), relevance, "") == {}


def test_a_start_held_from_the_beginning_in_some_demonstrations_is_incidental_in_all_it_is_the_scenes() -> None:
    def conditions() -> dict[str, ActionConditions]:
        return {"Touch-A": ActionConditions("Touch-A", post={"d_hand_a": (0.0, 0.05)}),
                "Reach-B": ActionConditions("Reach-B", pre={"d_hand_b": (0.45, 0.75)}, post={"d_hand_b": (0.0, 0.06)})}

    # the hand starts 0.5 from b in the first demonstration (far from b from the start), 0.3 in the others
    recorded, relevance = _setup(starts=(0.1, 0.3, 0.3))
    assert drop_incidental_preconditions(recorded, conditions(), relevance, "hand") == {"Reach-B": ["d_hand_b"]}
    # far from b from the start in every demonstration: left to the scene-condition rule
    recorded, relevance = _setup(starts=(0.1, 0.12, 0.08))
    assert drop_incidental_preconditions(recorded, conditions(), relevance, "hand") == {}


PICK_NAMES = ["d_hand_cup", "d_hand_table", "d_table_cup", "dz_table_cup"]


def _pick(k: int, shift: float) -> Demonstration:
    """On a line, in x and z: the table's marker at 0, the cup at x 0.08 + ``shift`` on the table. Reach (the
    hand from x 0.5 to 2 cm over the cup), Grasp (hand and cup rise 3 cm), Carry (both to x 0.5)."""
    cup_x = 0.08 + shift
    hand_x = np.concatenate([np.linspace(0.5, cup_x, 30), np.full(20, cup_x), np.linspace(cup_x, 0.5, 30)])
    cup_z = np.concatenate([np.zeros(30), np.linspace(0.0, 0.03, 20), np.full(30, 0.03)])
    cup = np.stack([np.concatenate([np.full(50, cup_x), hand_x[50:]]), cup_z], axis=1)
    hand = np.stack([hand_x, cup_z + 0.02], axis=1)
    values = np.stack([np.linalg.norm(hand - cup, axis=1), np.linalg.norm(hand, axis=1), np.linalg.norm(cup, axis=1),
                       cup[:, 1]], axis=1)
    labels = np.array(["Reach"] * 30 + ["Grasp"] * 20 + ["Carry"] * 30, dtype=object)
    return Demonstration("p", f"d{k}", np.arange(80) / 30.0, labels, PICK_NAMES, values)


def test_a_relation_to_the_scene_through_the_object_at_hand_is_dropped_and_one_through_a_held_object_kept() -> None:
    demos = [_pick(k, s) for k, s in enumerate((0.0, 0.01, -0.01))]
    recorded = align_actions(demos)
    relevance = TaskRelevancePreselector().fit([(d.values, d.actions) for d in demos], PICK_NAMES)
    assert "table" in relevance.action_objects("Reach")  # the hand at the cup is 8 cm from the table's marker
    conditions = {
        "Reach": ActionConditions("Reach", post={"d_hand_cup": (0.0, 0.03)}),
        # rules 1 and 2 keep "the hand 6-12 cm from the table's marker": made true by the reach, which comes near
        # that marker, and the grasp's 3 cm lift leaves it in range. It is the hand at the cup, with the cup
        # where the scene put it from the marker (unmoved since the start): rule 3
        "Grasp": ActionConditions("Grasp", pre={"d_hand_cup": (0.0, 0.03), "d_hand_table": (0.06, 0.12)},
                                  post={"dz_table_cup": (0.02, 0.04)}),
        # at the carry's start the cup has left the table by 3 cm (more than twice the margin): not the scene's
        "Carry": ActionConditions("Carry", pre={"d_hand_cup": (0.0, 0.03), "d_hand_table": (0.06, 0.14)},
                                  post={"d_hand_table": (0.45, 0.55)}),
    }
    removed = drop_incidental_preconditions(recorded, conditions, relevance, "hand")
    assert removed == {"Grasp": ["d_hand_table"]}
    assert list(conditions["Carry"].pre) == ["d_hand_cup", "d_hand_table"]
