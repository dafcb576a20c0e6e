"""learning/edits.py: edits in the CLI syntax, printed back, malformed ones named, applied by hand."""

from __future__ import annotations

import math

import pytest

from bt_learner_ros.errors import CorrectionError
from bt_learner_ros.learning.edits import Edit, apply_edits, parse_edit
from bt_learner_ros.learning.ranges import ActionConditions

FEATURES = ["d_hand_cube", "dz_table_cube", "dx_cube_target", "d_hand_lamp", "dz_table_lamp"]


def test_edits_parse_in_the_cli_syntax_and_print_back_the_same() -> None:
    assert parse_edit("drop Drop-Trash:pre:dz_trash_trashcan") == Edit("drop", "Drop-Trash", "pre", "dz_trash_trashcan")
    widen = parse_edit("widen Grasp-Trash:post:d_hand_trash:2.5")
    assert (widen.kind, widen.widen_mm) == ("widen", 2.5)
    add = parse_edit("add Place:pre:dz_table_cube:-0.37:-0.33")
    assert (add.low, add.high) == (-0.37, -0.33)
    assert parse_edit("forbid-object lamp") == Edit("forbid-object", obj="lamp")
    for text in ("drop Drop-Trash:pre:dz_trash_trashcan", "widen Grasp-Trash:post:d_hand_trash:2.5",
                 "add Place:pre:dz_table_cube:-0.37:-0.33", "forbid-object lamp"):
        assert parse_edit(parse_edit(text).text()) == parse_edit(text)


@pytest.mark.parametrize("text, expected", [
    ("drop Place:during:x", "expected pre or post"),
    ("drop Place:pre", "expected drop ACTION:pre|post:FEATURE"),
    ("widen Place:pre:x:wide", "MM must be a number"),
    ("add Place:pre:x:0.2:0.1", "expected MIN <= MAX"),
    ("add Place:pre:x:nan:0.1", "finite"),
    ("shrink Place:pre:x", "unknown kind 'shrink'"),
    ("drop", "expected KIND ARGUMENT"),
    ("forbid-object a:b", "one object name"),
])
def test_malformed_edits_name_themselves_and_what_was_expected(text: str, expected: str) -> None:
    with pytest.raises(CorrectionError) as err:
        parse_edit(text)
    message = str(err.value)
    assert expected in message and text.split(" ")[0] in message and "\n" not in message


def test_apply_edits_hand_computed() -> None:
    conditions = {
        "Reach": ActionConditions("Reach", pre={"d_hand_lamp": (0.2, 0.3)}, post={"d_hand_cube": (0.0, 0.01)}),
        "Place": ActionConditions("Place", pre={"dz_table_cube": (0.095, 0.105), "dz_table_lamp": (0.25, 0.35)},
                                  post={"dz_table_cube": (0.045, 0.055)}),
    }
    edits = [parse_edit("widen Place:pre:dz_table_cube:5"), parse_edit("drop Reach:post:d_hand_cube"),
             parse_edit("add Reach:pre:dx_cube_target:0.35:0.45"), parse_edit("forbid-object lamp")]
    edited, changes = apply_edits(conditions, edits, FEATURES)
    low, high = edited["Place"].pre["dz_table_cube"]
    assert math.isclose(low, 0.090) and math.isclose(high, 0.110)
    assert edited["Reach"].post == {}
    assert edited["Reach"].pre == {"dx_cube_target": (0.35, 0.45)}  # the lamp condition is gone
    assert "dz_table_lamp" not in edited["Place"].pre and edited["Place"].post == {"dz_table_cube": (0.045, 0.055)}
    assert changes[0] == ["Place pre dz_table_cube [0.095, 0.105] -> [0.09, 0.11]"]
    assert changes[1] == ["Reach post d_hand_cube [0, 0.01] dropped"]
    assert sorted(changes[3]) == ["Place pre dz_table_lamp [0.25, 0.35] dropped",
                                  "Reach pre d_hand_lamp [0.2, 0.3] dropped"]
    assert conditions["Reach"].pre == {"d_hand_lamp": (0.2, 0.3)}  # the input is not changed


def test_forbid_object_matches_whole_object_names_only() -> None:
    conditions = {"A": ActionConditions("A", pre={"d_hand_lamp": (0, 1), "d_hand_lampshade": (0, 1)})}
    edited, _ = apply_edits(conditions, [parse_edit("forbid-object lamp")], ["d_hand_lamp", "d_hand_lampshade"])
    assert edited["A"].pre == {"d_hand_lampshade": (0, 1)}


@pytest.mark.parametrize("text, expected", [
    ("drop Fly:pre:d_hand_cube", "unknown action 'Fly'"),
    ("drop Place:pre:d_hand_lamp", "Place has no pre-condition on 'd_hand_lamp'"),
    ("widen Place:pre:dz_table_cube:-10", "leaves min > max"),
    ("add Place:pre:d_hand_unicorn:0:1", "unknown feature 'd_hand_unicorn'"),
    ("forbid-object unicorn", "no feature of the demonstrations is on object 'unicorn'"),
])
def test_edits_that_do_not_fit_the_conditions_are_refused(text: str, expected: str) -> None:
    conditions = {"Place": ActionConditions("Place", pre={"dz_table_cube": (0.095, 0.105)})}
    with pytest.raises(CorrectionError) as err:
        apply_edits(conditions, [parse_edit(text)], FEATURES)
    assert expected in str(err.value) and text in str(err.value)
