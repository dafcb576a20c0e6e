"""data/features.py: the pair-feature names and their values from object positions, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_learner_ros.data.features import FeatureLayout, pair_feature_names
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
