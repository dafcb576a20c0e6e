"""bt/tree.py: the tree model, its BehaviorTree.CPP v4 XML both ways, validation, N_nbt and the text picture."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import pytest

from bt_learner_ros.bt.tree import (
    Action,
    Condition,
    Control,
    count_nodes,
    from_xml,
    iter_nodes,
    render_ascii,
    to_xml,
    validate,
)
from bt_learner_ros.errors import InvalidTreeError


def _tree() -> Control:
    """Fallback(in range?, ReactiveSequence(pre, Sequence(pre2, Grasp))): 6 nodes."""
    return Control("ReactiveFallback", [
        Condition("d_hand_trash", 0.0, 0.05),
        Control("ReactiveSequence", [
            Condition("dz_table_trash", -0.01, 0.3, name="trash on table"),
            Control("Sequence", [Condition("d_trash_bin", 0.1, 2.0), Action("Grasp-Trash")]),
        ]),
    ])


def test_condition_holds_on_the_closed_range_and_never_for_unknown_values() -> None:
    condition = Condition("d", -0.5, 0.5)
    assert [condition.holds(v) for v in (-0.5, 0.0, 0.5, -0.50001, 0.50001, math.nan)] == [True] * 3 + [False] * 3


def test_nodes_are_visited_depth_first_parents_first_and_counted_as_n_nbt() -> None:
    tree = _tree()
    kinds = [getattr(n, "kind", None) or getattr(n, "feature", None) or n.action for n in iter_nodes(tree)]
    assert kinds == ["ReactiveFallback", "d_hand_trash", "ReactiveSequence", "dz_table_trash", "Sequence",
                     "d_trash_bin", "Grasp-Trash"]
    assert count_nodes(tree) == 7
    assert count_nodes(Action("A")) == 1


def test_xml_is_btcpp_v4_with_a_nodes_model_and_reads_back_the_same_tree() -> None:
    tree = _tree()
    text = to_xml(tree)
    root = ET.fromstring(text)
    assert root.tag == "root" and root.attrib == {"BTCPP_format": "4", "main_tree_to_execute": "MainTree"}
    main = root.find("BehaviorTree")
    assert main is not None and main.get("ID") == "MainTree" and main[0].tag == "ReactiveFallback"
    leaf = main.find(".//FeatureInRange[@feature='dz_table_trash']")
    assert leaf is not None and leaf.attrib == {"feature": "dz_table_trash", "min": "-0.01", "max": "0.3",
                                                "name": "trash on table"}
    model = root.find("TreeNodesModel")
    assert model is not None
    assert [p.get("name") for p in model.find("Condition[@ID='FeatureInRange']")] == ["feature", "min", "max"]
    assert [p.get("name") for p in model.find("Action[@ID='RunAction']")] == ["action"]
    assert from_xml(text) == tree
    assert from_xml(to_xml(Condition("d", 1e-17, 0.1 + 0.2))) == Condition("d", 1e-17, 0.1 + 0.2)  # exact floats


@pytest.mark.parametrize(("tree", "message"), [
    (Control("Sequence", []), "control node Sequence '' has no children"),
    (Condition("d", 0.2, 0.1), "FeatureInRange 'd': expected min <= max, got [0.2, 0.1]"),
    (Condition("d", math.nan, 0.1), "expected min <= max"),
    (Condition("", 0.0, 0.1), "FeatureInRange without a feature"),
    (Action(""), "RunAction without an action"),
])
def test_validate_names_what_is_wrong(tree, message) -> None:
    with pytest.raises(InvalidTreeError, match=message.replace("[", r"\[").replace("]", r"\]")):
        validate(tree)
    with pytest.raises(InvalidTreeError):
        to_xml(tree)


def test_an_unknown_control_kind_is_refused_when_the_node_is_made() -> None:
    with pytest.raises(InvalidTreeError, match="unknown control node 'Parallel'"):
        Control("Parallel", [Action("A")])  # type: ignore[arg-type]


def _xml(body: str, fmt: str = "4", main: str = "MainTree") -> str:
    return f'<root BTCPP_format="{fmt}" main_tree_to_execute="{main}"><BehaviorTree ID="MainTree">{body}' \
           "</BehaviorTree></root>"


@pytest.mark.parametrize(("text", "message"), [
    ("<root", "tree XML does not parse"),
    ("<tree/>", "expected <root> element, got <tree>"),
    (_xml('<RunAction action="A"/>', fmt="3"), "expected BTCPP_format=\"4\", got '3'"),
    ('<root BTCPP_format="4"/>', "tree XML has no <BehaviorTree>"),
    (_xml('<RunAction action="A"/>', main="Other"), "main_tree_to_execute='Other' names no <BehaviorTree>"),
    (_xml('<RunAction action="A"/><RunAction action="B"/>'), "must have exactly one root node, got 2"),
    (_xml('<FeatureInRange feature="d" min="0"/>'), "FeatureInRange needs feature, min and max"),
    (_xml('<FeatureInRange feature="d" min="low" max="1"/>'), "FeatureInRange 'd': min/max are not numbers"),
    (_xml("<RunAction/>"), "RunAction needs an action attribute"),
    (_xml('<RunAction action="A"><RunAction action="B"/></RunAction>'), "RunAction 'A' must be a leaf"),
    (_xml('<Parallel><RunAction action="A"/></Parallel>'), "unknown node <Parallel>"),
    (_xml("<Sequence/>"), "control node Sequence '' has no children"),
])
def test_bad_xml_is_an_invalid_tree_error_saying_why(text, message) -> None:
    with pytest.raises(InvalidTreeError) as info:
        from_xml(text)
    assert message in str(info.value)


def test_render_ascii_indents_by_depth_and_marks_statuses() -> None:
    tree = _tree()
    grasp = tree.children[1].children[1].children[1]
    assert render_ascii(tree, {id(grasp): "RUNNING"}).splitlines() == [
        "ReactiveFallback",
        "  FeatureInRange d_hand_trash in [0, 0.05]",
        "  ReactiveSequence",
        "    FeatureInRange dz_table_trash in [-0.01, 0.3]",
        "    Sequence",
        "      FeatureInRange d_trash_bin in [0.1, 2]",
        "      RunAction Grasp-Trash [RUNNING]",
    ]
