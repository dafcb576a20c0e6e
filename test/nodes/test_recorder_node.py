"""recorder_node over real DDS: record, write CSV + MCAP, refuse unlabelled demonstrations, survive kill -9."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from bt_learner_msgs.msg import FeatureFrame, RecorderStatus
from bt_learner_msgs.srv import StartDemonstration, StopDemonstration
from bt_learner_ros.data.dataset import read_demonstration
from bt_learner_ros.nodes.conversions import feature_frame, seconds_to_stamp
from ros_helpers import Process, RosPeer, executable, spawn, wait_until, warm_up

NAMES = ["d_hand_trash", "dz_hand_trash"]
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def start_recorder(tmp_path: Path, ns: str, out: Path, log: str = "recorder") -> Process:
    return spawn([executable("recorder_node"), "--ros-args", "-r", f"__ns:={ns}", "-p", f"output_dir:={out}",
                  "-p", "participant:=alice", "-p", "status_period_s:=0.1", "-p", "flush_period_s:=0.1"],
                 tmp_path, log)


class RecorderClient:
    """The test's side: publishers of features and labels, the services, the latched status."""

    def __init__(self, peer: RosPeer, ns: str) -> None:
        node = peer.node
        self.peer = peer
        self.features = node.create_publisher(FeatureFrame, f"{ns}/features", RELIABLE)
        self.labels = node.create_publisher(String, f"{ns}/action_label", RELIABLE)
        self.start_client = node.create_client(StartDemonstration, f"{ns}/recorder/start")
        self.stop_client = node.create_client(StopDemonstration, f"{ns}/recorder/stop")
        self.statuses: list[RecorderStatus] = []
        node.create_subscription(RecorderStatus, f"{ns}/recorder/status", self.statuses.append, LATCHED)
        self.t = 1000.0
        self.sent = 0  # frames published since the last start (what the recorder must hold)

    def ready(self, process: Process) -> None:
        assert self.start_client.wait_for_service(timeout_sec=30), process.output()
        assert wait_until(lambda: self.features.get_subscription_count() == 1
                          and self.labels.get_subscription_count() == 1, 20), process.output()
        # a harmless first call of each service, resent until answered (see call_until_answered)
        refused = warm_up(self.start_client, StartDemonstration.Request(demonstration="../warm-up"), process.output)
        assert not refused.success and "demonstration name" in refused.message
        assert not warm_up(self.stop_client, StopDemonstration.Request(), process.output).success

    def call(self, client, request, process: Process):  # noqa: ANN001, ANN201
        future = client.call_async(request)
        assert wait_until(future.done, 30), process.output()
        return future.result()

    def start(self, process: Process, participant: str = "", demonstration: str = "") -> StartDemonstration.Response:
        response = self.call(self.start_client, StartDemonstration.Request(participant=participant,
                                                                           demonstration=demonstration), process)
        if response.success:
            self.sent = 0
            assert wait_until(lambda: self.last() is not None and self.last().recording
                              and self.last().demonstration == response.demonstration.split("/")[-1], 20), (
                f"status {self.last()}\n{process.output()}")
        return response

    def stop(self, process: Process, discard: bool = False) -> StopDemonstration.Response:
        return self.call(self.stop_client, StopDemonstration.Request(discard=discard), process)

    def label(self, text: str, process: Process) -> None:
        """Publish an action label once the recorder holds every frame sent so far, and wait until its
        status shows the label: labels and frames travel on two topics, which DDS does not order."""
        self.wait_samples(self.sent, process)
        self.labels.publish(String(data=text))
        assert wait_until(lambda: self.last() is not None and self.last().action_label == text.strip(), 20), (
            f"label {text!r} not received: status {self.last()}\n{process.output()}")

    def frames(self, n: int, value: float = 0.1) -> None:
        for i in range(n):
            self.t += 0.01
            self.features.publish(feature_frame(NAMES, [value + i * 0.001, math.nan if i % 2 else 0.5],
                                                seconds_to_stamp(self.t)))
        self.sent += n

    def last(self) -> RecorderStatus | None:
        return self.statuses[-1] if self.statuses else None

    def wait_samples(self, n: int, process: Process) -> None:
        """Wait until the recorder's status shows ``n`` samples of the demonstration being recorded."""
        if self.last() is not None and not self.last().recording and n == 0:
            return
        assert wait_until(lambda: self.last() is not None and self.last().n_samples == n, 20), (
            f"status {self.last()}\n{process.output()}")


def record_demo(client: RecorderClient, process: Process, n_each: int = 5) -> StopDemonstration.Response:
    client.label("", process)
    client.frames(n_each)
    client.label("Grasp-Trash", process)
    client.frames(n_each, 0.02)
    client.label("Drop-Trash", process)
    client.frames(n_each, 0.3)
    client.wait_samples(3 * n_each, process)
    return client.stop(process)


def test_records_a_demonstration_as_csv_and_mcap(tmp_path: Path) -> None:
    out = tmp_path / "demos"
    with start_recorder(tmp_path, "/rec1", out) as recorder, RosPeer("rec1_test") as peer:
        client = RecorderClient(peer, "/rec1")
        client.ready(recorder)
        started = client.start(recorder)
        assert started.success and started.demonstration == "alice/demo_001", started.message
        stopped = record_demo(client, recorder)
        assert stopped.success, stopped.message
        assert stopped.n_samples == 15
        assert wait_until(lambda: client.last().demonstrations == ["alice/demo_001"] and not client.last().recording,
                          10), client.last()
    csv_path = out / "alice" / "demo_001.csv"
    assert Path(stopped.csv_path) == csv_path
    demo = read_demonstration(csv_path)
    assert demo.feature_names == NAMES
    assert demo.n_samples == 15
    assert demo.t[0] == 0.0 and demo.t[-1] == pytest.approx(0.14, abs=1e-6)
    assert list(demo.actions) == [""] * 5 + ["Grasp-Trash"] * 5 + ["Drop-Trash"] * 5
    assert demo.values[5, 0] == pytest.approx(0.02) and math.isnan(demo.values[1, 1]) and demo.values[0, 1] == 0.5

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    bag_path = Path(stopped.bag_path)
    assert bag_path == out / "alice" / "demo_001.mcap" and (bag_path / "metadata.yaml").is_file()
    store = get_typestore(Stores.ROS2_JAZZY)
    msg_text = (Path(__file__).resolve().parents[2] / "msg_defs" / "msg" / "FeatureFrame.msg").read_text()
    store.register(get_types_from_msg(msg_text, "bt_learner_msgs/msg/FeatureFrame"))
    with Reader(bag_path) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {"/rec1/features": 15, "/rec1/action_label": 3}, counts
        frames = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()
                  if c.topic == "/rec1/features"]
    assert list(frames[0].names) == NAMES and frames[0].header.stamp.sec == 1000


def test_stop_without_labelled_sample_fails_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "demos"
    with start_recorder(tmp_path, "/rec2", out) as recorder, RosPeer("rec2_test") as peer:
        client = RecorderClient(peer, "/rec2")
        client.ready(recorder)
        not_recording = client.stop(recorder)
        assert not not_recording.success and "not recording" in not_recording.message
        assert client.start(recorder, participant="bob", demonstration="first").success
        client.label("", recorder)
        client.frames(4)
        client.wait_samples(4, recorder)
        stopped = client.stop(recorder)
        assert not stopped.success
        assert "action label" in stopped.message and stopped.csv_path == ""
        bad = client.start(recorder, demonstration="../escape")
        assert not bad.success and "demonstration name" in bad.message
    assert not (out / "bob").exists()
    assert not list((out / ".recording").rglob("*.csv*"))


def test_kill_9_mid_demonstration_loses_nothing_finished(tmp_path: Path) -> None:
    out = tmp_path / "demos"
    with RosPeer("rec3_test") as peer:
        client = RecorderClient(peer, "/rec3")
        recorder = start_recorder(tmp_path, "/rec3", out)
        try:
            client.ready(recorder)
            assert client.start(recorder).success
            assert record_demo(client, recorder).success
            finished_csv = (out / "alice" / "demo_001.csv").read_bytes()
            started = client.start(recorder)
            assert started.demonstration == "alice/demo_002"
            client.label("Grasp-Trash", recorder)
            client.frames(30)
            client.wait_samples(30, recorder)
            recorder.kill9()
        finally:
            recorder.stop()
    assert not (out / "alice" / "demo_002.csv").exists()

    # A peer of its own for the restarted recorder: the first one still counts the killed recorder's
    # subscriptions as matched until DDS lets their lease expire (Fast DDS: 20 s), so ready() waited that
    # long for one subscription each -- as long as its own bound. A new participant never meets the dead one.
    with RosPeer("rec3_test_restarted") as peer:
        client = RecorderClient(peer, "/rec3")
        restarted = start_recorder(tmp_path, "/rec3", out, "recorder_restarted")
        with restarted:
            # its start-up status (before the warm-up calls of ready() change its message)
            assert wait_until(lambda: client.last() is not None, 30), restarted.output()
            status = client.last()
            assert status.demonstrations == ["alice/demo_001"]
            assert status.interrupted == ["alice/demo_002"] and "interrupted" in status.message
            assert "discarded 1 interrupted" in restarted.output()
            client.ready(restarted)
            assert client.last().interrupted == ["alice/demo_002"]  # still listed
            taken = client.start(restarted, demonstration="demo_001")
            assert not taken.success and "exists already" in taken.message
            again = client.start(restarted)
            assert again.success and again.demonstration == "alice/demo_002", again.message
            assert record_demo(client, restarted).success
    assert (out / "alice" / "demo_001.csv").read_bytes() == finished_csv
    assert (out / "alice" / "demo_001.mcap" / "metadata.yaml").is_file()
    assert read_demonstration(out / "alice" / "demo_002.csv").n_samples == 15
    kept = list((out / ".recording" / "interrupted" / "alice").iterdir())
    assert len(kept) == 1 and kept[0].name.startswith("demo_002-")
