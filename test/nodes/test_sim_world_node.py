"""sim_world_node over real DDS: its ``skill_style`` parameter is the style of the robot's skills (and of the
replayed demonstrations); a style it does not know is one line naming the parameter and exit 2; a replay
recorded by the recorder has the demonstrated action of every sample, however fast it is played."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from rclpy.action import ActionClient

from bt_learner_msgs.action import ExecuteSkill
from bt_learner_msgs.msg import FeatureFrame
from bt_learner_msgs.srv import Replay
from bt_learner_ros.data.dataset import read_demonstration
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.tasks import GRASP_HEIGHT, PREGRASP_HEIGHT, get_task
from ros_helpers import RosPeer, executable, spawn, wait_until


def reach_height(tmp_path: Path, ns: str, style: str) -> float:
    """How far above the trash the robot's hand stops after Move-to-Trash in a world of ``style``, metres
    (``-dz_hand_trash`` of the first feature frame stamped after the skill's result)."""
    world = spawn([executable("sim_world_node"), "--ros-args", "-r", f"__ns:={ns}", "-p", "task:=trash",
                   "-p", f"skill_style:={style}"], tmp_path, f"world_{style}")
    frames: list[FeatureFrame] = []
    peer = RosPeer(f"test_sim_world_{style}")
    try:
        peer.node.create_subscription(FeatureFrame, f"{ns}/features", frames.append, 10)
        client = ActionClient(peer.node, ExecuteSkill, f"{ns}/execute_skill")
        assert client.wait_for_server(timeout_sec=60.0), world.output()
        assert f"simulated trash world ({style} style)" in world.output()
        goal = client.send_goal_async(ExecuteSkill.Goal(action="Move-to-Trash"))
        assert wait_until(goal.done, 30.0) and goal.result().accepted, world.output()
        result = goal.result().get_result_async()
        assert wait_until(result.done, 60.0) and result.result().result.success, world.output()
        done = peer.node.get_clock().now().nanoseconds * 1e-9
        assert wait_until(lambda: frames and frames[-1].header.stamp.sec + frames[-1].header.stamp.nanosec * 1e-9
                          > done, 10.0), world.output()
        values = dict(zip(frames[-1].names, frames[-1].values))
        return -values["dz_hand_trash"]
    finally:
        peer.close()
        world.stop()


@pytest.mark.timeout(240)
def test_the_skill_style_parameter_is_the_robots_skills_style(tmp_path: Path) -> None:
    # descend: the reach stops above the trash, for the grasp to descend; lift: at the grasp pose
    assert reach_height(tmp_path, "/sw1", "descend") == pytest.approx(PREGRASP_HEIGHT, abs=0.01)
    assert reach_height(tmp_path, "/sw2", "lift") == pytest.approx(GRASP_HEIGHT, abs=0.01)


def test_an_unknown_skill_style_is_one_line_naming_the_parameter_and_exit_2(tmp_path: Path) -> None:
    run = subprocess.run([executable("sim_world_node"), "--ros-args", "-p", "skill_style:=hover"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stdout + run.stderr
    assert run.stdout == ("sim_world_node: error: parameter skill_style: expected one of descend, lift, "
                          "got 'hover'\n"), run.stdout + run.stderr


@pytest.mark.timeout(240)
def test_a_fast_replay_is_recorded_with_the_demonstrated_label_of_every_sample(tmp_path: Path) -> None:
    # At 8x a demonstration's 300 samples go out in 1.3 s (240 frames/s) while the recorder writes them: the labels
    # (their own topic) must still mark the samples they belong to. The world waits for the recorder to report
    # each new label; before, a loaded machine recorded a grasp 12 samples off its demonstrated start.
    out = tmp_path / "demos"
    recorder = spawn([executable("recorder_node"), "--ros-args", "-r", "__ns:=/rl", "-r", "__node:=recorder",
                      "-p", f"output_dir:={out}", "-p", "bag:=false"], tmp_path, "recorder")
    world = spawn([executable("sim_world_node"), "--ros-args", "-r", "__ns:=/rl", "-p", "task:=trash",
                   "-p", "recorder:=/rl/recorder"], tmp_path, "world")
    with recorder, world, RosPeer("test_replay_labels") as peer:
        client = peer.node.create_client(Replay, "/rl/sim_world/replay")
        assert client.wait_for_service(timeout_sec=60.0), world.output()
        future = client.call_async(Replay.Request(participant=2, demonstrations=2, speed=8.0))
        assert wait_until(future.done, 120.0), world.output() + recorder.output()
        answer = future.result()
        assert answer.success, answer.message + world.output() + recorder.output()
        task = get_task("trash")
        for index, label in enumerate(answer.recorded):
            shown = simulate_demonstration(task, 2, index, seed=0)
            recorded = read_demonstration(out / f"{label}.csv")
            assert list(recorded.actions) == list(shown.actions), label
