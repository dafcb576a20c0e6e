"""The set-up works for real: bt_learner_msgs messages travel over DDS between processes."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from bt_learner_msgs.msg import FeatureFrame
from ros_helpers import RosPeer, spawn, wait_until

PEER = str(Path(__file__).with_name("dds_peer.py"))


def test_two_processes_exchange_a_feature_frame(tmp_path: Path) -> None:
    out = tmp_path / "frame.json"
    with spawn([sys.executable, PEER, "publish", "/setup_test/features"], tmp_path, "publisher") as publisher:
        echo = spawn([sys.executable, PEER, "echo", "/setup_test/features", str(out)], tmp_path, "echo")
        code = echo.popen.wait(timeout=30)
        assert code == 0, echo.output() + publisher.output()
    frame = json.loads(out.read_text())
    assert frame == {"names": ["d_hand_trash", "dz_hand_trash"], "values": [0.042, None], "frame_id": "table",
                     "sec": 42}


def test_latched_topic_reaches_a_late_subscriber(tmp_path: Path) -> None:
    with spawn([sys.executable, PEER, "publish", "/setup_test/latched", "--latched"], tmp_path, "publisher") as pub:
        with RosPeer("late_subscriber") as peer:
            # wait until the publisher is up and has published its only message: then subscribe, late
            assert wait_until(lambda: peer.node.count_publishers("/setup_test/latched") == 1
                              and "published the latched frame" in pub.output(), 20), pub.output()
            received: list[FeatureFrame] = []
            latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            peer.node.create_subscription(FeatureFrame, "/setup_test/latched", received.append, latched)
            assert peer.wait_for(lambda: bool(received), 20), pub.output()
    assert list(received[0].names) == ["d_hand_trash", "dz_hand_trash"]
    assert received[0].values[0] == 0.042 and math.isnan(received[0].values[1])
