"""A tiny rclpy peer run as its own process by the set-up tests.

``python dds_peer.py publish TOPIC --latched`` publishes one FeatureFrame (kept for late joiners when
latched) and keeps running; ``python dds_peer.py echo TOPIC OUT.json`` waits for one frame, writes
it as JSON and exits 0 (exit 3 after a timeout).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from bt_learner_msgs.msg import FeatureFrame


def qos(latched: bool) -> QoSProfile:
    return QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("mode", choices=["publish", "echo"])
    parser.add_argument("topic")
    parser.add_argument("out", nargs="?")
    parser.add_argument("--latched", action="store_true")
    parser.add_argument("--timeout", type=float, default=20.0)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node(f"dds_peer_{args.mode}")
    try:
        if args.mode == "publish":
            pub = node.create_publisher(FeatureFrame, args.topic, qos(args.latched))
            msg = FeatureFrame(names=["d_hand_trash", "dz_hand_trash"], values=[0.042, math.nan])
            msg.header.frame_id = "table"
            msg.header.stamp.sec = 42
            if args.latched:
                pub.publish(msg)
                print("published the latched frame", flush=True)  # what a late subscriber waits for
            else:
                node.create_timer(0.05, lambda: pub.publish(msg))
            rclpy.spin(node)
            return 0
        received: list[FeatureFrame] = []
        node.create_subscription(FeatureFrame, args.topic, received.append, qos(args.latched))
        deadline = node.get_clock().now().nanoseconds + int(args.timeout * 1e9)
        while not received and node.get_clock().now().nanoseconds < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if not received:
            return 3
        frame = received[0]
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump({"names": list(frame.names), "values": [None if math.isnan(v) else v for v in frame.values],
                       "frame_id": frame.header.frame_id, "sec": frame.header.stamp.sec}, handle)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
