"""nodes/conversions.py: messages <-> core objects, on real generated messages, value by value."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bt_learner_msgs.msg import ActionConditions as ActionConditionsMsg
from bt_learner_msgs.msg import Condition as ConditionMsg
from bt_learner_msgs.msg import ConditionSet, FeatureFrame
from builtin_interfaces.msg import Time
from sensor_msgs.msg import Image

from bt_learner_ros.bt.executor import TreeNodeInfo
from bt_learner_ros.bt.tree import Action, Condition, Control, from_xml
from bt_learner_ros.data.recording import RecordingProgress
from bt_learner_ros.errors import ConfigError, MessageError
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import LearnResult
from bt_learner_ros.learning.ranges import ActionConditions
from bt_learner_ros.nodes.conversions import (
    array_to_image,
    camera_info_to_camera,
    camera_to_camera_info,
    condition_set_msg,
    feature_frame,
    frame_values,
    image_to_array,
    learned_tree_msg,
    node_status_msgs,
    post_conditions_by_action,
    recorder_status_msg,
    seconds_to_stamp,
    stamp_to_seconds,
    update_node_status_msgs,
)
from bt_learner_ros.perception.config import make_camera
from bt_learner_ros.perception.errors import ImageError


def test_stamps_and_seconds_convert_both_ways_to_the_nanosecond() -> None:
    assert stamp_to_seconds(Time(sec=12, nanosec=500_000_000)) == 12.5
    stamp = seconds_to_stamp(1.25)
    assert (stamp.sec, stamp.nanosec) == (1, 250_000_000)
    stamp = seconds_to_stamp(2.9999999999)  # rounds to 3 s but stays a valid stamp
    assert (stamp.sec, stamp.nanosec) == (2, 999_999_999)


def test_feature_frames_carry_names_and_values_with_nan_for_unseen() -> None:
    msg = feature_frame(["d_a_b", "dz_a_b"], np.array([0.25, np.nan]), Time(sec=3), "table")
    assert (msg.header.stamp.sec, msg.header.frame_id, list(msg.names)) == (3, "table", ["d_a_b", "dz_a_b"])
    values = frame_values(msg)
    assert values["d_a_b"] == 0.25 and math.isnan(values["dz_a_b"])
    broken = FeatureFrame(names=["a", "b"], values=[1.0])
    with pytest.raises(MessageError, match="FeatureFrame has 2 names but 1 values"):
        frame_values(broken)


def _result(built: bool) -> LearnResult:
    tree = Control("ReactiveSequence", [Condition("d_a_b", 0.0, 0.1), Action("Grasp")]) if built else None
    return LearnResult(built=built, reason="" if built else "empty goal", tree=tree,
                       conditions={"Grasp": ActionConditions("Grasp", {"d_a_b": (0.0, 0.1)}, {"dz_a_b": (0.2, 0.3)})},
                       goal=[Condition("dz_a_b", 0.2, 0.3)], actions=["Grasp"], features_selected=["d_a_b", "dz_a_b"],
                       n_nodes=3 if built else 0, seconds=0.5, config=LearnConfig(selector="ssd", preselect="dt"),
                       threshold=1e-4, threshold_automatic=True)


def test_learned_tree_message_has_the_xml_and_the_report_numbers() -> None:
    msg = learned_tree_msg(_result(True), ["p01/demo1", "p01/demo2"], Time(sec=7))
    assert msg.built and msg.reason == "" and from_xml(msg.xml) == _result(True).tree
    # the threshold used (chosen from the data here), not the configured one (None = automatic)
    assert (msg.selector, msg.threshold, msg.preselect, msg.n_nodes) == ("ssd", 1e-4, "dt", 3)
    assert list(msg.demonstrations) == ["p01/demo1", "p01/demo2"] and msg.learning_seconds == 0.5
    assert list(msg.features_selected) == ["d_a_b", "dz_a_b"] and list(msg.actions) == ["Grasp"]
    failed = learned_tree_msg(_result(False), [], Time())
    assert not failed.built and failed.xml == "" and failed.reason == "empty goal"


def test_condition_set_message_and_the_post_conditions_the_executor_sends_with_each_skill() -> None:
    msg = condition_set_msg(_result(True), Time(sec=1))
    assert [a.action for a in msg.actions] == ["Grasp"]
    assert [(c.feature, c.min, c.max) for c in msg.actions[0].pre] == [("d_a_b", 0.0, 0.1)]
    assert [(c.feature, c.min, c.max) for c in msg.goal] == [("dz_a_b", 0.2, 0.3)]
    extra = ActionConditionsMsg(action="Drop", post=[ConditionMsg(feature="d_b_c", min=-1.0, max=1.0)])
    by_action = post_conditions_by_action(ConditionSet(actions=[*msg.actions, extra]))
    assert {a: [(c.feature, c.min, c.max) for c in cs] for a, cs in by_action.items()} == {
        "Grasp": [("dz_a_b", 0.2, 0.3)], "Drop": [("d_b_c", -1.0, 1.0)]}


def test_recorder_status_idle_and_recording() -> None:
    idle = recorder_status_msg(None, "/demos", ["p01/demo_001"], [], "ready", Time())
    assert not idle.recording and idle.participant == "" and list(idle.demonstrations) == ["p01/demo_001"]
    assert idle.action_label == ""
    busy = recorder_status_msg(RecordingProgress("p02", "demo_003", n_samples=42), "/demos", [], ["p01/x"], "rec",
                               Time(sec=5), "Grasp-Trash")
    assert busy.recording and (busy.participant, busy.demonstration, busy.n_samples) == ("p02", "demo_003", 42)
    assert list(busy.interrupted) == ["p01/x"] and busy.message == "rec" and busy.action_label == "Grasp-Trash"


def test_node_status_messages_are_made_once_and_updated_in_place() -> None:
    msgs = node_status_msgs([TreeNodeInfo(0, 0, "ReactiveSequence", "root"), TreeNodeInfo(1, 0, "RunAction", "Grasp")])
    assert [(m.id, m.parent_id, m.type, m.name, m.status) for m in msgs] == [
        (0, 0, "ReactiveSequence", "root", 0), (1, 0, "RunAction", "Grasp", 0)]
    update_node_status_msgs(msgs, [1, 1], ["", "Grasp: running"])
    assert [(m.status, m.message) for m in msgs] == [(1, ""), (1, "Grasp: running")]


@pytest.mark.parametrize(("encoding", "shape"), [("mono8", (3, 4)), ("bgr8", (3, 4, 3)), ("rgba8", (3, 4, 4))])
def test_images_round_trip_pixel_for_pixel(encoding, shape) -> None:
    pixels = np.arange(np.prod(shape), dtype=np.uint8).reshape(shape)
    msg = array_to_image(pixels, encoding, Time(sec=2), "cam")
    assert (msg.height, msg.width, msg.step, msg.header.frame_id) == (3, 4, 4 * (shape[2] if len(shape) == 3 else 1),
                                                                      "cam")
    assert np.array_equal(image_to_array(msg), pixels)


def test_row_padding_is_dropped() -> None:
    rows = np.array([[1, 2, 3, 0, 0], [4, 5, 6, 0, 0]], dtype=np.uint8)  # step 5 for 3 pixels
    msg = Image(height=2, width=3, encoding="mono8", step=5, data=rows.tobytes())
    assert image_to_array(msg).tolist() == [[1, 2, 3], [4, 5, 6]]


@pytest.mark.parametrize(("msg", "message"), [
    (Image(height=1, width=1, encoding="yuv422", step=2, data=b"\0\0"), "unsupported image encoding 'yuv422'"),
    (Image(height=0, width=4, encoding="mono8", step=4), r"empty image \(4x0\)"),
    (Image(height=1, width=4, encoding="bgr8", step=4, data=b"\0" * 4), "step 4 is less than a row of 4 pixels"),
    (Image(height=2, width=2, encoding="mono8", step=2, data=b"\0" * 3), "3 bytes of data for 2 rows of 2 bytes"),
])
def test_unusable_images_are_image_errors(msg, message) -> None:
    with pytest.raises(ImageError, match=message):
        image_to_array(msg)
    with pytest.raises(ImageError, match="expected 3 channel"):
        array_to_image(np.zeros((2, 2), np.uint8), "bgr8")


def test_camera_info_round_trips_and_a_bad_one_is_a_config_error() -> None:
    camera = make_camera(640, 480, [600.0, 0, 320, 0, 610.0, 240, 0, 0, 1], [0.1, -0.2, 0, 0, 0.05])
    msg = camera_to_camera_info(camera, Time(sec=1), "cam")
    assert list(msg.p) == [600.0, 0, 320, 0, 0, 610.0, 240, 0, 0, 0, 1, 0]
    back = camera_info_to_camera(msg)
    assert back.same_as(camera) and (back.width, back.height) == (640, 480)
    msg.k = [0.0] * 9
    with pytest.raises(ConfigError, match="camera_info"):
        camera_info_to_camera(msg)
