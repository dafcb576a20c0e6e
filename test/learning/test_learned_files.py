"""learning/learned_files.py: a conditions file validated against the demonstrations, one line per error."""

from __future__ import annotations

import pytest

from bt_learner_ros.errors import CorrectionError
from bt_learner_ros.learning.learned_files import parse_conditions

FEATURES = ["d_hand_cube", "dz_table_cube", "dx_cube_target", "d_hand_lamp", "dz_table_lamp"]
ACTIONS = ["Reach", "Lift", "Carry", "Place", "Release"]


def _valid() -> dict:
    return {a: {"pre": {}, "post": {"d_hand_cube": [0.0, 0.01]}} for a in ACTIONS}


@pytest.mark.parametrize("change, expected", [
    (lambda d: d.update({"Fly": {"pre": {}, "post": {}}}), "c.json: Fly: unknown action"),
    (lambda d: d.pop("Lift"), "c.json: lacks action Lift"),
    (lambda d: d["Place"]["pre"].update({"d_hand_unicorn": [0, 1]}),
     "c.json: Place.pre.d_hand_unicorn: unknown feature"),
    (lambda d: d["Place"]["pre"].update({"dz_table_cube": [0.2, 0.1]}),
     "c.json: Place.pre.dz_table_cube: expected min <= max, got [0.2, 0.1]"),
    (lambda d: d["Place"]["pre"].update({"dz_table_cube": [0.1]}),
     "c.json: Place.pre.dz_table_cube: expected a range [min, max] of two finite numbers (metres), got [0.1]"),
    (lambda d: d["Place"]["pre"].update({"dz_table_cube": ["low", 0.1]}),
     "Place.pre.dz_table_cube: expected a range"),
    (lambda d: d["Place"]["pre"].update({"dz_table_cube": [0.1, 0.2, 0.3]}),
     "Place.pre.dz_table_cube: expected a range"),
    (lambda d: d["Place"]["pre"].update({"dz_table_cube": [True, 0.2]}), "Place.pre.dz_table_cube: expected a range"),
    (lambda d: d["Place"].update({"during": {}}), "c.json: Place: unknown key 'during'"),
    (lambda d: d["Release"].update({"post": {}}),
     "c.json: Release.post: the goal is the last action's post-conditions"),
])
def test_bad_conditions_files_get_one_line_naming_the_entry(change, expected: str) -> None:
    data = _valid()
    change(data)
    with pytest.raises(CorrectionError) as err:
        parse_conditions(data, "c.json", ACTIONS, FEATURES)
    assert expected in str(err.value) and "\n" not in str(err.value)


def test_a_valid_file_is_read_in_demonstrated_order() -> None:
    data = dict(reversed(list(_valid().items())))
    parsed = parse_conditions(data, "c.json", ACTIONS, FEATURES)
    assert list(parsed) == ACTIONS and parsed["Place"].post == {"d_hand_cube": (0.0, 0.01)}
