"""Latency from a feature frame to the ExecuteSkill goal it triggers, over DDS (target: p99 <= 10 ms).

A real executor_node process ticks a backchained tree (``--nodes``, default 300). This process
publishes the features and hosts the ExecuteSkill server. Each round publishes one frame in which the
last action's goal no longer holds -- the tree must start that action -- and measures the time from
``publish()`` to the server's goal callback (one clock: both in this process). Then a frame where the
goal holds again makes the tree halt the action (the server sees the cancel) before the next round,
after a random pause so rounds fall at every phase of the tick timer.

    scripts/with_env.sh python benchmarks/bench_latency.py [--rounds 300] [--nodes 300]
        [--tick-rate 20] [--no-tick-on-events]
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_executor import backchained_tree, world  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=300)
    parser.add_argument("--nodes", type=int, default=300)
    parser.add_argument("--tick-rate", type=float, default=20.0, help="executor tick_rate_hz")
    parser.add_argument("--tick-on-events", action=argparse.BooleanOptionalAction, default=True)
    args = parser.parse_args()

    import rclpy
    from rclpy.action import ActionServer, CancelResponse, GoalResponse
    from rclpy.callback_groups import ReentrantCallbackGroup
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from bt_learner_msgs.action import ExecuteSkill
    from bt_learner_msgs.msg import FeatureFrame, LearnedTree
    from bt_learner_ros.bt.tree import to_xml
    from bt_learner_ros.nodes.conversions import feature_frame

    tree = backchained_tree(args.nodes)
    values = world(tree, "all-goals-hold")
    last_post = f"post_{len(tree.children) - 1}"
    action = f"A{len(tree.children) - 1}"
    ns = f"/bench_lat_{os.getpid()}"
    exe = REPO / "install" / "bt_learner_ros" / "lib" / "bt_learner_ros" / "executor_node"
    log = open("/tmp/bench_latency_executor.log", "wb")
    proc = subprocess.Popen([str(exe), "--ros-args", "-r", f"__ns:={ns}", "-p", f"tick_rate_hz:={args.tick_rate}",
                             "-p", f"tick_on_events:={str(args.tick_on_events).lower()}",
                             "-p", "feature_timeout_s:=5.0"], stdout=log, stderr=log)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bench_latency", context=context)
    goal_times: list[tuple[str, int]] = []
    cancels: list[int] = []
    goal_seen, cancel_seen = threading.Event(), threading.Event()

    def on_goal(goal: ExecuteSkill.Goal) -> GoalResponse:
        goal_times.append((goal.action, time.perf_counter_ns()))
        goal_seen.set()
        return GoalResponse.ACCEPT

    def on_cancel(_: object) -> CancelResponse:
        cancels.append(time.perf_counter_ns())
        cancel_seen.set()
        return CancelResponse.ACCEPT

    def execute(handle: object) -> ExecuteSkill.Result:
        while not handle.is_cancel_requested and handle.is_active:  # type: ignore[attr-defined]
            time.sleep(0.002)
        if handle.is_cancel_requested:  # type: ignore[attr-defined]
            handle.canceled()  # type: ignore[attr-defined]
        return ExecuteSkill.Result(success=False, message="cancelled")

    ActionServer(node, ExecuteSkill, f"{ns}/execute_skill", execute_callback=execute, goal_callback=on_goal,
                 cancel_callback=on_cancel, callback_group=ReentrantCallbackGroup())
    spinner = MultiThreadedExecutor(num_threads=4, context=context)
    spinner.add_node(node)
    threading.Thread(target=spinner.spin, daemon=True).start()
    latencies: list[float] = []
    try:
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        tree_pub = node.create_publisher(LearnedTree, f"{ns}/tree", latched)
        features = node.create_publisher(FeatureFrame, f"{ns}/features", 10)
        tree_pub.publish(LearnedTree(built=True, xml=to_xml(tree)))
        names = list(values)

        def frame(goal_holds: bool) -> FeatureFrame:
            values[last_post] = 0.5 if goal_holds else 2.0
            return feature_frame(names, [values[n] for n in names], node.get_clock().now().to_msg())

        deadline = time.monotonic() + 30  # warm-up: until the executor runs the tree and dispatches a goal
        while not goal_seen.is_set() and time.monotonic() < deadline:
            features.publish(frame(False))
            time.sleep(0.05)
        if not goal_seen.is_set():
            raise SystemExit("executor never sent a goal; see /tmp/bench_latency_executor.log")
        for _ in range(args.rounds + 1):
            cancel_seen.clear()
            features.publish(frame(True))
            if not cancel_seen.wait(5):
                raise SystemExit("the executor did not cancel the skill when its goal held")
            time.sleep(random.uniform(0.02, 0.08))
            goal_seen.clear()
            n_before = len(goal_times)
            msg = frame(False)
            t0 = time.perf_counter_ns()
            features.publish(msg)
            if not goal_seen.wait(5):
                raise SystemExit("no goal after the goal stopped holding")
            name, t1 = goal_times[n_before]
            assert name == action, name
            latencies.append((t1 - t0) / 1e6)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=10)
        spinner.shutdown(timeout_sec=2)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    lat = np.asarray(latencies[1:])  # the first round may still meet cold caches
    mode = "timer + event ticks" if args.tick_on_events else "timer ticks only"
    print(f"feature frame -> ExecuteSkill goal over DDS, {args.nodes}-node tree, tick_rate_hz={args.tick_rate:g} "
          f"({mode}), {len(lat)} rounds:")
    print(f"  p50 {np.percentile(lat, 50):.2f} ms  p90 {np.percentile(lat, 90):.2f} ms  "
          f"p99 {np.percentile(lat, 99):.2f} ms  max {lat.max():.2f} ms  mean {lat.mean():.2f} ms")


if __name__ == "__main__":
    main()
