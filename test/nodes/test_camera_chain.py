"""The camera in the loop over real DDS between real processes: sim_world_node's webcam -> perception_node
-> executor_node. The camera unplugged mid-task stops the skill as stale features do; plugged in again,
the tree resumes. And the demo through the camera (five processes) reaches the goal."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from demo_run import PROCESS_TIMEOUT_S, actions_run, check_recovered_run, demonstrated_actions, run_demo
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import SetBool

from bt_learner_msgs.msg import ExecutorStatus, FeatureFrame, LearnedTree
from bt_learner_ros.bt.tree import Action, Control, to_xml
from bt_learner_ros.bt.tree import Condition as TreeCondition
from bt_learner_ros.data.dataset import read_dataset
from ros_helpers import REPO, RosPeer, executable, spawn, wait_until, warm_up

SKILL_PEER = str(Path(__file__).with_name("skill_server_peer.py"))
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENTS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
MARKERS = str(REPO / "config" / "sim_markers_trash.yaml")
FEATURE_TIMEOUT_S = 2.0


@pytest.mark.timeout(120)
def test_unplugged_camera_stops_the_skill_and_the_tree_resumes_when_frames_come_back(tmp_path: Path) -> None:
    ns = "/cam1"
    # the world in a namespace of its own (its skill server is not the one the executor talks to),
    # its webcam remapped into the test's
    world = spawn([executable("sim_world_node"), "--ros-args", "-r", "__ns:=/cam1world", "-p", "camera:=true",
                   "-p", f"markers_file:={MARKERS}", "-r", f"image:={ns}/image",
                   "-r", f"camera_info:={ns}/camera_info"], tmp_path, "world")
    perception = spawn([executable("perception_node"), "--ros-args", "-r", f"__ns:={ns}",
                        "-p", f"markers_file:={MARKERS}"], tmp_path, "perception")
    # the skill runs until it is cancelled (a peer process), so the test sees exactly when the tree stops it
    skills = spawn([sys.executable, SKILL_PEER, f"{ns}/execute_skill", f"{ns}/skill_events"], tmp_path, "skills")
    # features go stale FEATURE_TIMEOUT_S after the last frame: longer than a loaded machine's stall of the
    # chain, so that only the unplugged camera makes them stale
    executor = spawn([executable("executor_node"), "--ros-args", "-r", f"__ns:={ns}", "-p", "tick_rate_hz:=50.0",
                      "-p", f"feature_timeout_s:={FEATURE_TIMEOUT_S}"], tmp_path, "executor")
    processes = [world, perception, skills, executor]
    events: list[str] = []
    statuses: list[ExecutorStatus] = []
    features: list[FeatureFrame] = []
    peer = RosPeer("test_camera_chain")

    def logs() -> str:
        return f"events={events}\n" + "\n".join(f"--- {p.log.name}\n{p.output()[-3000:]}" for p in processes)

    try:
        node = peer.node
        node.create_subscription(String, f"{ns}/skill_events", lambda m: events.append(m.data), EVENTS_QOS)
        node.create_subscription(ExecutorStatus, f"{ns}/executor/status", statuses.append, 10)
        node.create_subscription(FeatureFrame, f"{ns}/features", features.append, 10)
        camera = node.create_client(SetBool, "/cam1world/sim_world/camera_connected")
        tree_pub = node.create_publisher(LearnedTree, f"{ns}/tree", LATCHED)
        # the perceived features arrive, with the contract's names, and the table's static distances right
        assert wait_until(lambda: len(features) > 5, 40), logs()
        frame = features[-1]
        values = dict(zip(frame.names, frame.values))
        assert frame.header.frame_id == "table" and len(frame.names) == 67
        assert 0.3 < values["d_mug_box"] < 0.7 and values["d_hand_table"] > 0.0, values
        # a tree whose action runs while a perceived feature is known and in range
        xml = to_xml(Control("ReactiveSequence", [TreeCondition("d_mug_box", 0.0, 2.0), Action("Move-to-Trash")]))
        tree = LearnedTree(built=True, xml=xml, selector="vad")
        tree.header.stamp = node.get_clock().now().to_msg()
        tree_pub.publish(tree)
        assert wait_until(lambda: events.count("goal Move-to-Trash") == 1, 30), logs()
        assert wait_until(lambda: statuses and statuses[-1].current_action == "Move-to-Trash", 10), logs()
        # the skill runs on live features: nothing has stopped it before the camera is unplugged
        assert events == ["goal Move-to-Trash"] and not statuses[-1].features_stale, logs()

        # (idempotent: resent until answered, see call_until_answered)
        assert warm_up(camera, SetBool.Request(data=False), logs).success  # unplugged
        assert wait_until(lambda: "cancel Move-to-Trash" in events, 30), logs()
        assert wait_until(lambda: statuses[-1].features_stale and statuses[-1].current_action == "", 10), logs()
        assert not wait_until(lambda: events.count("goal Move-to-Trash") > 1, 1.0), logs()  # nothing blind
        assert events == ["goal Move-to-Trash", "cancel Move-to-Trash"], logs()

        assert warm_up(camera, SetBool.Request(data=True), logs).success  # plugged in again
        assert wait_until(lambda: events.count("goal Move-to-Trash") == 2, 30), logs()
        assert wait_until(lambda: not statuses[-1].features_stale, 10), logs()
    finally:
        peer.close()
        # the executor first: it cancels the running skill at its exit and waits for the skill server's answer
        # (stopped before it, the server left the executor waiting out its 10 s bound, and itself its own)
        for process in reversed(processes):
            process.stop()


@pytest.mark.timeout(PROCESS_TIMEOUT_S + 60)
def test_demo_through_the_camera_reaches_the_goal_and_reports_what_perception_cost(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    # What is recorded through the camera is what perception keeps up with: replayed at 4x on a machine
    # loaded by other work (load average 20), a demonstration gave 65-67 feature frames, and three such
    # sparse ones learned no tree. At 2x each demonstration has twice the frames whatever the load.
    result, logs = run_demo(out, replay_speed=2.0)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:] + logs
    lines = result.stdout.splitlines()
    assert lines[-1] == "goal reached"
    assert (out / "logs" / "perception_node.log").is_file()
    assert any("perturbation! drop: trash knocked out of the hand" in line for line in lines)
    # the task, the perturbation while carrying, the recovery, up to the drop (after it, the tree may
    # react for a moment to the trash falling in the images; see docs/nodes.md)
    run = check_recovered_run(actions_run(lines), demonstrated_actions(out / "learned"))
    assert run.count("Grasp-Trash") >= 2, run
    # what perception cost is reported, and features came out for the frames that went in; how many frames
    # a loaded machine drops is not this test's business (benchmarks/bench_camera.py measures it, alone)
    cost = next(line for line in lines if "perception while the robot ran:" in line)
    match = re.search(r"(\d+) frames in, (\d+) feature frames out, (\d+) dropped \(([\d.]+) %\).* p50 ([\d.]+) ms, "
                      r"p99 ([\d.]+) ms", cost)
    assert match, cost
    frames_in, frames_out, dropped = (int(match.group(i)) for i in (1, 2, 3))
    assert frames_out > 0 and frames_out + dropped == frames_in, cost
    assert float(match.group(4)) == pytest.approx(100.0 * dropped / frames_in, abs=0.05), cost
    assert 0.0 < float(match.group(5)) <= float(match.group(6)), cost
    # what the recorder wrote came through the camera: the contract's 67 features, every action labelled
    dataset = read_dataset(out / "demonstrations")
    assert [d.label for d in dataset.demonstrations] == ["p04/demo1", "p04/demo2", "p04/demo3"]
    for demo in dataset.demonstrations:
        assert len(demo.feature_names) == 67 and demo.n_samples > 50
        assert set(demo.actions) >= {"Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan", "Drop-Trash"}


@pytest.mark.timeout(60)
def test_world_with_a_markers_file_of_another_task_exits_2_naming_the_problem(tmp_path: Path) -> None:
    world = spawn([executable("sim_world_node"), "--ros-args", "-r", "__ns:=/cam3world", "-p", "camera:=true",
                   "-p", f"markers_file:={REPO / 'config' / 'sim_markers_stacking.yaml'}"], tmp_path, "world")
    try:
        assert wait_until(lambda: not world.alive(), 30), world.output()
        assert world.popen.returncode == 2
        errors = [line for line in world.output().splitlines() if "error" in line]
        assert errors == ["sim_world_node: error: markers: objects ['cube1', 'cube2', 'cube3'] are not objects of "
                          "the simulated task ['hand', 'table', 'trash', 'trashcan', 'mug', 'box', 'book', 'lamp']"], \
            world.output()
    finally:
        world.stop()
