"""recorder_node: records demonstrations (feature frames + action labels) as contract CSV + rosbag2 MCAP."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import rclpy
from ament_index_python.packages import get_package_share_directory
from bt_learner_msgs.msg import FeatureFrame, RecorderStatus
from bt_learner_msgs.srv import StartDemonstration, StopDemonstration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from bt_learner_ros.data.recording import DemonstrationRecorder, RawTopic, make_typestore
from bt_learner_ros.errors import BtLearnerError
from bt_learner_ros.nodes.conversions import recorder_status_msg, stamp_to_seconds
from bt_learner_ros.nodes.params import declare, parameter
from bt_learner_ros.nodes.spinning import spin_until_shutdown

FEATURE_FRAME_TYPE = "bt_learner_msgs/msg/FeatureFrame"
STRING_TYPE = "std_msgs/msg/String"


@dataclass(frozen=True)
class RecorderConfig:
    """The recorder's parameters (see :class:`RecorderNode`)."""

    output_dir: str = parameter("demonstrations", "Dataset folder: <output_dir>/<participant>/")
    participant: str = parameter("participant", "Participant used when a start request names none")
    bag: bool = parameter(True, "Also write a rosbag2 MCAP bag of the raw topics per demonstration")
    max_duration_s: float = parameter(0.0, "Stop (and write) a demonstration after this long, seconds; 0 = unlimited",
                                      low=0.0, high=86400.0)
    flush_period_s: float = parameter(0.5, "Journal flush period while recording, seconds", low=0.01, high=3600.0)
    status_period_s: float = parameter(1.0, "Status period while recording, seconds", low=0.01, high=3600.0)
    queue_depth: int = parameter(200, "Depth of the reliable subscription queues, messages", low=1, high=100000)


def _feature_frame_msg_text() -> str:
    """The FeatureFrame .msg definition installed with bt_learner_msgs (registered in the bag's type store)."""
    share = Path(get_package_share_directory("bt_learner_msgs"))
    return (share / "msg" / "FeatureFrame.msg").read_text(encoding="utf-8")


class RecorderNode(Node):
    """Records human demonstrations to disk, one at a time, crash-safely.

    Each finished demonstration is ``<output_dir>/<participant>/<demo>.csv`` (the dataset contract: ``t``
    relative to the first frame's header stamp, ``action`` = the label sent last before the frame was sent
    -- by DDS's source timestamps, so a recorder that falls behind does not give a new label to the frames
    queued ahead of it --, one column per feature)
    and ``<output_dir>/<participant>/<demo>.mcap/`` (rosbag2 MCAP of the raw ``features`` and
    ``action_label`` messages). See :mod:`bt_learner_ros.data.recording` for the crash-safety protocol.

    Parameters:
        output_dir (string, ``demonstrations``): the dataset folder.
        participant (string, ``participant``): used when a start request names none.
        bag (bool, true): also write the rosbag2 MCAP bag of the raw topics.
        max_duration_s (double, 0 = unlimited): a demonstration is stopped (and written) after this long.
        flush_period_s (double, 0.5): how often the journal is flushed while recording.
        status_period_s (double, 1.0): status period while recording (also published on every change).
        queue_depth (int, 200): subscription queue depth (reliable), frames buffered while writing.

    Subscriptions:
        features (bt_learner_msgs/FeatureFrame, reliable): one CSV row per frame while recording.
        action_label (std_msgs/String, reliable): the action being demonstrated; empty = none.

    Services:
        ~/start (bt_learner_msgs/StartDemonstration): start a demonstration (participant/name from the
            request, else the parameter / the next free ``demo_NNN``).
        ~/stop (bt_learner_msgs/StopDemonstration): stop and write it (or discard it); fails, writing
            nothing, when no sample carries an action label.

    Publishers:
        ~/status (bt_learner_msgs/RecorderStatus, transient-local): on start-up, on every change (a new
            action label included), and every ``status_period_s`` while recording.
    """

    def __init__(self) -> None:
        super().__init__("recorder")
        self.config = declare(self, RecorderConfig)
        self._features_topic = self.resolve_topic_name("features")
        self._label_topic = self.resolve_topic_name("action_label")
        topics, typestore = [], None
        if self.config.bag:
            topics = [RawTopic(self._features_topic, FEATURE_FRAME_TYPE), RawTopic(self._label_topic, STRING_TYPE)]
            typestore = make_typestore({FEATURE_FRAME_TYPE: _feature_frame_msg_text()})
        self.recorder = DemonstrationRecorder(self.config.output_dir, topics, typestore)
        report = self.recorder.recover()
        self._interrupted = report.interrupted
        self._message = "ready"
        for label in report.rolled_forward:
            self.get_logger().info(f"completed the finalisation of {label} interrupted by a crash: finished")
        if report.interrupted:
            self._message = (f"discarded {len(report.interrupted)} interrupted demonstration(s): "
                             f"{', '.join(report.interrupted)} (partial files kept in "
                             f"{self.recorder.recording_root / 'interrupted'})")
            self.get_logger().warning(self._message)
        self._warned_remap = False

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        reliable = QoSProfile(depth=self.config.queue_depth, reliability=ReliabilityPolicy.RELIABLE)
        self.status_pub = self.create_publisher(RecorderStatus, "~/status", latched)
        self.create_subscription(FeatureFrame, "features", self._on_features, reliable, raw=True)
        self.create_subscription(String, "action_label", self._on_label, reliable, raw=True)
        self.create_service(StartDemonstration, "~/start", self._on_start)
        self.create_service(StopDemonstration, "~/stop", self._on_stop)
        self.create_timer(self.config.flush_period_s, self._on_flush_timer)
        self.create_timer(self.config.status_period_s, self._on_status_timer)
        self.get_logger().info(
            f"recording to {Path(self.config.output_dir).resolve()} ({len(self.recorder.finished())} finished "
            f"demonstrations there); bag={'on' if self.config.bag else 'off'}")
        self.publish_status()

    # -- callbacks ---------------------------------------------------------------------------------------
    # Both callbacks take the message info (rclpy passes it only to a callback with two parameters, none of
    # them optional): its DDS source timestamp matches each frame with the label sent before it.
    def _on_features(self, data: bytes, info: dict) -> None:
        if not self.recorder.recording:
            return
        if self.recorder.sent_before_start(_sent(info)):  # queued ahead of the start: no demonstration's
            return
        now_ns = self.get_clock().now().nanoseconds
        msg = deserialize_message(data, FeatureFrame)
        stamp = stamp_to_seconds(msg.header.stamp)
        if stamp == 0.0:  # an unstamped frame: use the arrival time
            stamp = now_ns * 1e-9
        try:
            self.recorder.write_raw(self._features_topic, now_ns, data)
            same = self.recorder.add_frame(stamp, msg.names, msg.values, _sent(info))
        except (BtLearnerError, OSError) as err:
            self.get_logger().error(f"frame not recorded: {err}")
            return
        if not same and not self._warned_remap:
            self._warned_remap = True
            self.get_logger().warning("a feature frame's names differ from the first frame's; mapping by name "
                                      "(missing = NaN, new features dropped)")

    def _on_label(self, data: bytes, info: dict) -> None:
        msg = deserialize_message(data, String)
        changed = msg.data.strip() != self.recorder.label
        if changed:
            self.get_logger().info(f"action label: {msg.data.strip() or '(none)'}")
        self.recorder.set_label(msg.data, _sent(info))
        if self.recorder.recording:
            self.recorder.write_raw(self._label_topic, self.get_clock().now().nanoseconds, data)
        if changed:
            self.publish_status()

    def _on_start(self, request: StartDemonstration.Request,
                  response: StartDemonstration.Response) -> StartDemonstration.Response:
        try:
            progress = self.recorder.start(request.participant or self.config.participant, request.demonstration)
        except (BtLearnerError, OSError) as err:
            response.success, response.message = False, str(err)
            self.get_logger().warning(f"start refused: {err}")
            return response
        self._warned_remap = False
        if self.recorder.label:
            self.recorder.write_raw(self._label_topic, self.get_clock().now().nanoseconds,
                                    _serialize_label(self.recorder.label))
        response.success, response.demonstration = True, progress.label
        self._message = f"recording {progress.label}"
        self.get_logger().info(self._message)
        self.publish_status()
        return response

    def _on_stop(self, request: StopDemonstration.Request,
                 response: StopDemonstration.Response) -> StopDemonstration.Response:
        return self._stop(request.discard, response)

    def _stop(self, discard: bool, response: StopDemonstration.Response) -> StopDemonstration.Response:
        progress = self.recorder.progress
        try:
            finished = self.recorder.stop(discard)
        except (BtLearnerError, OSError) as err:
            response.success, response.message = False, str(err)
            self._message = f"stop: {err}"
            self.get_logger().warning(self._message)
            self.publish_status()
            return response
        response.success = True
        if finished is None:
            self._message = f"discarded {progress.label if progress else ''} on request"
        else:
            response.csv_path = str(finished.csv_path)
            response.bag_path = str(finished.bag_path or "")
            response.n_samples = finished.n_samples
            extra = f"; {progress.skipped} frame(s) with a non-increasing stamp kept only in the bag" \
                if progress and progress.skipped else ""
            self._message = f"wrote {finished.label}: {finished.n_samples} samples{extra}"
        response.message = self._message
        self.get_logger().info(self._message)
        self.publish_status()
        return response

    def _on_flush_timer(self) -> None:
        self.recorder.flush()
        progress = self.recorder.progress
        max_s = self.config.max_duration_s
        if progress is not None and max_s > 0 and self._elapsed(progress.started) > max_s:
            self.get_logger().info(f"{progress.label} reached max_duration_s={max_s:g}: stopping")
            self._stop(False, StopDemonstration.Response())

    @staticmethod
    def _elapsed(started: float) -> float:
        return time.time() - started

    def _on_status_timer(self) -> None:
        if self.recorder.recording:
            self.publish_status()

    def publish_status(self) -> None:
        self.status_pub.publish(recorder_status_msg(
            self.recorder.progress, str(self.config.output_dir), self.recorder.finished(), self._interrupted,
            self._message, self.get_clock().now().to_msg(), self.recorder.label))

    def destroy_node(self) -> None:
        if self.recorder.recording:
            self.get_logger().warning(f"shutting down while recording {self.recorder.progress.label}: "  # type: ignore[union-attr]
                                      "it will be found interrupted (and discarded) on restart")
        self.recorder.close()
        super().destroy_node()


def _sent(info: dict | None) -> float | None:
    """When a message was sent (DDS's source timestamp, seconds; None when the middleware gives none): labels
    and frames are matched by it (:meth:`~bt_learner_ros.data.recording.DemonstrationRecorder.add_frame`)."""
    stamp = (info or {}).get("source_timestamp")
    return stamp * 1e-9 if stamp else None


def _serialize_label(label: str) -> bytes:
    return serialize_message(String(data=label))


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    spin_until_shutdown(RecorderNode())


if __name__ == "__main__":
    main()
