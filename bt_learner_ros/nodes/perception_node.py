"""perception_node: ArUco markers on the hand and the objects -> distance features (FeatureFrame).

Live from a camera (``image`` + ``camera_info``) or from a video file (parameter ``video``), through the
same core as ``bt-learn perceive`` (:class:`bt_learner_ros.perception.pipeline.PerceptionPipeline`).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import rclpy
from bt_learner_msgs.msg import FeatureFrame
from builtin_interfaces.msg import Time
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import CameraInfo, Image

from bt_learner_ros.errors import BtLearnerError, ConfigError
from bt_learner_ros.nodes.conversions import (
    array_to_image,
    camera_info_to_camera,
    feature_frame,
    image_to_array,
    stamp_to_seconds,
)
from bt_learner_ros.nodes.params import declare, parameter
from bt_learner_ros.nodes.spinning import spin_until_shutdown
from bt_learner_ros.perception.config import load_camera, load_markers
from bt_learner_ros.perception.pipeline import FeatureFrameResult, PerceptionPipeline
from bt_learner_ros.perception.video import VideoSource

NODE_NAME = "perception_node"
#: Seconds between two repetitions of the same runtime error in the log.
ERROR_THROTTLE = 5.0
#: The camera's topics (``image``, ``camera_info``): best effort (matching every camera driver) and only the
#: newest message kept. A node slower than its camera then processes the newest image and never the ones
#: that came while it was busy, so an image's features are out one frame's cost after it; the sensor-data
#: profile's queue of 5 made that up to 5 frames' cost once perception fell behind (image -> features
#: p50 187-208 ms in ``make demo`` on a loaded 2-core machine, each frame 40 ms there).
CAMERA_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)


#: OpenCV's threads for one image. One: the images come one at a time and each is small, so OpenCV's
#: worker threads (one per core by default) cost more CPU than they save -- measured on the 2-core machine,
#: 30 frames/s of the simulated 640x480 webcam: perception's process 61-66 % of a core with its default,
#: 46-48 % with one, image -> features latency the same (p50 15-16 ms, p99 21-23 ms); in ``make demo``, where
#: the world's rendering and the executor share the two cores, 0.4-8.2 % of the frames were dropped with
#: OpenCV's default in every node and 0-0.8 % with one thread.
OPENCV_THREADS = 1


def _default_markers_file() -> str:
    try:
        from ament_index_python.packages import get_package_share_directory

        return str(Path(get_package_share_directory("bt_learner_ros")) / "config" / "markers.yaml")
    except (ImportError, LookupError, ValueError):
        return "config/markers.yaml"


@dataclass(frozen=True)
class PerceptionNodeConfig:
    """The node's parameters (see :class:`PerceptionNode`); all read-only."""

    markers_file: str = parameter(None, "markers YAML: dictionary, marker_length, markers (id: object), reference, ...",
                                  read_only=True, default_factory=_default_markers_file)
    camera_file: str = parameter("", "camera_info YAML; empty = intrinsics from the camera_info topic", read_only=True)
    video: str = parameter("", "video file to read instead of subscribing to image", read_only=True)
    video_rate: float = parameter(0.0, "video playback rate, frames per second (0 = the file's)", low=0.0,
                                  high=1000.0, read_only=True)
    video_loop: bool = parameter(False, "restart the video at its end instead of exiting", read_only=True)
    publish_debug_image: bool = parameter(False, "publish ~/debug_image with the detected markers and axes drawn",
                                          read_only=True)
    opencv_threads: int = parameter(OPENCV_THREADS, "threads OpenCV may use for one image (0 = one per core, "
                                    "OpenCV's default)", low=0, high=256, read_only=True)


class PerceptionNode(Node):
    """Detects ArUco markers and publishes the distance features of every image.

    Parameters (read once at start-up):
        markers_file (str): the markers YAML (default: the package's ``config/markers.yaml``).
        camera_file (str): camera intrinsics in the ``camera_info`` YAML format; when empty, the
            intrinsics come from the ``camera_info`` topic. Required with ``video``.
        video (str): a video file to read instead of subscribing to ``image``.
        video_rate (float): frames per second to play the video at; 0 = the file's own rate.
        video_loop (bool): start the video again at its end (otherwise the node exits at the end).
        publish_debug_image (bool): publish ``~/debug_image`` with the markers and their axes drawn.
        opencv_threads (int, 1): threads OpenCV may use for one image (``cv2.setNumThreads``; 0 = one per
            core, OpenCV's default; see :data:`OPENCV_THREADS`).

    Subscriptions (best effort, depth 1: the newest image is processed, see :data:`CAMERA_QOS`; relative
    names, remap them):
        image (sensor_msgs/Image): mono8, bgr8, rgb8, bgra8 or rgba8.
        camera_info (sensor_msgs/CameraInfo): the intrinsics, unless ``camera_file`` is given.

    Publications:
        features (bt_learner_msgs/FeatureFrame): the contract features, stamped with the image's stamp,
            ``frame_id`` = the reference object (or the image's frame without a reference); NaN = unseen.
        ~/debug_image (sensor_msgs/Image, bgr8): only when ``publish_debug_image``.

    A bad configuration file, an unknown dictionary or an unreadable video stops the node at start-up
    (:class:`~bt_learner_ros.errors.BtLearnerError`); a bad image or camera_info at runtime is logged
    (throttled) and skipped.
    """

    def __init__(self, **node_options: Any) -> None:
        """``node_options``: :class:`rclpy.node.Node`'s keyword arguments (e.g. ``context``)."""
        super().__init__(NODE_NAME, **node_options)
        try:
            self.config = declare(self, PerceptionNodeConfig)
            self._set_up()
        except BaseException:
            self.destroy_node()
            raise

    def _set_up(self) -> None:
        config = self.config
        cv2.setNumThreads(config.opencv_threads if config.opencv_threads > 0 else cv2.getNumberOfCPUs())
        markers = load_markers(config.markers_file)
        camera = load_camera(config.camera_file) if config.camera_file else None
        self.pipeline = PerceptionPipeline(markers, camera)
        self.finished = Future()  # done at the end of a video that does not loop
        self._frames = 0
        self._camera_info_key: tuple | None = None  # the last usable camera_info's contents
        self._features_pub = self.create_publisher(FeatureFrame, "features", 10)
        # reliable (matches reliable and best-effort viewers), keeping only the latest image
        self._debug_pub = (self.create_publisher(Image, "~/debug_image", 1)
                           if config.publish_debug_image else None)
        self._video: VideoSource | None = None
        tracked = ", ".join(f"{name} (id {i})" for i, name in markers.markers.items())
        frame = markers.frame_id or "the camera frame"
        if config.video:
            if camera is None:
                raise ConfigError(f"parameter 'camera_file' is required with 'video' ({config.video})")
            self._video = VideoSource(config.video)
            rate = config.video_rate or self._video.fps
            self.create_timer(1.0 / rate, self._on_video_timer)
            self.get_logger().info(f"reading {config.video} at {rate:g} frames/s; tracking {tracked}; "
                                   f"features in {frame}")
        else:
            self.create_subscription(Image, "image", self._on_image, CAMERA_QOS)
            if camera is None:
                self.create_subscription(CameraInfo, "camera_info", self._on_camera_info, CAMERA_QOS)
            self.get_logger().info(f"tracking {tracked}; features in {frame}; listening on "
                                   f"{self.resolve_topic_name('image')}")

    def _on_camera_info(self, msg: CameraInfo) -> None:
        # a camera sends the same calibration with every image: only a new one is read
        key = (msg.width, msg.height, msg.distortion_model, tuple(msg.k), tuple(msg.d))
        if key == self._camera_info_key:
            return
        try:
            camera = camera_info_to_camera(msg)
        except BtLearnerError as err:
            self.get_logger().error(f"ignoring camera_info: {err}", throttle_duration_sec=ERROR_THROTTLE)
            return
        self._camera_info_key = key
        if not camera.same_as(self.pipeline.camera):
            self.pipeline.set_camera(camera)
            self.get_logger().info(f"camera intrinsics from camera_info: {camera.width}x{camera.height}, "
                                   f"fx={camera.matrix[0, 0]:.1f}, fy={camera.matrix[1, 1]:.1f}")

    def _on_image(self, msg: Image) -> None:
        stamp = msg.header.stamp
        if stamp.sec == 0 and stamp.nanosec == 0:  # unstamped: the time it arrived
            stamp = self.get_clock().now().to_msg()
        try:
            pixels = image_to_array(msg)
            self._process(pixels, msg.encoding, stamp, msg.header.frame_id)
        except BtLearnerError as err:
            self.get_logger().error(f"skipping image: {err}", throttle_duration_sec=ERROR_THROTTLE)

    def _on_video_timer(self) -> None:
        if self._video is None or self.finished.done():
            return
        item = self._video.read()
        if item is None:
            if self.config.video_loop and self._frames:
                self._video.rewind()
                self.pipeline.reset()
                item = self._video.read()
            if item is None:
                self.get_logger().info(f"end of {self.config.video} after {self._frames} frames")
                self.finished.set_result(self._frames)
                return
        _, frame = item
        try:
            self._process(frame, "bgr8", self.get_clock().now().to_msg(), "")
        except BtLearnerError as err:
            self.get_logger().error(f"skipping video frame: {err}", throttle_duration_sec=ERROR_THROTTLE)

    def _process(self, pixels: np.ndarray, encoding: str, stamp: Time, image_frame_id: str) -> FeatureFrameResult:
        result = self.pipeline.process(pixels, encoding, stamp_to_seconds(stamp))
        frame_id = self.pipeline.frame_id or image_frame_id
        self._features_pub.publish(feature_frame(self.pipeline.names, result.values, stamp, frame_id))
        if self._debug_pub is not None:
            drawn = self.pipeline.draw(pixels, encoding, result)
            self._debug_pub.publish(array_to_image(drawn, "bgr8", stamp, image_frame_id))
        self._frames += 1
        return result

    def destroy_node(self) -> None:
        if getattr(self, "_video", None) is not None:
            self._video.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    try:
        node = PerceptionNode()
    except (BtLearnerError, ParameterException) as err:
        print(f"{NODE_NAME}: error: {err}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    spin_until_shutdown(node, lambda: rclpy.spin_until_future_complete(node, node.finished))
    return 0


if __name__ == "__main__":
    sys.exit(main())
