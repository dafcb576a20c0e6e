"""learning/relevance.py: the task-relevance pre-selection on hand-made demonstrations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.relevance import TaskRelevancePreselector, _spans, feature_objects

# hand, cup (picked up), tray (where the cup goes), lamp (scenery), on a line: x positions over time
NAMES = ["d_hand_cup", "dx_hand_cup", "d_hand_tray", "d_cup_tray", "d_hand_lamp", "d_cup_lamp", "d_tray_lamp",
         "dz_table_cup", "speed"]


def _demo(offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Reach the cup (x 0.3 + offset), carry it over the tray (to x 0.75, the tray at 0.8); the lamp at x 1.5."""
    hand = np.concatenate([np.linspace(0.0, 0.3 + offset, 20), np.linspace(0.3 + offset, 0.75, 20)])
    cup = np.concatenate([np.full(20, 0.3 + offset), hand[20:]])
    tray, lamp = np.full(40, 0.8), np.full(40, 1.5)
    values = np.stack([abs(cup - hand) + 0.04, cup - hand, abs(tray - hand), abs(tray - cup), abs(lamp - hand),
                       abs(lamp - cup), abs(lamp - tray), np.full(40, 0.03), np.full(40, 1.0)], axis=1)
    labels = np.array(["Reach"] * 20 + ["Carry"] * 20, dtype=object)
    return values, labels


def test_objects_touched_in_every_demonstration_are_the_task_and_the_lamp_is_scenery() -> None:
    fitted = TaskRelevancePreselector().fit([_demo(0.0), _demo(0.05), _demo(-0.04)], NAMES)
    assert fitted.task_objects_ == ["hand", "cup", "tray"]
    assert fitted.scenery_ == ["lamp"]
    assert [(i.a, i.b, i.action) for i in fitted.interactions_] == [
        ("hand", "cup", "Reach"), ("hand", "tray", "Carry"), ("cup", "tray", "Carry")]
    # every feature involving the lamp goes; an untracked pair (table) and a non-contract name stay
    assert fitted.selected_ == ["d_hand_cup", "dx_hand_cup", "d_hand_tray", "d_cup_tray", "dz_table_cup", "speed"]
    # two static objects never move relative to each other: not a moving pair
    assert ("tray", "lamp") not in fitted.moving_pairs_ and ("hand", "lamp") in fitted.moving_pairs_


def test_object_names_with_digits_read_alike_and_with_underscores_are_kept_as_unknown() -> None:
    """The names are read by the contract's one parser (data/features.py): digits are part of a name; an
    object name with ``_`` cannot be split without the object list, so its features are not judged."""
    demos = [_demo(0.0), _demo(0.05), _demo(-0.04)]
    digits = [n.replace("cup", "cup2").replace("lamp", "lamp1") for n in NAMES]
    fitted = TaskRelevancePreselector().fit(demos, digits)
    assert fitted.task_objects_ == ["hand", "cup2", "tray"] and fitted.scenery_ == ["lamp1"]
    underscores = [n.replace("lamp", "desk_lamp") for n in NAMES]
    kept = TaskRelevancePreselector().fit(demos, underscores)
    assert kept.scenery_ == [] and "d_hand_desk_lamp" in kept.selected_


def test_a_contact_in_only_some_demonstrations_does_not_count() -> None:
    near_lamp = _demo(0.0)
    near_lamp[0][:20, 4] = 0.05  # in one demonstration the hand passes by the lamp during Reach
    fitted = TaskRelevancePreselector().fit([near_lamp, _demo(0.05)], NAMES)
    assert "lamp" in fitted.scenery_


def test_without_any_contact_every_feature_is_kept() -> None:
    far = TaskRelevancePreselector(contact_radius=0.01).fit([_demo(0.0), _demo(0.05)], NAMES)
    assert far.task_objects_ == [] and far.selected_ == NAMES


def test_distances_come_from_the_components_when_d_is_not_tracked() -> None:
    values, labels = _demo(0.0)
    names = ["dx_hand_cup", "dy_hand_cup", "dz_hand_cup"]
    components = np.stack([values[:, 1], np.zeros(40), np.full(40, 0.04)], axis=1)
    fitted = TaskRelevancePreselector().fit([(components, labels), (components + 0.001, labels)], names)
    assert fitted.task_objects_ == ["hand", "cup"]


def test_names_and_bad_input() -> None:
    assert feature_objects("dz_hand_trash") == ("hand", "trash")
    assert feature_objects("speed") is None and feature_objects("d_hand") is None
    with pytest.raises(LearningError, match="expected values of shape"):
        TaskRelevancePreselector().fit([(np.zeros((3, 2)), np.array(["A"] * 3))], NAMES)
    with pytest.raises(LearningError, match="contact_radius > 0"):
        TaskRelevancePreselector(contact_radius=0).fit([_demo(0.0)], NAMES)


def test_each_action_has_the_objects_it_touches() -> None:
    fitted = TaskRelevancePreselector().fit([_demo(0.0), _demo(0.05), _demo(-0.04)], NAMES)
    assert fitted.contacts_ == {"Reach": [("hand", "cup")],
                                "Carry": [("hand", "cup"), ("hand", "tray"), ("cup", "tray")]}
    assert fitted.action_objects("Reach") == {"hand", "cup"}
    assert fitted.action_objects("Reach", following="Carry") == {"hand", "cup", "tray"}
    assert fitted.action_objects("Fly") == set()
    assert TaskRelevancePreselector(contact_radius=0.001).fit([_demo(0.0)], NAMES).action_objects("Reach") is None


STACK_NAMES = ["d_hand_c1", "d_hand_c2", "d_hand_c3", "d_c1_c2", "d_c1_c3", "d_c2_c3"]


def _stack_demo(shift: float) -> tuple[np.ndarray, np.ndarray]:
    """On a line: the hand carries cube c2 from x 0.3 onto c1 (x 0, 5 cm apart at the end), then, from where it
    retreated to (x 0.2), reaches for c3 (x 0.6 + shift) while c2 rests on c1."""
    hand = np.concatenate([np.linspace(0.3, 0.05, 20), np.linspace(0.2, 0.6 + shift, 20)])
    c1, c3 = np.zeros(40), np.full(40, 0.6 + shift)
    c2 = np.concatenate([hand[:20], np.full(20, 0.05)])
    values = np.stack([abs(hand - c1), abs(hand - c2) + 0.02, abs(hand - c3), abs(c2 - c1), abs(c3 - c1),
                       abs(c3 - c2)], axis=1)
    return values, np.array(["Carry2"] * 20 + ["Reach3"] * 20, dtype=object)


def test_a_pair_at_rest_during_an_action_is_no_contact_of_it() -> None:
    # c2 lies on c1 (5 cm apart) all through the reach for c3, but neither moves during it: the reach
    # interacts with the hand's target only, so its conditions are not kept to the stack's objects
    fitted = TaskRelevancePreselector().fit([_stack_demo(0.0), _stack_demo(0.05), _stack_demo(-0.03)], STACK_NAMES)
    assert ("c1", "c2") in fitted.contacts_["Carry2"]  # the carry brings c2 onto c1: c2 moves
    assert fitted.contacts_["Reach3"] == [("hand", "c3")]
    assert fitted.action_objects("Reach3") == {"hand", "c3"}


def test_the_default_keeps_an_actions_conditions_to_the_objects_it_touches() -> None:
    from bt_learner_ros.data.dataset import Demonstration
    from bt_learner_ros.learning.config import LearnConfig
    from bt_learner_ros.learning.pipeline import learn

    demos = [Demonstration("p", f"d{i}", np.arange(40) * 0.1, labels, NAMES, values)
             for i, (values, labels) in enumerate(_demo(o) for o in (0.0, 0.05, -0.04))]
    scoped = learn(demos, LearnConfig(threshold=5e-3))
    unscoped = learn(demos, LearnConfig(threshold=5e-3, scope_conditions=False))
    # before Reach the hand's distance to the tray is the same in every demonstration, but Reach touches only
    # the cup; its post-conditions may be about the tray too, which the Carry after it touches
    assert "d_hand_tray" in unscoped.conditions["Reach"].pre and "d_hand_tray" not in scoped.conditions["Reach"].pre
    assert "d_hand_cup" in scoped.conditions["Reach"].pre and "d_hand_tray" in scoped.conditions["Reach"].post


SUPPORT_OBJECTS = ["hand", "table", "cup", "lamp"]


def _lift_demo(x0: float) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """The hand reaches the cup's grasp pose (4 cm above its marker), the grasp lifts both by 4 cm, the carry
    takes them up and away; the table's marker (the origin) and the lamp are never near. All four pair
    components of every pair, from the marker positions (metres)."""
    n = 20
    cup0 = np.array([x0, 0.1, 0.03])
    hand = np.concatenate([np.linspace([0.0, -0.3, 0.2], cup0 + [0, 0, 0.04], n),
                           np.linspace(cup0 + [0, 0, 0.04], cup0 + [0, 0, 0.08], n),
                           np.linspace(cup0 + [0, 0, 0.08], [0.2, -0.1, 0.29], n)])
    cup = np.concatenate([np.tile(cup0, (n, 1)), hand[n:] - [0, 0, 0.04]])
    positions = {"hand": hand, "table": np.zeros((3 * n, 3)), "cup": cup, "lamp": np.tile([0.6, 0.3, 0.2], (3 * n, 1))}
    names, columns = [], []
    for i, a in enumerate(SUPPORT_OBJECTS):
        for b in SUPPORT_OBJECTS[i + 1:]:
            delta = positions[b] - positions[a]
            for kind, value in (("d", np.linalg.norm(delta, axis=1)), ("dx", delta[:, 0]), ("dy", delta[:, 1]),
                                ("dz", delta[:, 2])):
                names.append(f"{kind}_{a}_{b}")
                columns.append(value)
    labels = np.array(["Reach"] * n + ["Grasp"] * n + ["Carry"] * n, dtype=object)
    return np.stack(columns, axis=1), labels, names


def test_the_surface_a_task_object_rests_on_is_its_support_and_its_height_over_it_stays_in_f_hat() -> None:
    # the table's marker is 22-32 cm from the cup: no contact, so the table is scenery -- but the cup lies on
    # it (dz 0.03 until the grasp, then 0.07 and up): that height is what a grasp that only lifts changes.
    # The lamp stands still relative to the table (the same height information): one support, the table,
    # the first in configuration order of the two
    demos = [_lift_demo(x0) for x0 in (0.2, 0.25, 0.3)]
    names = demos[0][2]
    fitted = TaskRelevancePreselector().fit([(v, labels) for v, labels, _ in demos], names)
    assert fitted.task_objects_ == ["hand", "cup"]
    assert fitted.scenery_ == ["table", "lamp"]
    assert fitted.supports_ == {"cup": ["table"]}
    assert fitted.support_features_ == ["dz_table_cup"]
    assert "dz_table_cup" in fitted.selected_
    assert not {"d_table_cup", "dx_table_cup", "dz_cup_lamp", "d_hand_lamp"} & set(fitted.selected_)


def test_an_object_that_moves_before_the_task_object_is_picked_up_is_no_support() -> None:
    # without the table tracked the lamp is the cup's support; when it is carried past while the cup still
    # lies (its height to the cup changes by 10 cm before the reach ends) it is not
    still, moved = [], []
    for x0 in (0.2, 0.25, 0.3):
        values, labels, names = _lift_demo(x0)
        keep = [i for i, n in enumerate(names) if "table" not in n]
        still.append((values[:, keep], labels))
        values = values.copy()
        values[:20, names.index("dz_cup_lamp")] += np.linspace(0.0, 0.1, 20)
        moved.append((values[:, keep], labels))
    names = [names[i] for i in keep]
    assert TaskRelevancePreselector().fit(still, names).supports_ == {"cup": ["lamp"]}
    assert TaskRelevancePreselector().fit(moved, names).supports_ == {}


def test_an_action_without_a_moving_contact_keeps_its_contacts_at_rest() -> None:
    # after the reach the hand stays 4 cm from c3 while it closes ("Close"): nothing moves, but the action is
    # about c3 -- not about nothing. Its contacts are those at rest: the hand at c3, and c2 on c1
    demos = []
    for shift in (0.0, 0.05, -0.03):
        values, labels = _stack_demo(shift)
        values = np.concatenate([values, np.repeat(values[-1:], 10, axis=0)])
        values[-10:, 2] = 0.04
        demos.append((values, np.concatenate([labels, np.array(["Close"] * 10, dtype=object)])))
    fitted = TaskRelevancePreselector().fit(demos, STACK_NAMES)
    assert fitted.contacts_["Reach3"] == [("hand", "c3")]
    assert fitted.contacts_["Close"] == [("hand", "c3"), ("c1", "c2")]
    assert fitted.action_objects("Close") == {"hand", "c1", "c2", "c3"}


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 40), st.integers(1, 6)),
              elements=st.one_of(st.floats(-1.0, 1.0), st.just(np.nan), st.just(np.inf))))
def test_spans_are_numpys_percentiles_of_the_finite_values_of_each_column(rows: np.ndarray) -> None:
    # the one-sort spans of the motion test against np.percentile column by column (the definition)
    expected = [float(np.ptp(np.percentile(c[np.isfinite(c)], [5, 95]))) if np.isfinite(c).sum() >= 2 else 0.0
                for c in rows.T]
    assert _spans(rows) == pytest.approx(expected, abs=1e-12)
