"""bt/pictures.py: the tree picture without Graphviz (rows, object colours, actions, executor statuses, a
valid PNG) and the dot text beside it."""

from __future__ import annotations

from pathlib import Path

import pytest
from png_files import assert_png

from bt_learner_ros.bt.executor import TreeExecutor
from bt_learner_ros.bt.pictures import (
    STATUS_FAILURE,
    STATUS_RUNNING,
    feature_objects,
    plot_tree,
    render_picture,
    tree_layout,
    tree_picture,
)
from bt_learner_ros.bt.tree import Action, Condition, Control, to_xml


def tree() -> Control:
    return Control("Fallback", [
        Condition("d_trash_trashcan", 0.0, 0.05),
        Control("ReactiveSequence", [Condition("d_hand_trash", 0.0, 0.03), Action("Drop-Trash")]),
    ])


def test_feature_objects_are_the_two_parts_of_a_pair_feature() -> None:
    assert feature_objects("d_hand_trash") == ("hand", "trash")
    assert feature_objects("dz_trash_trashcan") == ("trash", "trashcan")
    assert feature_objects("dx_cube_1_table", objects=["cube_1", "table"]) == ("cube_1", "table")
    assert feature_objects("speed") is None and feature_objects("d_hand") is None


def test_rows_are_depth_first_with_object_colours_and_highlighted_actions() -> None:
    nodes, colours = tree_layout(tree())
    assert [(n.index, n.parent, n.depth, n.kind) for n in nodes] == [
        (0, 0, 0, "Fallback"), (1, 0, 1, "FeatureInRange"), (2, 0, 1, "ReactiveSequence"),
        (3, 2, 2, "FeatureInRange"), (4, 2, 2, "RunAction")]
    assert list(colours) == ["trash", "trashcan", "hand"]
    assert len({fill for fill, _ in colours.values()}) == 3  # one colour per object
    goal, holding = nodes[1], nodes[3]
    assert (goal.face, goal.edge) == (colours["trash"][0], colours["trashcan"][1])
    assert (holding.face, holding.edge) == (colours["hand"][0], colours["trash"][1])
    assert nodes[4].label == "Drop-Trash" and nodes[4].face == "#fdd835"
    assert nodes[1].label == "d_trash_trashcan in [0.000, 0.050]"


class NoSkills:
    def start(self, action: str) -> None: ...

    def poll(self, action: str):  # noqa: ANN201
        from bt_learner_ros.bt.behaviours import SkillState

        return SkillState.RUNNING

    def cancel(self, action: str) -> None: ...


def test_executor_statuses_are_drawn_on_the_tree(tmp_path: Path) -> None:
    executor = TreeExecutor(NoSkills(), clock=lambda: 0.0)
    executor.set_tree(tree())
    executor.features.update({"d_trash_trashcan": 0.4, "d_hand_trash": 0.01}, 0.0)
    executor.tick(0.0)
    drawn = plot_tree(tree(), tmp_path / "status.png", executor.statuses(), executor.messages())
    assert [n.status for n in drawn] == [STATUS_RUNNING, STATUS_FAILURE, STATUS_RUNNING, 2, STATUS_RUNNING]
    assert drawn[1].label == "d_trash_trashcan in [0.000, 0.050]   (d_trash_trashcan = 0.4)"
    assert_png(tmp_path / "status.png")


def test_a_picture_from_xml_and_a_large_tree(tmp_path: Path) -> None:
    drawn = tree_picture(to_xml(tree()), tmp_path / "tree.png")
    assert len(drawn) == 5 and all(n.status == 0 for n in drawn)
    assert_png(tmp_path / "tree.png")
    wide = Control("ReactiveSequence", [Condition(f"d_hand_obj{i}", 0, 1) for i in range(150)] + [Action("Go")])
    assert len(plot_tree(wide, tmp_path / "wide.png")) == 152
    assert_png(tmp_path / "wide.png")


@pytest.mark.parametrize("statuses", [[], [STATUS_FAILURE]])
def test_partial_status_lists_draw_what_they_have(tmp_path: Path, statuses: list[int]) -> None:
    drawn = plot_tree(tree(), tmp_path / "t.png", statuses)
    assert [n.status for n in drawn] == (statuses + [0] * 5)[:5]


def test_render_picture_writes_the_png_without_graphviz_and_the_dot_text(tmp_path: Path) -> None:
    tree = Control("ReactiveSequence", [Condition("d_hand_trash", 0.0, 0.05), Action("Grasp-Trash")], name="root")
    path = render_picture(tree, tmp_path, [1, 3, 1], ["", "d_hand_trash = 0.3", ""])
    assert path == tmp_path / "tree.png"
    assert_png(path)
    text = (tmp_path / "tree.dot").read_text()
    assert text.lstrip().startswith("digraph")
    assert "Grasp-Trash" in text and "d_hand_trash in [0, 0.05]" in text and "root" in text
