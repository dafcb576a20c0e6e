"""learner_node's ~/correct over real DDS: a correction rebuilds and republishes the tree, is recorded in
report.json and draws the pictures; a bad one changes nothing and says why."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from bt_learner_msgs.msg import ConditionSet, LearnedTree
from bt_learner_msgs.srv import Correct, Learn
from bt_learner_ros.bt.tree import Condition, from_xml, iter_nodes
from bt_learner_ros.data.dataset import write_demonstration
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.tasks import get_task
from ros_helpers import RosPeer, executable, spawn, wait_until, warm_up

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


# A learn or a correction answers after the learner drew its pictures (write_plots): about 10 s of CPU
# for the twelve pictures of this task; under two busy processes on two cores, several times that in
# wall-clock time. The bound only catches a hang.
ANSWER_TIMEOUT_S = 300.0


def call(client, request, log: str):  # noqa: ANN001, ANN201
    assert client.wait_for_service(timeout_sec=30), log
    future = client.call_async(request)
    assert wait_until(future.done, ANSWER_TIMEOUT_S), log
    return future.result()


def features(xml: str) -> set[str]:
    return {n.feature for n in iter_nodes(from_xml(xml)) if isinstance(n, Condition)}


@pytest.mark.timeout(3 * ANSWER_TIMEOUT_S)
def test_correct_rebuilds_publishes_and_records_the_edit(tmp_path: Path) -> None:
    demos, learned = tmp_path / "demos", tmp_path / "learned"
    task = get_task("trash")
    for d in range(3):
        demo = simulate_demonstration(task, 6, d)
        write_demonstration(demo, demos / demo.participant / f"{demo.name}.csv")
    learner = spawn([executable("learner_node"), "--ros-args", "-r", "__ns:=/lc", "-p", f"demonstrations_dir:={demos}",
                     "-p", f"output_dir:={learned}", "-p", "write_plots:=true",
                     # without the task pre-selection the learner takes the lamp for a condition: a wrong one to drop.
                     # M = 5e-6 m^2 (VAD, a spread of ~2 mm over the three demonstrations) keeps it in the tree
                     # (dy_hand_lamp; at 2e-6 no lamp condition is left) with 56 conditions to draw; at 1e-3
                     # there were 373, and drawing them was most of this test's two minutes
                     "-p", "preselect:=none", "-p", "threshold:=0.000005"], tmp_path, "learner")
    with learner, RosPeer("learner_correct_test") as peer:
        learn = peer.node.create_client(Learn, "/lc/learner/learn")
        correct = peer.node.create_client(Correct, "/lc/learner/correct")
        trees: list[LearnedTree] = []
        conditions: list[ConditionSet] = []
        peer.node.create_subscription(LearnedTree, "/lc/learner/tree", trees.append, LATCHED)
        peer.node.create_subscription(ConditionSet, "/lc/learner/conditions", conditions.append, LATCHED)

        # nothing learned yet: the correction is refused with the reason (a harmless first call of each
        # service, resent until answered: see ros_helpers.call_until_answered)
        response = warm_up(correct, Correct.Request(edits=["drop Move-to-Trashcan:pre:d_hand_lamp"]), learner.output)
        assert not response.ok and "report.json: no such file" in response.message
        refused = warm_up(learn, Learn.Request(demonstrations=["p99/none"]), learner.output)
        assert not refused.success and "unknown demonstration 'p99/none'" in refused.message

        response = call(learn, Learn.Request(), learner.output())
        assert response.success, response.message
        learned_xml = response.tree.xml
        assert peer.wait_for(lambda: bool(trees) and trees[-1].xml == learned_xml, 20), learner.output()
        assert "dy_hand_lamp" in features(learned_xml)
        assert (learned / "tree.png").is_file() and (learned / "conditions_Drop-Trash.png").is_file()

        # the lamp is a distractor: forbid it; the new tree is published, latched, and on disk
        (learned / "tree.png").unlink()
        response = call(correct, Correct.Request(edits=["forbid-object lamp"]), learner.output())
        assert response.ok, response.message
        assert response.message.startswith("rebuilt a tree of ") and "_lamp [" in response.message
        assert response.tree.built and not any("lamp" in f for f in features(response.tree.xml))
        assert peer.wait_for(lambda: trees[-1].xml == response.tree.xml, 20), learner.output()
        assert peer.wait_for(lambda: bool(conditions) and not any(
            "lamp" in c.feature for a in conditions[-1].actions for c in (*a.pre, *a.post)), 20)
        assert (learned / "tree.xml").read_text() == response.tree.xml
        assert (learned / "tree.png").is_file()  # pictures drawn again
        report = json.loads((learned / "report.json").read_text())
        assert [e["edit"] for e in report["edits"]] == ["forbid-object lamp"]
        assert list(response.tree.demonstrations) == ["p07/demo1", "p07/demo2", "p07/demo3"]

        # a bad edit: refused, named, nothing changes
        good = response.tree.xml
        response = call(correct, Correct.Request(edits=["drop Drop-Trash:pre:d_hand_unicorn"]), learner.output())
        assert not response.ok and "d_hand_unicorn" in response.message and "Drop-Trash" in response.message
        assert (learned / "tree.xml").read_text() == good
        assert [e["edit"] for e in json.loads((learned / "report.json").read_text())["edits"]] == ["forbid-object lamp"]
        late: list[LearnedTree] = []
        peer.node.create_subscription(LearnedTree, "/lc/learner/tree", late.append, LATCHED)
        assert peer.wait_for(lambda: bool(late), 20) and late[-1].xml == good
        assert learner.alive()
        assert peer.wait_for(lambda: "correction refused, nothing changed" in learner.output(), 10)
