"""executor_node: ticks the learned Behavior Tree reactively and dispatches skills as ExecuteSkill goals."""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass
from typing import Callable

import rclpy
from action_msgs.msg import GoalStatus
from bt_learner_msgs.action import ExecuteSkill
from bt_learner_msgs.msg import ConditionSet, ExecutorStatus, FeatureFrame, LearnedTree
from rclpy.action import ActionClient
from rclpy.action.client import ClientGoalHandle
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.executor import TreeExecutor, parse_tree
from bt_learner_ros.bt.restarts import MAX_STARTS
from bt_learner_ros.errors import InvalidTreeError, MessageError
from bt_learner_ros.nodes.conversions import (
    frame_values,
    node_status_msgs,
    post_conditions_by_action,
    stamp_to_seconds,
    update_node_status_msgs,
)
from bt_learner_ros.nodes.params import declare, parameter
from bt_learner_ros.nodes.spinning import spin_until_shutdown

_FINAL = (GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_CANCELED, GoalStatus.STATUS_ABORTED)


@dataclass(frozen=True)
class ExecutorConfig:
    """The executor's parameters (see :class:`ExecutorNode`)."""

    tick_rate_hz: float = parameter(20.0, "Timer tick rate, Hz", low=0.1, high=10000.0)
    feature_timeout_s: float = parameter(0.5, "Features older than this are unknown, s", low=0.001, high=3600.0)
    stop_on_success: bool = parameter(False, "Stop ticking at the first root SUCCESS")
    tick_on_events: bool = parameter(True, "Also tick on a new feature frame, tree or skill result")
    snapshot_period_s: float = parameter(1.0, "Per-node snapshot at least this often, s; 0 = every tick", low=0.0,
                                         high=3600.0)
    stuck_timeout_s: float = parameter(5.0, "No action running and no SUCCESS for this long = stuck: the status "
                                       "names the blocking condition, s", low=0.01, high=86400.0)
    stuck_restarts: int = parameter(MAX_STARTS, "One action started this many times without SUCCESS = stuck; 0 = off",
                                    low=0, high=1_000_000)


@dataclass
class _Goal:
    """One ExecuteSkill goal sent for an action (its latest)."""

    action: str
    state: SkillState = SkillState.RUNNING
    handle: ClientGoalHandle | None = None
    cancelled: bool = False
    message: str = ""
    result_stamp: float = float("nan")  # ROS clock seconds when the result arrived
    answered: bool = False  # the server's accept/reject has arrived


class ActionSkillRunner:
    """The :class:`~bt_learner_ros.bt.behaviours.SkillRunner` of the node: skills are ExecuteSkill goals.

    ``start`` sends a goal (asynchronously), ``poll`` answers RUNNING until its result arrives, ``cancel``
    cancels the goal -- also a goal the server accepts only after the tree halted it. Never blocks.
    Each result is stamped with ``now`` (ROS clock seconds) as it arrives
    (:class:`~bt_learner_ros.bt.executor.StampedResults`): the tree counts the skill done once a feature frame
    stamped after that has come.
    """

    def __init__(self, client: ActionClient, post_conditions: Callable[[str], list], on_change: Callable[[], None],
                 log: Callable[[str], None], now: Callable[[], float]) -> None:
        self.client = client
        self.post_conditions = post_conditions
        self.on_change = on_change
        self.log = log
        self.now = now
        self._goals: dict[str, _Goal] = {}
        self._lock = threading.Lock()

    def start(self, action: str) -> None:
        with self._lock:
            old = self._goals.get(action)
            goal = self._goals[action] = _Goal(action)
        if old is not None and old.state is SkillState.RUNNING:
            self._cancel(old)
        if not self.client.server_is_ready():
            goal.state, goal.message = SkillState.FAILED, "skill server not available"
            self.log(f"cannot start {action}: no ExecuteSkill server on {self.client._action_name}")  # noqa: SLF001
            return
        request = ExecuteSkill.Goal(action=action, post_conditions=self.post_conditions(action))
        future = self.client.send_goal_async(request)
        future.add_done_callback(lambda f, g=goal: self._on_response(g, f))

    def _on_response(self, goal: _Goal, future: rclpy.task.Future) -> None:
        handle = future.result()
        goal.answered = True
        if handle is None or not handle.accepted:
            goal.state, goal.message = SkillState.FAILED, "goal rejected by the skill server"
            self.on_change()
            return
        goal.handle = handle
        if goal.cancelled:  # halted before the server accepted it
            handle.cancel_goal_async()
            return
        handle.get_result_async().add_done_callback(lambda f, g=goal: self._on_result(g, f))

    def _on_result(self, goal: _Goal, future: rclpy.task.Future) -> None:
        if goal.cancelled:
            return
        response = future.result()
        if response is not None and response.status == GoalStatus.STATUS_SUCCEEDED and response.result.success:
            goal.state = SkillState.SUCCEEDED
        else:
            goal.state = SkillState.FAILED
            goal.message = response.result.message if response is not None else "no result"
        goal.result_stamp = self.now()
        self.on_change()

    def result_stamp(self, action: str) -> float:
        """When the latest result of ``action``'s goal arrived, ROS clock seconds (NaN: none yet)."""
        goal = self._goals.get(action)
        return goal.result_stamp if goal is not None else float("nan")

    def poll(self, action: str) -> SkillState:
        goal = self._goals.get(action)
        return goal.state if goal is not None else SkillState.FAILED

    def cancel(self, action: str) -> None:
        goal = self._goals.get(action)
        if goal is not None and goal.state is SkillState.RUNNING:
            self._cancel(goal)

    @staticmethod
    def _cancel(goal: _Goal) -> None:
        goal.cancelled, goal.state, goal.message = True, SkillState.FAILED, "cancelled"
        if goal.handle is not None:
            goal.handle.cancel_goal_async()

    def cancel_all(self) -> None:
        for goal in list(self._goals.values()):
            if goal.state is SkillState.RUNNING:
                self._cancel(goal)

    def cancelling(self) -> bool:
        """True while a cancelled goal has not been answered by the server yet: its cancel, or (cancelled
        before the server accepted it) its acceptance, which the cancel then follows."""
        return any(g.cancelled and (not g.answered or (g.handle is not None and g.handle.status not in _FINAL))
                   for g in self._goals.values())


STOP_TIMEOUT_S = 10.0
"""Seconds the executor waits at exit for the skill server to answer its cancels. An answer comes in
milliseconds on an idle machine; 1 s was too short on a loaded one (test/nodes: the cancel of the running
skill never reached the server, which went on running it). Waiting longer costs nothing when the answer
comes; the bound only keeps a dead server from holding the exit."""


class ExecutorNode(Node):
    """Executes the learned Behavior Tree reactively: ticks it with py_trees against the live features.

    Callbacks only cache the latest message under a lock; the tick (timer, and -- with ``tick_on_events``
    -- a guard condition triggered by a new feature frame, tree or skill result) does the work. Each
    ``RunAction`` leaf sends an ExecuteSkill goal and cancels it when the tree halts the leaf.

    Parameters:
        tick_rate_hz (double, 20.0): timer tick rate.
        feature_timeout_s (double, 0.5): features older than this (since arrival) are unknown: conditions
            fail, running skills are cancelled and no skill starts until fresh features arrive. A skill whose
            result came counts as done once a feature frame stamped after the result has arrived (at most
            this long after it).
        stop_on_success (bool, false): stop ticking at the first root SUCCESS; by default the tree keeps
            being ticked so that a later perturbation is recovered (the tree is reactive).
        tick_on_events (bool, true): also tick right after a new feature frame, tree or skill result (the
            reaction latency is then DDS + one tick instead of up to one timer period).
        snapshot_period_s (double, 1.0): ``nodes``/``snapshot`` are filled on a status change and at least
            this often (0 = on every tick).
        stuck_timeout_s (double, 5.0): no action running and the root not succeeding for this long means
            stuck: ``blocked`` in the status names the condition that blocks (logged once).
        stuck_restarts (int, 32): one action started this many times without root SUCCESS also means
            stuck (0 = off); the evaluation's livelock bound (:data:`~bt_learner_ros.bt.restarts.MAX_STARTS`).

    Subscriptions:
        tree (bt_learner_msgs/LearnedTree, transient-local): remap to /learner/tree.
        conditions (bt_learner_msgs/ConditionSet, transient-local): optional; gives each goal its
            action's post-conditions. Remap to /learner/conditions.
        features (bt_learner_msgs/FeatureFrame, best effort: matches reliable and best-effort publishers).

    Action clients:
        execute_skill (bt_learner_msgs/ExecuteSkill).

    Publishers:
        ~/status (bt_learner_msgs/ExecutorStatus): after every tick.
    """

    def __init__(self) -> None:
        super().__init__("executor")
        self.config = declare(self, ExecutorConfig)
        self._lock = threading.Lock()
        self._pending_tree: LearnedTree | None = None
        self._post_conditions: dict[str, list] = {}
        self._client = ActionClient(self, ExecuteSkill, "execute_skill")
        self._event = self.create_guard_condition(self._tick) if self.config.tick_on_events else None
        self.skills = ActionSkillRunner(self._client, self._post_conditions_of, self._trigger,
                                        lambda text: self.get_logger().warning(text, throttle_duration_sec=5.0),
                                        lambda: self.get_clock().now().nanoseconds * 1e-9)
        self.tree_executor = TreeExecutor(self.skills, self.config.feature_timeout_s, self.config.stop_on_success,
                                          stuck_timeout_s=self.config.stuck_timeout_s,
                                          stuck_restarts=self.config.stuck_restarts)
        self._blocked_logged = ""
        self._tree_stamp = ExecutorStatus().tree_stamp
        self._rejected = ""
        self._xml = ""
        self._node_msgs: list = []
        self._last_snapshot = -float("inf")
        self._status = ExecutorStatus()

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        latest = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.status_pub = self.create_publisher(ExecutorStatus, "~/status", 10)
        self.create_subscription(LearnedTree, "tree", self._on_tree, latched)
        self.create_subscription(ConditionSet, "conditions", self._on_conditions, latched)
        self.create_subscription(FeatureFrame, "features", self._on_features, latest)
        self.create_timer(1.0 / self.config.tick_rate_hz, self._tick)
        self.get_logger().info(f"ticking at {self.config.tick_rate_hz:g} Hz (feature timeout "
                               f"{self.config.feature_timeout_s:g} s); waiting for a tree on "
                               f"{self.resolve_topic_name('tree')}")

    # -- callbacks: cache only ----------------------------------------------------------------------------
    def _on_features(self, msg: FeatureFrame) -> None:
        try:
            values = frame_values(msg)
        except MessageError as err:
            self.get_logger().warning(f"feature frame ignored: {err}", throttle_duration_sec=5.0)
            return
        self.tree_executor.features.update(values, time.monotonic(), stamp_to_seconds(msg.header.stamp))
        self._trigger()

    def _on_tree(self, msg: LearnedTree) -> None:
        with self._lock:
            self._pending_tree = msg
        self._trigger()

    def _on_conditions(self, msg: ConditionSet) -> None:
        with self._lock:
            self._post_conditions = post_conditions_by_action(msg)

    def _post_conditions_of(self, action: str) -> list:
        with self._lock:
            return list(self._post_conditions.get(action, []))

    def _trigger(self) -> None:
        if self._event is not None:
            self._event.trigger()

    # -- the tick --------------------------------------------------------------------------------------
    def _take_pending_tree(self) -> None:
        with self._lock:
            msg, self._pending_tree = self._pending_tree, None
        if msg is None:
            return
        if msg.built and msg.xml == self._xml and self.tree_executor.tree is not None:
            return  # the same tree again (e.g. re-latched): keep it running
        try:
            tree = parse_tree(msg.xml, msg.built, msg.reason)
            self.tree_executor.set_tree(tree)  # halts the old tree (cancels its skill), then swaps
        except InvalidTreeError as err:
            self._rejected = str(err)
            keep = "the previous tree keeps running" if self.tree_executor.tree is not None else "no tree to run"
            self.get_logger().error(f"tree rejected: {err}; {keep}")
            return
        self._xml, self._rejected, self._tree_stamp = msg.xml, "", msg.header.stamp
        self._node_msgs = node_status_msgs(self.tree_executor.nodes)
        self._last_snapshot = -float("inf")
        self.get_logger().info(f"running a new tree of {self.tree_executor.n_nodes} nodes "
                               f"({msg.selector or 'unknown selector'}, from {len(msg.demonstrations)} demonstrations)")

    def _tick(self) -> None:
        self._take_pending_tree()
        report = self.tree_executor.tick()
        status = self._status
        status.header.stamp = self.get_clock().now().to_msg()
        status.state = report.state
        status.current_action = report.current_action
        status.tick_count = report.tick_count
        status.features_stale = report.stale
        status.n_nodes = self.tree_executor.n_nodes
        status.tree_rejected = self._rejected
        status.tree_stamp = self._tree_stamp
        status.blocked = report.blocked
        self._log_blocked(report.blocked, report.stuck_reason)
        now = time.monotonic()
        snapshot = report.changed or now - self._last_snapshot >= self.config.snapshot_period_s
        status.has_snapshot = snapshot
        if snapshot:
            self._last_snapshot = now
            statuses = self.tree_executor.statuses()
            update_node_status_msgs(self._node_msgs, statuses, self.tree_executor.messages())
            status.nodes = self._node_msgs
            status.snapshot = self.tree_executor.snapshot_text(statuses)
        else:
            status.nodes = []
            status.snapshot = ""
        self.status_pub.publish(status)

    def _log_blocked(self, blocked: str, reason: str) -> None:
        """Log a blocking condition once (again only after it changed or the tree got going)."""
        key = blocked.rsplit(", is ", 1)[0]  # the condition, not its live value
        if key and key != self._blocked_logged:
            self.get_logger().warning(f"{blocked} ({reason})")
        self._blocked_logged = key

    def stop_skills(self, timeout_s: float = STOP_TIMEOUT_S) -> None:
        """Halt the tree and cancel every running skill; wait (at most ``timeout_s``) until the skill server
        has answered every cancel, so that the robot is not left moving when the executor exits."""
        self.tree_executor.halt()
        self.skills.cancel_all()
        if self.context.ok():
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline and self.skills.cancelling():
                rclpy.spin_once(self, timeout_sec=0.05)
            if self.skills.cancelling():
                self.get_logger().warning(f"exiting with a skill's cancel unanswered after {timeout_s:g} s: "
                                          "the skill server may still be running it")


def main(args: list[str] | None = None) -> None:
    # Ctrl-C (or SIGTERM) only sets a flag that the spin loop checks: the context stays up, so the running
    # skill can be cancelled. (A KeyboardInterrupt raised wherever the main thread was -- rclpy's default
    # without its handler -- could land inside rclpy's executor, and the process then hung in its exit:
    # seen in test/nodes under load, SIGINT unanswered after 60 s.)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = ExecutorNode()
    stop = threading.Event()
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, lambda *_: stop.set())

    def spin() -> None:
        while not stop.is_set() and node.context.ok():
            rclpy.spin_once(node, timeout_sec=0.1)

    spin_until_shutdown(node, spin, on_exit=node.stop_skills)


if __name__ == "__main__":
    main()
