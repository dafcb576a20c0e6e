"""data/features.py: the pair-feature names and their values from object positions, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_learner_ros.data.features import (
    FeatureLayout,
    FeatureName,
    distance_name,
    feature_kind,
    feature_name,
    feature_objects,
    mentions,
    pair_feature_names,
    parse_feature,
)
from bt_learner_ros.errors import ConfigError, DatasetError


def test_pair_feature_names_follow_the_configuration_order() -> None:
    assert pair_feature_names(["hand", "cup", "bin"]) == [
        "d_hand_cup", "dx_hand_cup", "dy_hand_cup", "dz_hand_cup",
        "d_hand_bin", "dx_hand_bin", "dy_hand_bin", "dz_hand_bin",
        "d_cup_bin", "dx_cup_bin", "dy_cup_bin", "dz_cup_bin",
    ]
    assert pair_feature_names(["hand"]) == []


def test_compute_gives_distances_and_b_minus_a_components_in_metres() -> None:
    layout = FeatureLayout(("hand", "cup", "bin"))
    positions = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0], [1.0, 2.0, 2.0]])
    values = dict(zip(layout.names, layout.compute(positions)))
    assert values["d_hand_cup"] == pytest.approx(0.5)  # 3-4-5
    assert (values["dx_hand_cup"], values["dy_hand_cup"], values["dz_hand_cup"]) == pytest.approx((0.3, 0.4, 0.0))
    assert values["d_hand_bin"] == pytest.approx(3.0)  # sqrt(1 + 4 + 4)
    assert (values["dx_cup_bin"], values["dy_cup_bin"], values["dz_cup_bin"]) == pytest.approx((0.7, 1.6, 2.0))


def test_an_unseen_object_makes_every_feature_of_its_pairs_nan() -> None:
    layout = FeatureLayout(("hand", "cup", "bin"))
    positions = np.array([[0.0, 0.0, 0.0], [0.3, np.nan, 0.0], [1.0, 2.0, 2.0]])  # one coordinate unknown
    values = dict(zip(layout.names, layout.compute(positions)))
    assert all(math.isnan(v) for name, v in values.items() if "cup" in name)
    assert values["d_hand_bin"] == pytest.approx(3.0)


def test_compute_takes_a_batch_of_frames() -> None:
    layout = FeatureLayout(("a", "b"))
    frames = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]], [[1.0, 1.0, 1.0], [1.0, 3.0, 1.0]]])  # (2, 2, 3)
    assert layout.compute(frames).tolist() == [[1.0, 0.0, 0.0, 1.0], [2.0, 0.0, 2.0, 0.0]]


def test_a_selected_subset_keeps_the_contract_order() -> None:
    layout = FeatureLayout(("hand", "cup", "bin"), selected=("d_cup_bin", "dz_hand_cup"))
    assert layout.names == ["dz_hand_cup", "d_cup_bin"]
    positions = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.25], [0.0, 1.0, 0.25]])
    assert layout.compute(positions).tolist() == [0.25, 1.0]


@pytest.mark.parametrize(("objects", "selected", "message"), [
    (("hand", "hand"), None, "object names must be unique"),
    (("hand", "trash_can"), None, "object name 'trash_can' must be non-empty and contain no '_'"),
    (("hand", ""), None, "object name '' must be non-empty"),
    (("hand", "cup"), ("d_hand_bin",), r"selected features \['d_hand_bin'\] are not features of objects"),
])
def test_bad_layouts_are_config_errors(objects, selected, message) -> None:
    with pytest.raises(ConfigError, match=message):
        FeatureLayout(objects, selected)


def test_positions_of_the_wrong_shape_are_a_dataset_error() -> None:
    with pytest.raises(DatasetError, match=r"positions: expected shape \(\.\.\., 2, 3\), got \(3, 3\)"):
        FeatureLayout(("a", "b")).compute(np.zeros((3, 3)))


# -- the one parser of the feature-name contract ----------------------------------------------------------


def test_parse_feature_reads_kind_and_objects_and_writes_the_name_back() -> None:
    parsed = parse_feature("dz_hand_trash")
    assert parsed == FeatureName("dz", "hand", "trash") and parsed == ("dz", "hand", "trash")
    assert str(parsed) == "dz_hand_trash" and parsed.objects == ("hand", "trash")
    assert parsed.distance == "d_hand_trash" == distance_name("hand", "trash")
    assert feature_name("dx", "cube1", "cube2") == "dx_cube1_cube2"
    # digits in object names need no object list
    assert parse_feature("dz_hand_cube3") == ("dz", "hand", "cube3")
    assert feature_objects("d_cube1_cube2") == ("cube1", "cube2") and feature_kind("d_cube1_cube2") == "d"
    assert all(parse_feature(n) is not None for n in pair_feature_names(["hand", "cube1", "cube2"]))


def test_object_names_with_underscores_split_against_the_object_list() -> None:
    objects = ["hand", "cube_1", "cube_2"]
    assert parse_feature("d_cube_1_cube_2", objects) == ("d", "cube_1", "cube_2")
    assert parse_feature("dy_hand_cube_2", objects) == ("dy", "hand", "cube_2")
    assert parse_feature("dx_cube_1_hand", objects).objects == ("cube_1", "hand")
    # every name of the layout's objects parses back to its pair
    for name in pair_feature_names(objects):
        assert str(parse_feature(name, objects)) == name
    # without the list, such a name is ambiguous (cube | 1_cube_2, cube_1 | cube_2, ...): not read as a pair
    assert parse_feature("d_cube_1_cube_2") is None and feature_objects("dy_hand_cube_2") is None
    # a name of other objects is not a feature of these
    assert parse_feature("d_hand_lamp", objects) is None and parse_feature("d_cube_1_cube_3", objects) is None


def test_names_that_are_not_pair_features_give_none() -> None:
    for name in ("speed", "d_hand", "d__trash", "d_hand_", "dw_hand_trash", "D_hand_trash", "d_hand_hand", "",
                 "dhand_trash"):
        assert parse_feature(name) is None, name
        assert parse_feature(name, ["hand", "trash"]) is None, name
        assert feature_kind(name) is None and not mentions(name, "hand"), name


def test_an_object_list_that_makes_a_name_ambiguous_is_an_error_naming_both_splits() -> None:
    with pytest.raises(DatasetError, match=r"'d_a_b_c': expected one way to split it into two of the objects "
                                           r"\['a', 'a_b', 'b_c', 'c'\], got 2: \(a, b_c\) or \(a_b, c\)"):
        parse_feature("d_a_b_c", ["a", "a_b", "b_c", "c"])


def test_mentions_finds_an_object_on_either_side_underscores_included() -> None:
    assert mentions("d_hand_trash", "hand") and mentions("dz_hand_trash", "trash")
    assert mentions("d_cube_1_table", "cube_1") and mentions("dx_table_cube_1", "cube_1")
    assert not mentions("d_hand_trashcan", "trash") and not mentions("d_cube_10_table", "cube_1")
    assert not mentions("d_hand_trash", "") and not mentions("speed_hand", "hand")
