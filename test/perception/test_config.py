"""Camera and markers files: the shipped examples load, and every malformed input names its file and key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bt_learner_ros.errors import ConfigError
from bt_learner_ros.perception.config import (
    ObjectFrame,
    PoseChecks,
    load_camera,
    load_markers,
    make_camera,
    quaternion_matrix,
)
from perception_scenes import CAMERA_YAML, MARKERS_WITH_REFERENCE_YAML, write

REPO = Path(__file__).resolve().parents[2]


def test_shipped_example_files_load() -> None:
    camera = load_camera(REPO / "config" / "camera.yaml")
    assert (camera.width, camera.height) == (640, 480)
    assert camera.matrix[0, 0] > 0 and camera.distortion.shape == (5,)
    markers = load_markers(REPO / "config" / "markers.yaml")
    assert markers.objects == ("hand", "trash", "trashcan")
    assert markers.reference == 10 and markers.length_of(10) == 0.10 and markers.length_of(0) == 0.06
    assert markers.layout().names[:4] == ["d_hand_trash", "dx_hand_trash", "dy_hand_trash", "dz_hand_trash"]
    assert markers.frame_id == "marker_10"


def test_camera_info_yaml_is_read(tmp_path: Path) -> None:
    camera = load_camera(write(tmp_path / "cam.yaml", CAMERA_YAML))
    assert camera.name == "test_camera"
    np.testing.assert_array_equal(camera.matrix, [[615, 0, 319.5], [0, 615, 239.5], [0, 0, 1]])


def test_markers_file_keys_are_read(tmp_path: Path) -> None:
    extra = ("features: [d_hand_trash, dz_hand_trash]\ncorner_refinement: subpix\n"
             "detector_parameters: {adaptiveThreshWinSizeMax: 33, minMarkerPerimeterRate: 0.02}\n")
    markers = load_markers(write(tmp_path / "m.yaml", MARKERS_WITH_REFERENCE_YAML + extra))
    assert markers.ids == (0, 1, 2) and markers.reference == 10 and markers.hold_time == 0.0
    assert markers.layout().names == ["d_hand_trash", "dz_hand_trash"]
    assert markers.corner_refinement == "subpix"
    assert markers.detector_parameters == {"adaptiveThreshWinSizeMax": 33, "minMarkerPerimeterRate": 0.02}


BAD_CAMERAS = {
    "missing width": ("image_height: 480\ncamera_matrix: {data: [1,0,0,0,1,0,0,0,1]}\n", "'image_width'"),
    "zero width": (CAMERA_YAML.replace("image_width: 640", "image_width: 0"), "'image_width'"),
    "short matrix": (CAMERA_YAML.replace("0.0, 0.0, 1.0]}", "0.0]}", 1), "'camera_matrix'"),
    "negative focal": (CAMERA_YAML.replace("data: [615.0", "data: [-615.0"), "'camera_matrix'"),
    "text in distortion": (CAMERA_YAML.replace("data: [0.0, 0.0, 0.0, 0.0, 0.0]", "data: [a, b]"),
                           "'distortion_coefficients'"),
    "fisheye": (CAMERA_YAML.replace("plumb_bob", "equidistant"), "'distortion_model'"),
    "not yaml": ("image_width: [640\n", "not valid YAML at line"),
    "a list": ("- 1\n- 2\n", "expected a mapping"),
}


@pytest.mark.parametrize("case", sorted(BAD_CAMERAS))
def test_malformed_camera_file_names_file_and_key(tmp_path: Path, case: str) -> None:
    text, key = BAD_CAMERAS[case]
    path = write(tmp_path / "camera.yaml", text)
    with pytest.raises(ConfigError) as err:
        load_camera(path)
    assert str(path) in str(err.value) and key in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_camera_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read camera file"):
        load_camera(tmp_path / "nope.yaml")


def test_camera_from_values_rejects_zero_matrix() -> None:
    with pytest.raises(ConfigError, match="camera_info: key 'camera_matrix'"):
        make_camera(640, 480, [0.0] * 9, [], "plumb_bob", source="camera_info")


GOOD = "dictionary: DICT_4X4_50\nmarker_length: 0.06\nmarkers: {0: hand, 1: trash}\n"
PERMANENCE = "reference: 0\nobject_permanence: {{movers: {movers}, footprint: {footprint}, height: {height}}}\n"
BAD_MARKERS = {
    "unknown dictionary": (GOOD.replace("DICT_4X4_50", "DICT_9X9_7"), "key 'dictionary': unknown ArUco dictionary"),
    "no dictionary": (GOOD.replace("dictionary: DICT_4X4_50\n", ""), "missing key 'dictionary'"),
    "no length": (GOOD.replace("marker_length: 0.06\n", ""), "missing key 'marker_length'"),
    "zero length": (GOOD.replace("0.06", "0"), "key 'marker_length'"),
    "text length": (GOOD.replace("0.06", "six"), "key 'marker_length'"),
    "no markers": (GOOD.replace("markers: {0: hand, 1: trash}\n", ""), "key 'markers'"),
    "id too large": (GOOD.replace("1: trash", "50: trash"), "key 'markers.50': expected a marker id 0..49"),
    "underscore": (GOOD.replace("trash}", "trash_can}"), "key 'markers.1'"),
    "duplicate object": (GOOD.replace("trash}", "hand}"), "key 'markers.1'"),
    "bad per-id length": (GOOD + "marker_lengths: {1: -0.1}\n", "key 'marker_lengths.1'"),
    "reference id": (GOOD + "reference: 99\n", "key 'reference'"),
    "hold": (GOOD + "hold_time: -1\n", "key 'hold_time'"),
    "feature": (GOOD + "features: [d_hand_cup]\n", "key 'features'"),
    "features not a list": (GOOD + "features: d_hand_trash\n", "key 'features'"),
    "refinement": (GOOD + "corner_refinement: magic\n", "key 'corner_refinement'"),
    "cascade": (GOOD + "threshold_cascade: sometimes\n", "key 'threshold_cascade': expected true or false"),
    "detector field": (GOOD + "detector_parameters: {noSuchField: 1}\n", "key 'detector_parameters.noSuchField'"),
    "detector type": (GOOD + "detector_parameters: {adaptiveThreshWinSizeMax: fast}\n",
                      "key 'detector_parameters.adaptiveThreshWinSizeMax'"),
    "unknown key": (GOOD + "marker_size: 0.06\n", "unknown key 'marker_size'"),
    "frames not a mapping": (GOOD + "object_frames: [0.1, 0, 0]\n", "key 'object_frames': expected a mapping"),
    "frame of no marker": (GOOD + "object_frames: {7: {translation: [0, 0, 0]}}\n",
                           "key 'object_frames.7': marker 7 is neither in 'markers' nor the 'reference'"),
    "frame id": (GOOD + "object_frames: {hand: {translation: [0, 0, 0]}}\n", "key 'object_frames.hand'"),
    "frame without translation": (GOOD + "object_frames: {0: {rpy: [0, 0, 1]}}\n",
                                  "key 'object_frames.0.translation' is missing"),
    "translation of two": (GOOD + "object_frames: {0: {translation: [0.1, 0]}}\n",
                           "key 'object_frames.0.translation': expected [x, y, z] in metres, got [0.1, 0]"),
    "translation text": (GOOD + "object_frames: {1: {translation: [a, 0, 0]}}\n", "key 'object_frames.1.translation'"),
    "frame a list": (GOOD + "object_frames: {0: [0.1, 0, 0]}\n", "key 'object_frames.0': expected {translation"),
    "quaternion not unit": (GOOD + "object_frames: {0: {translation: [0, 0, 0], rotation: [0, 0, 1, 1]}}\n",
                            "key 'object_frames.0.rotation': expected a unit quaternion [x, y, z, w], got norm 1.414"),
    "quaternion of three": (GOOD + "object_frames: {0: {translation: [0, 0, 0], rotation: [0, 0, 1]}}\n",
                            "key 'object_frames.0.rotation'"),
    "both rotations": (GOOD + "object_frames: {0: {translation: [0, 0, 0], rotation: [0, 0, 0, 1], rpy: [0, 0, 0]}}\n",
                       "key 'object_frames.0': give the rotation as 'rotation' (quaternion) or 'rpy', not both"),
    "checks not a mapping": (GOOD + "pose_checks: [1, 2]\n", "key 'pose_checks': expected true, false or a mapping"),
    "check unknown": (GOOD + "pose_checks: {max_jump: 1}\n", "key 'pose_checks.max_jump': unknown"),
    "check negative": (GOOD + "pose_checks: {max_speed: -1}\n",
                       "key 'pose_checks.max_speed': expected a number > 0 or null (off), got -1"),
    "check text": (GOOD + "pose_checks: {ambiguity: high}\n", "key 'pose_checks.ambiguity'"),
    "frame key": (GOOD + "object_frames: {0: {offset: [0, 0, 0]}}\n", "key 'object_frames.0.offset': unknown"),
    "not yaml": (GOOD + "markers: {0: hand\n", "not valid YAML"),
    "cover without reference": (GOOD + "object_permanence: {movers: [hand], footprint: 0.03, height: 0.07}\n",
                                "key 'object_permanence': needs a 'reference'"),
    "cover mover unknown": (GOOD + PERMANENCE.format(movers="[arm]", footprint=0.03, height=0.07),
                            "key 'object_permanence.movers': expected a list of object names of 'markers'"),
    "cover footprint": (GOOD + PERMANENCE.format(movers="[hand]", footprint=0, height=0.07),
                        "key 'object_permanence.footprint': expected a number > 0"),
    "cover missing height": (GOOD + "reference: 0\nobject_permanence: {movers: [hand], footprint: 0.03}\n",
                             "key 'object_permanence.height': missing"),
    "height of no object": (GOOD + "resting_heights: {7: 0.03}\n",
                            "key 'resting_heights.7': marker 7 is no object of 'markers'"),
    "height text": (GOOD + "resting_heights: {1: low}\n", "key 'resting_heights.1': expected a height in metres"),
    "cover not a mapping": (GOOD + "reference: 0\nobject_permanence: true\n",
                            "key 'object_permanence': expected a mapping"),
}


@pytest.mark.parametrize("case", sorted(BAD_MARKERS))
def test_malformed_markers_file_names_file_and_key(tmp_path: Path, case: str) -> None:
    text, expected = BAD_MARKERS[case]
    path = write(tmp_path / "markers.yaml", text)
    with pytest.raises(ConfigError) as err:
        load_markers(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and expected in message, message
    assert "\n" not in message


def test_object_frame_of_a_marker_turned_a_quarter_gives_the_hand_computed_point() -> None:
    # the marker is turned 90 degrees about the camera's z: its x axis is the camera's y, its y the camera's -x
    rotation = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    frame = ObjectFrame.at(0.05, 0.0, -0.02)  # 5 cm along the marker's x, 2 cm behind its printed side
    object_rotation, point = frame.in_camera(rotation, np.array([0.1, 0.0, 1.0]))
    np.testing.assert_allclose(point, [0.1, 0.05, 0.98], atol=1e-12)  # 5 cm along the camera's y
    np.testing.assert_allclose(object_rotation, rotation, atol=1e-12)


def test_object_frames_are_read_with_quaternions_and_rpy(tmp_path: Path) -> None:
    text = (GOOD + "reference: 10\nobject_frames:\n  0: {translation: [0.02, 0, -0.06]}\n"
            "  1: {translation: [0, 0, 0.01], rotation: [0, 0, 0.7071068, 0.7071068]}\n"
            "  10: {translation: [-0.3, 0.22, 0], rpy: [0, 0, 1.5707963]}\n")
    markers = load_markers(write(tmp_path / "m.yaml", text))
    np.testing.assert_allclose(markers.object_frame(0).translation, [0.02, 0.0, -0.06])
    np.testing.assert_allclose(markers.object_frame(0).rotation, np.eye(3))
    quarter = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # 90 degrees about z either way
    np.testing.assert_allclose(markers.object_frame(1).rotation, quarter, atol=1e-6)
    np.testing.assert_allclose(markers.object_frame(10).rotation, quarter, atol=1e-6)
    assert markers.object_frame(2) == ObjectFrame.at(0.0, 0.0, 0.0)  # no entry: the marker's centre
    np.testing.assert_allclose(quaternion_matrix(0.0, 0.0, 0.0, 1.0), np.eye(3))


def test_pose_checks_default_on_and_can_be_switched_off_one_by_one(tmp_path: Path) -> None:
    default = load_markers(write(tmp_path / "a.yaml", GOOD)).pose_checks
    assert default == PoseChecks() and default.max_speed == 3.0 and default.edge_straightness == 2.0
    assert default.margin_overlap is None  # off unless asked for
    assert load_markers(write(tmp_path / "b.yaml", GOOD + "pose_checks: false\n")).pose_checks == PoseChecks.off()
    some = load_markers(write(tmp_path / "c.yaml", GOOD + "pose_checks: {max_speed: null, ambiguity: 0.8}\n"))
    assert some.pose_checks == PoseChecks(edge_straightness=2.0, max_reprojection_error=1.0, ambiguity=0.8,
                                          max_speed=None, margin_overlap=None)
