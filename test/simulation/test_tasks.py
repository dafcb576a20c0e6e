"""Task definitions: the paper's feature and condition counts, the skills' geometry, what lies below."""

from __future__ import annotations

import numpy as np
import pytest

from bt_learner_ros.data.features import pair_feature_names
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.tasks import (
    GRASP_HEIGHT,
    GRASP_LIFT,
    GRASP_HEIGHT_TOLERANCE,
    PREGRASP_HEIGHT,
    TASK_NAMES,
    get_task,
    minimum_jerk,
    reach_path,
    skill_style_of,
)
from bt_learner_ros.simulation.world import LIFTED


@pytest.mark.parametrize("name, n_features, n_conditions, participants, demos",
                         [("trash", 67, 13, 19, 3), ("stacking", 97, 44, 10, 6), ("tidy", 117, 26, 10, 4)])
def test_tasks_have_the_papers_counts(name: str, n_features: int, n_conditions: int, participants: int,
                                      demos: int) -> None:
    task = get_task(name)
    assert len(task.feature_names) == n_features
    assert len(set(task.feature_names)) == n_features
    assert set(task.feature_names) <= set(pair_feature_names(task.object_names))
    assert len(task.necessary_conditions) == n_conditions
    assert len(set(task.necessary_conditions)) == n_conditions
    assert (task.participants, task.demos) == (participants, demos)
    assert {c.feature for c in task.necessary_conditions} <= set(task.feature_names)
    assert {c.action for c in task.necessary_conditions} == set(task.action_names)
    assert set(task.baseline_features) <= set(task.feature_names)
    assert task.object_names[0] == "hand"


def test_trash_baseline_uses_seven_features_like_ilbert() -> None:
    assert len(get_task("trash").baseline_features) == 7


def test_action_names_are_the_papers_style() -> None:
    assert get_task("trash").action_names == ["Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan", "Drop-Trash"]
    assert get_task("stacking").action_names[:4] == ["Move-to-Cube2", "Grasp-Cube2", "Move-Cube2-to-Cube1",
                                                      "Place-Cube2"]


def test_static_pairs_keep_only_their_distance() -> None:
    trash = get_task("trash")
    assert "d_mug_box" in trash.feature_names and "dx_mug_box" not in trash.feature_names
    assert "dz_trash_trashcan" in trash.feature_names
    stacking = get_task("stacking")
    assert "dz_table_mug" in stacking.feature_names and "dz_mug_box" not in stacking.feature_names


def test_unknown_task_lists_the_known_ones() -> None:
    with pytest.raises(ConfigError, match="expected one of trash, stacking, tidy"):
        get_task("cooking")
    assert TASK_NAMES == ("trash", "stacking", "tidy")


def test_tidy_is_two_trash_tasks_in_either_order() -> None:
    tidy = get_task("tidy")
    assert tidy.action_names[:4] == ["Move-to-Paper", "Grasp-Paper", "Move-Paper-to-Trashcan", "Drop-Paper"]
    assert tidy.action_names[4:] == ["Move-to-Cup", "Grasp-Cup", "Move-Cup-to-Bin", "Drop-Cup"]
    assert tidy.demonstrated_orders == (tuple(tidy.action_names), tuple(tidy.action_names[4:] + tidy.action_names[:4]))
    assert tidy.distractors == ["mug", "box", "book", "lamp"]
    assert len(tidy.baseline_features) == 14 and "d_hand_bin" in tidy.baseline_features
    assert tidy.task_spec().extra["orders"][1][0] == "Move-to-Cup"
    assert get_task("trash").demonstrated_orders == (tuple(get_task("trash").action_names),)


def test_task_spec_carries_baseline_features_and_conditions() -> None:
    spec = get_task("trash").task_spec()
    assert spec.extra["baseline_features"] == list(get_task("trash").baseline_features)
    assert len(spec.necessary_conditions) == 13


def test_minimum_jerk_profile_starts_and_ends_at_rest() -> None:
    s = np.linspace(0, 1, 101)
    profile = minimum_jerk(s)
    assert profile[0] == 0.0 and profile[-1] == pytest.approx(1.0)
    assert np.all(np.diff(profile) >= 0)
    velocity = np.gradient(profile, s)
    assert velocity[0] == pytest.approx(0.0, abs=1e-3) and velocity[-1] == pytest.approx(0.0, abs=1e-3)
    assert velocity[50] == pytest.approx(1.875, abs=1e-3)  # peak speed 15/8 of the mean
    path = reach_path(np.zeros(3), np.array([0.3, 0.0, 0.0]), s, lift=0.1)
    assert path[50, 2] == pytest.approx(0.1)
    assert path[-1] == pytest.approx([0.3, 0.0, 0.0])


def test_released_objects_land_on_what_lies_below() -> None:
    trash = get_task("trash")
    positions = trash.nominal_positions()
    i, can = trash.index("trash"), trash.index("trashcan")
    positions[i] = positions[can] + [0.02, -0.01, 0.3]
    assert trash.rest_height(positions, i, frozenset({0})) == pytest.approx(positions[can, 2] + 0.03)
    positions[i] = [-0.1, 0.0, 0.3]
    assert trash.rest_height(positions, i, frozenset({0})) == pytest.approx(0.03)
    positions[i] = [0.0, -0.9, 0.3]  # off the table
    assert trash.rest_height(positions, i, frozenset({0})) < -0.5
    stacking = get_task("stacking")
    positions = stacking.nominal_positions()
    c1, c2 = stacking.index("cube1"), stacking.index("cube2")
    positions[c2] = positions[c1] + [0.01, 0.0, 0.2]
    assert stacking.rest_height(positions, c2, frozenset({0})) == pytest.approx(0.075)
    positions[c2, 2] = 0.075
    assert stacking.goal_reached(positions) is False  # cube3 is not on cube2
    assert stacking.relation_holds(stacking.goal_relations[0], positions)


@pytest.mark.parametrize("name, n_conditions", [("trash", 12), ("stacking", 42), ("tidy", 24)])
def test_the_lift_style_reaches_to_the_grasp_pose_and_its_grasps_lift(name: str, n_conditions: int) -> None:
    descend, lift = get_task(name), get_task(name, "lift")
    assert (descend.skill_style, lift.skill_style) == ("descend", "lift")
    assert lift.action_names == descend.action_names and lift.feature_names == descend.feature_names
    assert lift.seed_key == descend.seed_key  # the same scenes and participants in both styles
    for old, new in zip(descend.actions, lift.actions):
        if new.kind == "reach":
            assert (old.height, new.height) == (PREGRASP_HEIGHT, GRASP_HEIGHT)
        elif new.kind == "grasp":
            assert (old.height, old.lift, new.height, new.lift) == (GRASP_HEIGHT, 0.0, GRASP_HEIGHT, GRASP_LIFT)
        else:
            assert new == old
    # a grasp's necessary post-conditions are what it changes: the object off the table (lift), instead of
    # the hand's distance and height to the object, which only the descend style's grasp changes
    extra = set(lift.necessary_conditions) - set(descend.necessary_conditions)
    gone = set(descend.necessary_conditions) - set(lift.necessary_conditions)
    assert len(lift.necessary_conditions) == n_conditions
    grasps = [a for a in lift.actions if a.kind == "grasp"]
    assert {(c.action, c.kind, c.feature) for c in extra} == {(a.name, "post", f"dz_table_{a.obj}") for a in grasps}
    assert {(c.action, c.kind, c.feature) for c in gone} == {
        (a.name, "post", f"{k}_hand_{a.obj}") for a in grasps for k in ("d", "dz")}
    assert lift.task_spec().extra["skill_style"] == "lift"
    assert descend.task_spec().extra["skill_style"] == "descend"


def test_an_unknown_skill_style_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="unknown skill style 'grab'; expected one of descend, lift"):
        get_task("trash", "grab")
    spec = get_task("trash").task_spec()
    assert skill_style_of(spec) == "descend"
    del spec.extra["skill_style"]
    assert skill_style_of(spec) == "descend"  # a dataset written before the styles
    spec.extra["skill_style"] = "grab"
    spec.source = "ds/task.yaml"
    with pytest.raises(ConfigError, match="ds/task.yaml: skill_style must be one of descend, lift, got 'grab'"):
        skill_style_of(spec)
    assert GRASP_HEIGHT_TOLERANCE < PREGRASP_HEIGHT - GRASP_HEIGHT  # a grasp from the pre-grasp pose fails
    assert GRASP_LIFT < LIFTED  # a grasp is not yet a carry
