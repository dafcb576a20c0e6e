"""executor_node over real DDS, against a real ExecuteSkill server process: reactivity, stale features,
invalid trees and tree swap."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from bt_learner_msgs.msg import (
    ActionConditions,
    Condition,
    ConditionSet,
    ExecutorStatus,
    FeatureFrame,
    LearnedTree,
    NodeStatus,
)
from bt_learner_ros.bt.tree import Action, Condition as TreeCondition, Control, to_xml
from bt_learner_ros.nodes.conversions import feature_frame
from ros_helpers import RosPeer, executable, spawn, wait_until

SKILL_PEER = str(Path(__file__).with_name("skill_server_peer.py"))
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENTS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def grasp_xml(action: str = "Grasp-Trash") -> str:
    return to_xml(Control("ReactiveFallback", [
        TreeCondition("d_hand_trash", 0.0, 0.05),
        Control("ReactiveSequence", [TreeCondition("d_trash_bin", 0.0, 2.0), Action(action)]),
    ]))


# The executor's feature time-out in the tests that are not about staleness: the features are published by
# a 20 ms timer of the test process, and a loaded machine may stall that process for a good part of a
# second; with this time-out only a test that stops publishing makes the features stale.
ROBUST_TIMEOUT_S = 5.0
# The staleness test's time-out: short, so the test is quick, and still several times a stall of the
# publisher seen under two extra CPU-bound processes; the test checks nothing went stale before it stops.
STALE_TIMEOUT_S = 1.0


class ExecutorRig:
    """Executor + skill server processes, and the test's publishers/subscribers in a RosPeer."""

    def __init__(self, tmp_path: Path, ns: str, feature_timeout_s: float = ROBUST_TIMEOUT_S,
                 extra: tuple[str, ...] = (), skill_args: tuple[str, ...] = ()) -> None:
        self.skills = spawn([sys.executable, SKILL_PEER, f"{ns}/execute_skill", f"{ns}/skill_events", *skill_args],
                            tmp_path, "skill_server")
        self.executor = spawn([executable("executor_node"), "--ros-args", "-r", f"__ns:={ns}",
                               "-p", "tick_rate_hz:=50.0", "-p", f"feature_timeout_s:={feature_timeout_s}",
                               "-p", "snapshot_period_s:=0.2", *extra], tmp_path, "executor")
        self.peer = RosPeer(f"test_{ns.strip('/')}")
        node = self.peer.node
        self.tree_pub = node.create_publisher(LearnedTree, f"{ns}/tree", LATCHED)
        self.conditions_pub = node.create_publisher(ConditionSet, f"{ns}/conditions", LATCHED)
        self.features_pub = node.create_publisher(FeatureFrame, f"{ns}/features", 10)
        self.events: list[str] = []
        self.status: ExecutorStatus | None = None
        self.snapshot: ExecutorStatus | None = None
        self.states: list[int] = []
        self.stamp: Time | None = None  # the stamp of every published frame (None: the time it is published)
        node.create_subscription(String, f"{ns}/skill_events", lambda m: self.events.append(m.data), EVENTS_QOS)
        node.create_subscription(ExecutorStatus, f"{ns}/executor/status", self._on_status, 10)
        self.values = {"d_hand_trash": 0.3, "d_trash_bin": 1.0}
        self.publishing = threading.Event()
        node.create_timer(0.02, self._publish_features)

    def _on_status(self, msg: ExecutorStatus) -> None:
        self.status = msg
        self.states.append(msg.state)
        if msg.has_snapshot:
            self.snapshot = msg

    def _publish_features(self) -> None:
        if self.publishing.is_set():
            names = list(self.values)
            stamp = self.stamp if self.stamp is not None else self.peer.node.get_clock().now().to_msg()
            self.features_pub.publish(feature_frame(names, [self.values[n] for n in names], stamp))

    def logs(self) -> str:
        return f"events={self.events}\nstatus={self.status}\n" + self.executor.output() + self.skills.output()

    def wait(self, predicate, timeout: float = 15.0) -> None:  # noqa: ANN001
        assert wait_until(predicate, timeout), self.logs()

    def wait_event(self, event: str, count: int = 1) -> None:
        self.wait(lambda: self.events.count(event) >= count)

    def publish_tree(self, xml: str, built: bool = True, reason: str = "") -> None:
        msg = LearnedTree(built=built, reason=reason, xml=xml, selector="vad")
        msg.header.stamp = self.peer.node.get_clock().now().to_msg()
        self.tree_pub.publish(msg)

    def ready(self) -> None:
        self.wait(lambda: self.status is not None, 30)
        self.wait(lambda: self.skills.alive() and self.peer.node.count_publishers(
            self.tree_pub.topic_name.replace("/tree", "/skill_events")) == 1, 30)

    def close(self) -> None:
        self.peer.close()
        self.executor.stop()
        self.skills.stop()

    def __enter__(self) -> "ExecutorRig":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def test_runs_skill_and_cancels_it_when_the_tree_halts_it(tmp_path: Path) -> None:
    with ExecutorRig(tmp_path, "/ex1") as rig:
        rig.ready()
        assert rig.status.state == ExecutorStatus.STATE_NO_TREE
        rig.conditions_pub.publish(ConditionSet(actions=[ActionConditions(
            action="Grasp-Trash", post=[Condition(feature="d_hand_trash", min=0.0, max=0.05)])]))
        rig.publish_tree(grasp_xml())
        rig.publishing.set()
        rig.wait(lambda: any(e.startswith("goal Grasp-Trash") for e in rig.events))
        assert rig.events[0] == "goal Grasp-Trash post=d_hand_trash:0:0.05"
        rig.wait(lambda: rig.status.current_action == "Grasp-Trash"
                 and rig.status.state == ExecutorStatus.STATE_RUNNING)
        rig.wait(lambda: rig.snapshot is not None and rig.snapshot.n_nodes == 5
                 and rig.snapshot.nodes[4].status == NodeStatus.STATUS_RUNNING)
        nodes = rig.snapshot.nodes
        assert [n.type for n in nodes] == ["ReactiveFallback", "FeatureInRange", "ReactiveSequence", "FeatureInRange",
                                           "RunAction"]
        assert [n.parent_id for n in nodes] == [0, 0, 0, 2, 2] and nodes[4].name == "Grasp-Trash"
        assert nodes[1].status == NodeStatus.STATUS_FAILURE and nodes[1].message == "d_hand_trash = 0.3"
        assert "RunAction Grasp-Trash [RUNNING" in rig.snapshot.snapshot
        assert not rig.status.features_stale and rig.status.tick_count > 0
        assert rig.events == ["goal Grasp-Trash post=d_hand_trash:0:0.05"], rig.logs()  # nothing stopped it yet

        rig.values["d_hand_trash"] = 0.01  # the goal holds: the reactive fallback halts the running skill
        rig.wait_event("cancel Grasp-Trash")
        rig.wait(lambda: rig.status.state == ExecutorStatus.STATE_SUCCESS and rig.status.current_action == "")
        # halted because the goal holds (on live features), not because the features went stale
        assert not rig.status.features_stale and rig.events[1:] == ["cancel Grasp-Trash"], rig.logs()
        rig.wait(lambda: rig.snapshot.state == ExecutorStatus.STATE_SUCCESS
                 and rig.snapshot.nodes[1].status == NodeStatus.STATUS_SUCCESS)
        assert rig.snapshot.nodes[1].message == "d_hand_trash = 0.01", rig.logs()
        rig.values["d_hand_trash"] = 0.3  # a perturbation after SUCCESS: the tree keeps ticking, recovers
        rig.wait(lambda: sum(e.startswith("goal Grasp-Trash") for e in rig.events) == 2)


def test_stale_features_fail_conditions_and_cancel_the_skill(tmp_path: Path) -> None:
    with ExecutorRig(tmp_path, "/ex2", feature_timeout_s=STALE_TIMEOUT_S) as rig:
        rig.ready()
        rig.publish_tree(grasp_xml())
        rig.publishing.set()
        rig.wait_event("goal Grasp-Trash")
        rig.wait(lambda: rig.status.current_action == "Grasp-Trash" and not rig.status.features_stale)
        assert rig.events == ["goal Grasp-Trash"], rig.logs()  # running on live features
        rig.publishing.clear()  # perception stops: after the time-out the features are unknown
        rig.wait_event("cancel Grasp-Trash")
        rig.wait(lambda: rig.status.features_stale and rig.status.state == ExecutorStatus.STATE_FAILURE
                 and rig.status.current_action == "")
        rig.wait(lambda: rig.snapshot.features_stale and rig.snapshot.nodes[1].message == "d_hand_trash unknown")
        assert rig.snapshot.nodes[1].status == NodeStatus.STATUS_FAILURE
        assert not wait_until(lambda: rig.events.count("goal Grasp-Trash") > 1, 1.0), rig.logs()  # nothing blind
        rig.publishing.set()
        rig.wait_event("goal Grasp-Trash", 2)
        rig.wait(lambda: not rig.status.features_stale)


def test_invalid_tree_is_rejected_and_a_valid_one_swapped_in(tmp_path: Path) -> None:
    # Not a staleness test: the generous feature timeout, so that a loaded machine's stall of the test's
    # publisher does not cancel the skill (and change the status) between two rejections.
    with ExecutorRig(tmp_path, "/ex3") as rig:
        rig.ready()
        rig.publish_tree(grasp_xml())
        rig.publishing.set()
        rig.wait_event("goal Grasp-Trash")
        for xml, built, reason, expected in (
            ("<root BTCPP_format='4'><BehaviorTree", True, "", "does not parse"),
            ("", False, "goal condition unreachable", "did not build a tree: goal condition unreachable"),
            (grasp_xml().replace("RunAction", "Teleport"), True, "", "unknown node <Teleport>"),
        ):
            rig.publish_tree(xml, built, reason)
            rig.wait(lambda expected=expected: expected in rig.status.tree_rejected)
            status = rig.status
            assert status.n_nodes == 5 and status.current_action == "Grasp-Trash", rig.logs()
        assert "tree rejected" in rig.executor.output()
        assert rig.events == ["goal Grasp-Trash"]  # the old tree kept running its skill

        rig.publish_tree(grasp_xml("Push-Trash"))
        rig.wait_event("goal Push-Trash")
        rig.wait_event("cancel Grasp-Trash")
        # the cancel and the new goal travel on different services: the server may see either first
        assert sorted(rig.events) == sorted(["goal Grasp-Trash", "cancel Grasp-Trash", "goal Push-Trash"])
        rig.wait(lambda: rig.status.tree_rejected == "" and rig.status.current_action == "Push-Trash")
        # Ctrl-C: a clean exit (the bound only catches a hang: a loaded machine took over 10 s to shut down)
        assert rig.executor.stop(timeout=60.0) == 0
        rig.wait_event("cancel Push-Trash")  # stopping the executor (Ctrl-C) cancels the running skill


# The stamp rule's test: the executor lets a result count without a frame stamped after it only this long
# after it (its feature_timeout_s, for frames on another clock) -- far beyond the second the test keeps the
# result waiting, so that what holds the result back there is the stamps and nothing else.
SETTLE_TIMEOUT_S = 60.0


def test_a_result_counts_on_a_frame_stamped_after_it_not_on_an_older_frame_that_arrives_after_it(
        tmp_path: Path) -> None:
    with ExecutorRig(tmp_path, "/ex5", feature_timeout_s=SETTLE_TIMEOUT_S, skill_args=("--duration", "3.0")) as rig:
        rig.ready()
        rig.publish_tree(grasp_xml())  # the goal d_hand_trash <= 0.05, else Grasp-Trash; the trash 0.3 m away
        rig.publishing.set()
        rig.wait_event("goal Grasp-Trash")
        # from now on every frame is stamped at this instant, as the features of an image taken before the
        # skill ended that arrive after its result (a slow perception)
        rig.stamp = rig.peer.node.get_clock().now().to_msg()
        rig.wait_event("done Grasp-Trash")  # the skill server has finished: its result is on its way
        ticks = rig.status.tick_count
        rig.wait(lambda: rig.status.tick_count >= ticks + 50)  # a second of ticks on these frames (50 Hz)
        status = rig.status
        # the result has come, but no frame stamped after it: the skill still counts as running, the tree did
        # not judge the grasp on the old frame (which shows the trash 0.3 m away: a second Grasp-Trash)
        assert (status.state, status.current_action, status.features_stale) == (
            ExecutorStatus.STATE_RUNNING, "Grasp-Trash", False), rig.logs()
        assert rig.events == ["goal Grasp-Trash", "done Grasp-Trash"], rig.logs()
        assert ExecutorStatus.STATE_SUCCESS not in rig.states, rig.logs()
        # frames stamped now, after the result: the grasp counts as done, the tree succeeds -- and, as the
        # frame shows the trash still 0.3 m from the hand, it grasps again. The second goal is the proof: the
        # root's SUCCESS lasts one tick, and its status message may be overwritten in the keep-last queue of a
        # loaded test process before it is read (CI waited 15 s for one while the grasp ran six more times)
        rig.stamp = None
        rig.wait_event("goal Grasp-Trash", 2)
        assert rig.events[:3] == ["goal Grasp-Trash", "done Grasp-Trash", "goal Grasp-Trash"], rig.logs()
