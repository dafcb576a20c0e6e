"""perception_node over real DDS: rendered camera images from another process in, the right features out;
bad images and camera_info at runtime are logged and skipped; bad start-up inputs exit with one line."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bt_learner_msgs.msg import FeatureFrame
from builtin_interfaces.msg import Time
from bt_learner_ros.data.features import FeatureLayout
from bt_learner_ros.nodes.conversions import array_to_image
from bt_learner_ros.perception.config import CameraModel
from bt_learner_ros.perception.detector import to_reference
from bt_learner_ros.perception.render import MarkerRenderer, facing_pose, write_video
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_helpers import RosPeer, executable, spawn, wait_until
from sensor_msgs.msg import Image

PEER = str(Path(__file__).with_name("perception_image_peer.py"))
# a table marker (id 10, 10 cm) tilted 35 degrees with the hand and the trash on it; no trashcan
SCENE = [
    {"id": 10, "position": [0.02, 0.12, 1.0], "length": 0.10, "tilt_x": 0.6, "spin": 0.2},
    {"id": 0, "position": [-0.12, 0.0, 0.9], "length": 0.06, "tilt_x": 0.2, "tilt_y": -0.3, "spin": 0.5},
    {"id": 1, "position": [0.14, -0.03, 0.85], "length": 0.06, "tilt_x": -0.25, "tilt_y": 0.3, "spin": -1.0},
]
MARKERS_YAML = """dictionary: DICT_4X4_50
marker_length: 0.06
markers: {0: hand, 1: trash, 2: trashcan}
marker_lengths: {10: 0.10}
reference: 10
hold_time: 0.0
"""
CAMERA_YAML = """image_width: 640
image_height: 480
camera_matrix: {rows: 3, cols: 3, data: [615.0, 0.0, 319.5, 0.0, 615.0, 239.5, 0.0, 0.0, 1.0]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0.0, 0.0, 0.0, 0.0, 0.0]}
"""


def expected_features() -> dict[str, float]:
    """Ground truth of SCENE: positions of hand, trash (and no trashcan) in the table marker's frame."""
    poses = {m["id"]: facing_pose(m["id"], m["position"], m["length"], m.get("tilt_x", 0.0), m.get("tilt_y", 0.0),
                                  m.get("spin", 0.0)) for m in SCENE}
    camera_positions = np.array([poses[0].translation, poses[1].translation, [np.nan] * 3])
    positions = to_reference(camera_positions, poses[10].rotation, poses[10].translation)
    layout = FeatureLayout(("hand", "trash", "trashcan"))
    return dict(zip(layout.names, layout.compute(positions)))


def write_inputs(tmp_path: Path) -> tuple[Path, Path]:
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(SCENE))
    markers = tmp_path / "markers.yaml"
    markers.write_text(MARKERS_YAML)
    return scene, markers


def assert_right_features(frame: FeatureFrame) -> None:
    expected = expected_features()
    assert list(frame.names) == list(expected)
    assert frame.header.frame_id == "marker_10"
    for name, value in zip(frame.names, frame.values):
        if math.isnan(expected[name]):
            assert math.isnan(value), name
        else:
            assert abs(value - expected[name]) < 0.005, (name, value, expected[name])


def test_node_publishes_features_of_camera_images_from_another_process(tmp_path: Path) -> None:
    scene, markers = write_inputs(tmp_path)
    ns = "/perception_test_live"
    with RosPeer("perception_test_live") as peer:
        frames: list[FeatureFrame] = []
        debug: list[Image] = []
        peer.node.create_subscription(FeatureFrame, f"{ns}/features", frames.append, 10)
        peer.node.create_subscription(Image, f"{ns}/cam_node/debug_image", debug.append, 10)
        node = spawn([executable("perception_node"), "--ros-args", "-r", "__node:=cam_node", "-r", f"__ns:={ns}",
                      "-r", "image:=camera/image", "-r", "camera_info:=camera/camera_info",
                      "-p", f"markers_file:={markers}", "-p", "publish_debug_image:=true"], tmp_path, "node")
        camera = spawn([sys.executable, PEER, f"{ns}/camera", str(scene), "--encodings", "bgr8,rgb8,mono8",
                        "--padding", "3"], tmp_path, "camera")
        with node, camera:
            assert peer.wait_for(lambda: len({f.header.stamp.sec % 3 for f in frames}) == 3 and debug, 30), \
                f"{len(frames)} frames {[f.header.stamp.sec for f in frames]}, {len(debug)} debug images\n" \
                + node.output() + camera.output()
            assert node.alive()
        log = node.log.read_text()
    for frame in frames:  # every encoding, every frame
        assert frame.header.stamp.sec >= 1000 and frame.header.stamp.nanosec == 0  # the image's stamp
        assert_right_features(frame)
    assert debug[0].encoding == "bgr8" and (debug[0].width, debug[0].height) == (640, 480)
    assert "tracking hand (id 0), trash (id 1), trashcan (id 2)" in log


def test_bad_images_and_camera_info_are_logged_and_skipped(tmp_path: Path) -> None:
    scene, markers = write_inputs(tmp_path)
    ns = "/perception_test_bad"
    with RosPeer("perception_test_bad") as peer:
        frames: list[FeatureFrame] = []
        peer.node.create_subscription(FeatureFrame, f"{ns}/features", frames.append, 10)
        node = spawn([executable("perception_node"), "--ros-args", "-r", f"__ns:={ns}",
                      "-p", f"markers_file:={markers}"], tmp_path, "node")
        camera = spawn([sys.executable, PEER, ns, str(scene), "--encodings", "yuv422,bgr8",
                        "--bad-camera-info-every", "3", "--rate", "20"], tmp_path, "camera")
        with node, camera:
            expected = ("skipping image: unsupported image encoding 'yuv422'",
                        "ignoring camera_info: camera_info: key 'camera_matrix'")
            # the frames and both complaints, whichever comes last
            assert peer.wait_for(lambda: len(frames) >= 3 and all(e in node.output() for e in expected), 30), \
                node.output() + camera.output()
            assert node.alive()
        log = node.log.read_text()
    assert "skipping image: unsupported image encoding 'yuv422'" in log
    assert "ignoring camera_info: camera_info: key 'camera_matrix'" in log
    assert log.count("unsupported image encoding") < 10  # throttled
    assert all(f.header.stamp.sec % 2 == 1 for f in frames)  # only the bgr8 frames
    assert_right_features(frames[-1])


def scene_inputs(tmp_path: Path) -> tuple[Path, Path, np.ndarray]:
    """The markers file, the camera file and the rendered image of :data:`SCENE` (640x480, the test camera)."""
    _, markers = write_inputs(tmp_path)
    camera_file = tmp_path / "camera.yaml"
    camera_file.write_text(CAMERA_YAML)
    poses = [facing_pose(m["id"], m["position"], m["length"], m.get("tilt_x", 0.0), m.get("tilt_y", 0.0),
                         m.get("spin", 0.0)) for m in SCENE]
    image = MarkerRenderer(CameraModel.pinhole(640, 480, 615.0)).render(poses, 0.6, 2.0, np.random.default_rng(0))
    return markers, camera_file, image


def test_a_busy_node_processes_the_newest_image_only(tmp_path: Path) -> None:
    """Images that come while the node is busy wait in its subscription's queue, which keeps one: the node then
    processes the newest and none of the others, so no backlog builds up behind a slow frame. The node here runs
    in the test process over real DDS and is busy in the plain sense: it does not spin while the images come."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from bt_learner_ros.nodes.perception_node import PerceptionNode

    markers, camera_file, scene = scene_inputs(tmp_path)
    blank = np.full((480, 640), 128, np.uint8)
    images = [array_to_image(blank, "mono8", Time(sec=2000 + i), "camera") for i in range(5)]
    images.append(array_to_image(scene[:, :, 0], "mono8", Time(sec=2005), "camera"))  # the newest
    ns = "/perception_test_busy"
    context = rclpy.context.Context()
    rclpy.init(args=["--ros-args", "-r", f"__ns:={ns}", "-p", f"markers_file:={markers}",
                     "-p", f"camera_file:={camera_file}"], context=context)
    try:
        with RosPeer("perception_test_busy") as peer:
            node = PerceptionNode(context=context)
            frames: list[FeatureFrame] = []
            peer.node.create_subscription(FeatureFrame, f"{ns}/features", frames.append, 10)
            # reliable, with room for every image: all of them leave; what the node keeps is its subscription's
            publisher = peer.node.create_publisher(Image, f"{ns}/image", QoSProfile(
                depth=len(images), reliability=ReliabilityPolicy.RELIABLE))
            assert wait_until(lambda: publisher.get_subscription_count() == 1
                              and node.count_publishers(f"{ns}/image") == 1
                              and peer.node.count_publishers(f"{ns}/features") == 1, 30)
            for msg in images:
                publisher.publish(msg)
            time.sleep(1.0)  # every image has arrived at the node's subscription
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            for _ in range(10):
                executor.spin_once(timeout_sec=0.1)
            assert peer.wait_for(lambda: bool(frames), 10)
            time.sleep(0.5)
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert [f.header.stamp.sec for f in frames] == [2005]
    assert_right_features(frames[0])


def test_node_reads_a_video_file_and_exits_at_its_end(tmp_path: Path) -> None:
    markers, camera_file, image = scene_inputs(tmp_path)
    video = write_video(tmp_path / "scene.avi", [image] * 40, fps=20.0, fourcc="FFV1")
    ns = "/perception_test_video"
    with RosPeer("perception_test_video") as peer:
        frames: list[FeatureFrame] = []
        peer.node.create_subscription(FeatureFrame, f"{ns}/features", frames.append, 50)
        # the node starts publishing as soon as it is up, before the test's subscription may be matched on a
        # loaded machine: played at 10 frames/s, the 40 frames last 4 s, and the test needs one of them
        node = spawn([executable("perception_node"), "--ros-args", "-r", f"__ns:={ns}", "-p",
                      f"markers_file:={markers}", "-p", f"camera_file:={camera_file}", "-p", f"video:={video}",
                      "-p", "video_rate:=10.0"], tmp_path, "node")
        with node:
            assert wait_until(lambda: not node.alive(), 60), node.output()
            assert node.popen.returncode == 0, node.output()
        assert peer.wait_for(lambda: len(frames) >= 1, 5), node.output()
    assert "end of" in node.log.read_text() and "after 40 frames" in node.log.read_text()  # every frame, then exit
    assert len(frames) <= 40
    assert_right_features(frames[-1])


BAD_STARTS = {
    "malformed markers YAML": ("markers", MARKERS_YAML.replace("{0: hand,", "{0: hand"), "not valid YAML"),
    "unknown dictionary": ("markers", MARKERS_YAML.replace("DICT_4X4_50", "DICT_5X5_3"), "key 'dictionary'"),
    "object name with _": ("markers", MARKERS_YAML.replace("trashcan", "trash_can"), "key 'markers.2'"),
    "malformed camera file": ("camera", CAMERA_YAML.replace("data: [615.0", "data: [x"), "key 'camera_matrix'"),
    "unreadable video": ("video", "not a video", "cannot open as a video"),
}


@pytest.mark.parametrize("case", sorted(BAD_STARTS))
def test_bad_start_up_input_exits_with_one_line(tmp_path: Path, case: str) -> None:
    which, text, expected = BAD_STARTS[case]
    files = {"markers": tmp_path / "markers.yaml", "camera": tmp_path / "camera.yaml", "video": tmp_path / "v.avi"}
    files["markers"].write_text(MARKERS_YAML)
    files["camera"].write_text(CAMERA_YAML)
    files[which].write_text(text)
    argv = [executable("perception_node"), "--ros-args", "-p", f"markers_file:={files['markers']}",
            "-p", f"camera_file:={files['camera']}"]
    if which == "video":
        argv += ["-p", f"video:={files['video']}"]
    result = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"perception_node: error: {files[which]}: ") and expected in lines[0], lines[0]


def test_video_without_camera_file_exits_with_one_line(tmp_path: Path) -> None:
    _, markers = write_inputs(tmp_path)
    result = subprocess.run([executable("perception_node"), "--ros-args", "-p", f"markers_file:={markers}",
                             "-p", f"video:={tmp_path / 'v.avi'}"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip() == f"perception_node: error: parameter 'camera_file' is required with 'video' " \
                                    f"({tmp_path / 'v.avi'})"
