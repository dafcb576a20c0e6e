"""learner_node over real DDS: errors come back through the service, trees are latched, and a failed
build keeps the previous tree."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from bt_learner_msgs.msg import ConditionSet, LearnedTree, RecorderStatus
from bt_learner_msgs.srv import Learn
from bt_learner_ros.bt.tree import count_nodes, from_xml
from bt_learner_ros.data.dataset import write_demonstration
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.tasks import get_task
from ros_helpers import RosPeer, executable, spawn, wait_until, warm_up

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def call(peer: RosPeer, client, request, log: str):  # noqa: ANN001, ANN201
    assert client.wait_for_service(timeout_sec=30), log
    future = client.call_async(request)
    assert wait_until(future.done, 60), log
    return future.result()


def test_learn_service_errors_latched_tree_and_kept_tree(tmp_path: Path) -> None:
    demos, learned = tmp_path / "demos", tmp_path / "learned"
    learner = spawn([executable("learner_node"), "--ros-args", "-r", "__ns:=/lt", "-p", f"demonstrations_dir:={demos}",
                     "-p", f"output_dir:={learned}", "-p", "selector:=vad"], tmp_path, "learner")
    with learner, RosPeer("learner_test") as peer:
        client = peer.node.create_client(Learn, "/lt/learner/learn")

        # 1. nothing recorded yet (a harmless first call, resent until answered: see call_until_answered)
        response = warm_up(client, Learn.Request(), learner.output)
        assert not response.success and response.message.startswith("no demonstrations")

        # 2. three demonstrations of one participant: a tree, latched for late subscribers, on disk
        task = get_task("trash")
        for d in range(3):
            demo = simulate_demonstration(task, 0, d)
            write_demonstration(demo, demos / demo.participant / f"{demo.name}.csv")
        response = call(peer, client, Learn.Request(demonstrations=["p01"]), learner.output())
        assert response.success, response.message
        assert response.tree.built and response.tree.actions == ["Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan",
                                                                  "Drop-Trash"]
        assert list(response.tree.demonstrations) == ["p01/demo1", "p01/demo2", "p01/demo3"]
        assert count_nodes(from_xml(response.tree.xml)) == response.tree.n_nodes > 0
        assert (learned / "tree.xml").read_text() == response.tree.xml
        # the tree replayed on its demonstrations, and leaving each out: in the answer and in report.json
        assert "; replay: agreement >= " in response.message and "; leave one out: " in response.message
        replayed = json.loads((learned / "report.json").read_text())["replay"]
        assert set(replayed["agreement"]) == set(response.tree.actions)
        assert replayed["leave_one_out"]["demonstrations"] == ["p01/demo1", "p01/demo2", "p01/demo3"]
        trees: list[LearnedTree] = []
        conditions: list[ConditionSet] = []
        peer.node.create_subscription(LearnedTree, "/lt/learner/tree", trees.append, LATCHED)
        peer.node.create_subscription(ConditionSet, "/lt/learner/conditions", conditions.append, LATCHED)
        assert peer.wait_for(lambda: bool(trees) and bool(conditions), 20), learner.output()
        assert trees[-1].xml == response.tree.xml
        assert [a.action for a in conditions[-1].actions] == list(response.tree.actions)
        good_xml = response.tree.xml

        # 3. a participant whose demonstrations do not agree: the reason says how; the old tree stays
        for d, rename in ((0, None), (1, ("Grasp-Trash", "Push-Trash"))):
            demo = simulate_demonstration(task, 1, d)
            if rename:
                demo.actions = np.where(demo.actions == rename[0], rename[1], demo.actions).astype(object)
            write_demonstration(demo, demos / demo.participant / f"{demo.name}.csv")
        response = call(peer, client, Learn.Request(demonstrations=["p02"]), learner.output())
        assert not response.success and not response.tree.built
        assert "Push-Trash" in response.message and "Grasp-Trash" in response.message, response.message
        assert "demo2" in response.message, response.message
        results: list[LearnedTree] = []
        peer.node.create_subscription(LearnedTree, "/lt/learner/result", results.append, LATCHED)
        assert peer.wait_for(lambda: bool(results), 20)
        assert not results[-1].built and results[-1].reason == response.message
        late: list[LearnedTree] = []
        peer.node.create_subscription(LearnedTree, "/lt/learner/tree", late.append, LATCHED)
        assert peer.wait_for(lambda: bool(late), 20)
        assert late[-1].built and late[-1].xml == good_xml

        # 4. an unknown demonstration is named as such
        response = call(peer, client, Learn.Request(demonstrations=["p09/demo1"]), learner.output())
        assert not response.success and "unknown demonstration 'p09/demo1'" in response.message
        assert learner.alive()


def test_learns_again_when_the_recorder_reports_a_new_demonstration(tmp_path: Path) -> None:
    demos = tmp_path / "demos"
    task = get_task("trash")
    written = []
    for d in range(3):
        demo = simulate_demonstration(task, 0, d)
        written.append((demo, demos / demo.participant / f"{demo.name}.csv"))
    write_demonstration(*written[0])
    learner = spawn([executable("learner_node"), "--ros-args", "-r", "__ns:=/lt2", "-p", f"demonstrations_dir:={demos}",
                     "-p", f"output_dir:={tmp_path / 'learned'}", "-p", "learn_on_new_demonstration:=true",
                     "-r", "recorder_status:=/lt2/recorder/status"], tmp_path, "learner")
    with learner, RosPeer("learner_test2") as peer:
        status_pub = peer.node.create_publisher(RecorderStatus, "/lt2/recorder/status", LATCHED)
        trees: list[LearnedTree] = []
        peer.node.create_subscription(LearnedTree, "/lt2/learner/result", trees.append, LATCHED)
        assert wait_until(lambda: status_pub.get_subscription_count() == 1, 20), learner.output()
        status_pub.publish(RecorderStatus(demonstrations=["p01/demo1"]))  # what the recorder holds at start
        # the learner took it as what was there before, decided not to learn, and said so
        assert wait_until(lambda: "recorder holds 1 finished demonstration(s): learning when a new one is "
                          "reported" in learner.output(), 30), learner.output()
        assert trees == [] and "learning again" not in learner.output()  # nothing new yet
        for demo, path in written[1:]:
            write_demonstration(demo, path)
        status_pub.publish(RecorderStatus(demonstrations=["p01/demo1", "p01/demo2", "p01/demo3"]))
        assert peer.wait_for(lambda: bool(trees), 30), learner.output()
    assert trees[-1].built and list(trees[-1].demonstrations) == ["p01/demo1", "p01/demo2", "p01/demo3"]
