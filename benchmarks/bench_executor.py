"""Executor tick rate for 300- and 1000-node trees (target: at least 200 Hz at 1000 nodes).

Two figures per tree size:

- *core*: :class:`bt_learner_ros.bt.executor.TreeExecutor.tick` alone (py_trees tick + status vector),
  in three world states: every goal holds (root SUCCESS), the last action running (all other goals
  hold), and a full traversal (every condition evaluated, all fail);
- *node* (``--node``, default on): the real executor_node process, timer at ``--node-rate`` Hz,
  ticking the tree against fresh features over DDS and publishing ``~/status`` every tick; the rate is
  counted from the status messages received.

    scripts/with_env.sh python benchmarks/bench_executor.py [--sizes 300 1000] [--seconds 5] [--no-node]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.executor import TreeExecutor
from bt_learner_ros.bt.tree import Action, Condition, Control, Node, count_nodes

REPO = Path(__file__).resolve().parents[1]
PRE_PER_ACTION = 5


def subgoal(i: int, n_pre: int = PRE_PER_ACTION, kind: str = "ReactiveFallback") -> Control:
    """``Fallback(post_i, Sequence(pre_i_1..pre_i_k, RunAction A_i))``: one backchained action (k + 4 nodes)."""
    pre: list[Node] = [Condition(f"pre_{i}_{j}", 0.0, 1.0) for j in range(n_pre)]
    return Control(kind, [Condition(f"post_{i}", 0.0, 1.0),  # type: ignore[arg-type]
                          Control("ReactiveSequence", [*pre, Action(f"A{i}")])])


def backchained_tree(n_nodes: int, root_kind: str = "ReactiveSequence") -> Control:
    """A backchaining-shaped tree of exactly ``n_nodes`` nodes: a sequence of subgoals over features."""
    per = PRE_PER_ACTION + 4
    n_sub = max(1, (n_nodes - 1) // per)
    subgoals = [subgoal(i) for i in range(n_sub)]
    extra = n_nodes - 1 - n_sub * per  # pad the last action's pre-conditions to hit n_nodes exactly
    sequence = subgoals[-1].children[1]
    assert isinstance(sequence, Control)
    sequence.children[-1:-1] = [Condition(f"pre_{n_sub - 1}_x{j}", 0.0, 1.0) for j in range(extra)]
    tree = Control(root_kind, subgoals)  # type: ignore[arg-type]
    assert count_nodes(tree) == n_nodes, count_nodes(tree)
    return tree


def world(tree: Control, scenario: str) -> dict[str, float]:
    """Feature values (0.5 = in range, 2.0 = out) for a scenario of :func:`bench_core`."""
    values: dict[str, float] = {}
    last = len(tree.children) - 1
    for i, sub in enumerate(tree.children):
        assert isinstance(sub, Control)
        post, sequence = sub.children
        assert isinstance(post, Condition) and isinstance(sequence, Control)
        if scenario == "all-goals-hold":
            values[post.feature] = 0.5
        elif scenario == "last-action-running":
            values[post.feature] = 2.0 if i == last else 0.5
        else:  # full traversal: every post fails, the last pre fails
            values[post.feature] = 2.0
        for j, pre in enumerate(sequence.children[:-1]):
            assert isinstance(pre, Condition)
            values[pre.feature] = 2.0 if scenario == "full-traversal" and j == len(sequence.children) - 2 else 0.5
    return values


class RunningSkills:
    """Skills that run forever (the benchmark measures ticking, not skills)."""

    def start(self, action: str) -> None:
        pass

    def poll(self, action: str) -> SkillState:
        return SkillState.RUNNING

    def cancel(self, action: str) -> None:
        pass


def bench_core(n_nodes: int, seconds: float) -> None:
    for scenario in ("all-goals-hold", "last-action-running", "full-traversal"):
        root_kind = "ReactiveFallback" if scenario == "full-traversal" else "ReactiveSequence"
        tree = backchained_tree(n_nodes, root_kind)
        executor = TreeExecutor(RunningSkills(), feature_timeout_s=3600.0)
        executor.set_tree(tree)
        executor.features.update(world(tree, scenario), time.monotonic())
        executor.tick()
        ticks, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            report = executor.tick()
            ticks += 1
        elapsed = time.perf_counter() - start
        ticked = sum(1 for s in executor.statuses() if s != 0)
        print(f"core  {n_nodes:5d} nodes  {scenario:20s} {ticks / elapsed:9.0f} ticks/s  "
              f"({elapsed / ticks * 1e3:.3f} ms/tick, {ticked} nodes ticked, root state {report.state}, "
              f"action {report.current_action or '-'})", flush=True)


def bench_node(n_nodes: int, seconds: float, rate: float) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from bt_learner_msgs.msg import ExecutorStatus, FeatureFrame, LearnedTree
    from bt_learner_ros.bt.tree import to_xml
    from bt_learner_ros.nodes.conversions import feature_frame

    tree = backchained_tree(n_nodes)
    values = world(tree, "last-action-running")
    ns = f"/bench_exec_{os.getpid()}_{n_nodes}"
    exe = REPO / "install" / "bt_learner_ros" / "lib" / "bt_learner_ros" / "executor_node"
    log = open(f"/tmp/bench_executor_{n_nodes}.log", "wb")
    proc = subprocess.Popen([str(exe), "--ros-args", "-r", f"__ns:={ns}", "-p", f"tick_rate_hz:={rate}",
                             "-p", "tick_on_events:=false", "-p", "feature_timeout_s:=1.0"], stdout=log, stderr=log)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bench_executor", context=context)
    spinner = SingleThreadedExecutor(context=context)
    spinner.add_node(node)
    try:
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        tree_pub = node.create_publisher(LearnedTree, f"{ns}/tree", latched)
        features_pub = node.create_publisher(FeatureFrame, f"{ns}/features", 10)
        stamps: list[tuple[float, int, int, bool]] = []
        node.create_subscription(ExecutorStatus, f"{ns}/executor/status",
                                 lambda m: stamps.append((time.monotonic(), m.tick_count, m.n_nodes, m.has_snapshot)),
                                 100)
        tree_pub.publish(LearnedTree(built=True, xml=to_xml(tree)))
        names = list(values)
        frame = feature_frame(names, [values[n] for n in names], node.get_clock().now().to_msg())
        next_frame = 0.0
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (stamps and stamps[-1][2] == n_nodes):
            spinner.spin_once(timeout_sec=0.01)
            if time.monotonic() > next_frame:
                features_pub.publish(frame)
                next_frame = time.monotonic() + 0.02
        stamps.clear()
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            spinner.spin_once(timeout_sec=0.005)
            if time.monotonic() > next_frame:
                features_pub.publish(frame)  # 50 Hz perception
                next_frame = time.monotonic() + 0.02
        if len(stamps) < 2:
            print(f"node  {n_nodes:5d} nodes  no status received (see /tmp/bench_executor_{n_nodes}.log)")
            return
        received = (stamps[-1][1] - stamps[0][1]) / (stamps[-1][0] - stamps[0][0])
        snapshots = sum(1 for s in stamps if s[3])
        print(f"node  {n_nodes:5d} nodes  timer {rate:g} Hz: {received:7.0f} ticks/s over DDS "
              f"({len(stamps)} status messages in {seconds:g} s, {snapshots} with a full snapshot)", flush=True)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=10)
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[300, 1000])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--node", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument("--node-rate", type=float, default=1000.0, help="executor_node timer rate to ask for, Hz")
    args = parser.parse_args()
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs")
    for n in args.sizes:
        bench_core(n, args.seconds)
    if args.node:
        for n in args.sizes:
            bench_node(n, args.seconds * 2, args.node_rate)


if __name__ == "__main__":
    main()
