"""The end-to-end demonstration (``make demo``): teach the simulated robot a task by showing it.

Five nodes run as separate processes over DDS, as a user would start them with ``ros2 run``:
``sim_world_node`` (the world and its webcam: simulated human demonstrations, then the robot's
skills), ``perception_node`` (the webcam's images -> features), ``recorder_node``, ``learner_node``
and ``executor_node``. This script is the person at the keyboard: it asks the world to replay a
participant's demonstrations in front of the camera (recorded by the recorder from the perceived
features), asks the learner to learn, lets the executor run the learned tree on the simulated robot
-- its conditions tick on what perception makes of the camera's images while the robot's hand moves,
a closed loop through the camera -- knocks the carried object out of the hand mid-task, and reports
whether the goal was reached and what perception cost. ``--features-only`` leaves the camera and
perception out: the world publishes its exact features (faster).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
from bt_learner_msgs.msg import ExecutorStatus, FeatureFrame, LearnedTree
from bt_learner_msgs.srv import Learn, Replay
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from bt_learner_ros.bt.pictures import render_picture
from bt_learner_ros.bt.tree import Condition, from_xml, iter_nodes, render_ascii
from bt_learner_ros.evaluation.metrics import missing_from, score_from
from bt_learner_ros.learning.config import PRESELECTORS, SELECTORS, LearnConfig
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.nodes.conversions import stamp_to_seconds
from bt_learner_ros.nodes.services import call_service
from bt_learner_ros.simulation.tasks import DEFAULT_SKILL_STYLE, SKILL_STYLES, TASK_NAMES, TaskDefinition, get_task

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def installed(name: str) -> str:
    """The installed executable of a node (what ``ros2 run bt_learner_ros <name>`` runs)."""
    from ament_index_python.packages import get_package_prefix

    return str(Path(get_package_prefix("bt_learner_ros")) / "lib" / "bt_learner_ros" / name)


def _die_with_parent() -> None:
    """In the child, before exec: be sent SIGTERM when the demo dies, however it dies (Linux)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


class Processes:
    """The demo's node processes, each logging to ``<out>/logs/<name>.log``; all stopped on exit."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.children: dict[str, subprocess.Popen] = {}
        log_dir.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, *ros_args: str) -> None:
        argv = [installed(name), "--ros-args", *ros_args]
        log = open(self.log_dir / f"{name}.log", "wb")
        self.children[name] = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                               preexec_fn=_die_with_parent)

    def check(self) -> None:
        for name, child in self.children.items():
            if child.poll() is not None:
                raise RuntimeError(f"{name} exited with code {child.returncode}; see {self.log_dir / (name + '.log')}")

    def stop(self) -> None:
        for child in self.children.values():
            if child.poll() is None:
                os.killpg(child.pid, signal.SIGINT)
        for child in self.children.values():
            try:
                child.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(child.pid, signal.SIGKILL)
                child.wait()


class PerceptionCost:
    """What perception costs, from the operator's side: frames in (the world's ``camera_info``, one per
    image), features out (perception's ``features``, stamped with their image's stamp), and the latency
    image -> features (a feature frame's arrival minus its image's stamp: rendering is done, so this is
    image transport + detection + feature transport), counted while :attr:`measuring`."""

    def __init__(self) -> None:
        self.measuring = False
        self.frames: set[int] = set()
        self.features: set[int] = set()
        self.latencies: list[float] = []
        self.lock = threading.Lock()

    def on_frame(self, msg: CameraInfo) -> None:
        if self.measuring:
            with self.lock:
                self.frames.add(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    def on_features(self, msg: FeatureFrame, arrival: float) -> None:
        if self.measuring:
            with self.lock:
                self.features.add(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
                self.latencies.append(arrival - stamp_to_seconds(msg.header.stamp))

    def summary(self) -> str:
        """One line: frames in, features out, dropped frames, latency p50/p99 (ms)."""
        import numpy as np

        with self.lock:
            frames, matched = len(self.frames), len(self.frames & self.features)
            latencies = np.asarray(self.latencies) * 1000.0
        dropped = frames - matched
        share = 100.0 * dropped / frames if frames else 0.0
        if latencies.size:
            p50, p99 = np.percentile(latencies, [50, 99])
            timing = f"latency image -> features p50 {p50:.1f} ms, p99 {p99:.1f} ms"
        else:
            timing = "no latency measured"
        return f"{frames} frames in, {matched} feature frames out, {dropped} dropped ({share:.1f} %), {timing}"


class Operator(Node):
    """The person at the keyboard: calls the nodes' services and watches their status topics."""

    def __init__(self, camera: bool = False) -> None:
        super().__init__("demo_operator")
        self.status: ExecutorStatus | None = None
        self.snapshot: ExecutorStatus | None = None
        self.goal_reached = False
        self.actions_started: list[str] = []
        self.features: dict[str, float] = {}
        self.perceived = False
        self.cost = PerceptionCost()
        self.create_subscription(ExecutorStatus, "/executor/status", self._on_status, 10)
        # the perturbation is timed on the world's exact features (with the camera: its ground truth)
        self.create_subscription(FeatureFrame, "/sim_world/true_features" if camera else "/features",
                                 self._on_features, 10)
        if camera:
            self.create_subscription(CameraInfo, "/camera_info", self.cost.on_frame, qos_profile_sensor_data)
            self.create_subscription(FeatureFrame, "/features", self._on_perceived, 100)
        self.create_subscription(Bool, "/sim_world/goal_reached", self._on_goal, LATCHED)
        self.replay = self.create_client(Replay, "/sim_world/replay")
        self.perturb = self.create_client(Trigger, "/sim_world/perturb")
        self.learn = self.create_client(Learn, "/learner/learn")

    def _on_status(self, msg: ExecutorStatus) -> None:
        self.status = msg
        if msg.has_snapshot:
            self.snapshot = msg
        if msg.current_action and (not self.actions_started or self.actions_started[-1] != msg.current_action):
            self.actions_started.append(msg.current_action)

    def _on_features(self, msg: FeatureFrame) -> None:
        self.features = dict(zip(msg.names, msg.values))

    def _on_perceived(self, msg: FeatureFrame) -> None:
        self.perceived = True
        self.cost.on_features(msg, time.time())

    def wait_for_perception(self, timeout: float) -> None:
        """Block until perception has turned one of the world's images into features: then it has the
        intrinsics and is connected to the world and to the topic the recorder listens on. A person does
        not start demonstrating before the camera shows them; replayed earlier, a slowly starting
        perception (a loaded machine) loses the first seconds of the first demonstration."""
        deadline = time.monotonic() + timeout
        while not self.perceived:
            if time.monotonic() > deadline:
                raise TimeoutError(f"no features from perception_node within {timeout:.0f} s of its start")
            time.sleep(0.05)

    def _on_goal(self, msg: Bool) -> None:
        self.goal_reached = bool(msg.data)


def run(args: argparse.Namespace) -> int:
    """The demo, step by step (module doc); 0 when the robot reached the goal after the perturbation."""
    out = Path(args.out).resolve()
    if out.exists():
        shutil.rmtree(out)
    demos_dir, learned_dir = out / "demonstrations", out / "learned"
    task = get_task(args.task, args.style)
    config = LearnConfig.from_options(selector=args.selector, preselect=args.preselect)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    processes = Processes(out / "logs")
    rclpy.init()
    camera = not args.features_only
    operator = Operator(camera=camera)
    executor = SingleThreadedExecutor()
    executor.add_node(operator)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    if args.scene is None:
        args.scene = "new"
    try:
        print(f"== 1. starting the nodes (logs in {out / 'logs'})")
        _start_nodes(processes, args, task, config, demos_dir, learned_dir, camera)
        _demonstrate(operator, args, task, camera)
        print(f"== 3. learning (selector={config.selector}, preselect={config.preselect})")
        learned = call_service(operator.learn, Learn.Request(), timeout=120).tree
        if not learned.built:
            print(f"   tree NOT built: {learned.reason}")
            print("goal NOT reached")
            return 1
        _report_learned(learned, learned_dir, task)
        perturbed = _run_robot(operator, processes, args, task, camera)
        _print_artifacts(learned, learned_dir, demos_dir, operator.snapshot)
        reached = perturbed and operator.goal_reached
        print("goal reached" if reached else "goal NOT reached")
        return 0 if reached else 1
    except (RuntimeError, TimeoutError) as err:
        print(f"demo: error: {err}", file=sys.stderr)
        print("goal NOT reached")
        return 1
    finally:
        processes.stop()
        executor.shutdown()
        spinner.join(timeout=5)
        operator.destroy_node()
        rclpy.try_shutdown()


def _start_nodes(processes: Processes, args: argparse.Namespace, task: TaskDefinition, config: LearnConfig,
                 demos_dir: Path, learned_dir: Path, camera: bool) -> None:
    """Step 1: the five nodes as separate processes (perception only with the camera)."""
    world_args = ["-p", f"task:={args.task}", "-p", f"skill_style:={args.style}", "-p", f"seed:={args.seed}",
                  "-p", f"participant:={args.participant}",
                  "-p", f"scene:={args.scene}", "-p", f"replay_speed:={args.replay_speed}"]
    if camera:
        markers_file = str(Path(args.markers_file or _share_config(f"sim_markers_{args.task}.yaml")).resolve())
        world_args += ["-p", "camera:=true", "-p", f"markers_file:={markers_file}",
                       "-p", f"image_encoding:={args.image_encoding}"]
        processes.start("perception_node", "-p", f"markers_file:={markers_file}")
    processes.start("sim_world_node", *world_args)
    processes.start("recorder_node", "-p", f"output_dir:={demos_dir}")
    learner_args = ["-p", f"demonstrations_dir:={demos_dir}", "-p", f"output_dir:={learned_dir}",
                    "-p", f"selector:={config.selector}", "-p", f"preselect:={config.preselect}",
                    "-r", "recorder_status:=/recorder/status"]
    if args.threshold is not None:
        learner_args += ["-p", f"threshold:={args.threshold}"]
    jitter = task.jitter_copies if args.jitter_copies is None else args.jitter_copies
    if jitter:
        learner_args += ["-p", f"jitter_copies:={jitter}"]
    if args.contact_radius is not None:
        learner_args += ["-p", f"contact_radius:={args.contact_radius}"]
    processes.start("learner_node", *learner_args)
    processes.start("executor_node", "-r", "tree:=/learner/tree", "-p", f"tick_rate_hz:={args.tick_rate_hz}")
    if camera:
        print("   the world is seen through a simulated 640x480 webcam; perception_node makes the features")


def _demonstrate(operator: Operator, args: argparse.Namespace, task: TaskDefinition, camera: bool) -> None:
    """Step 2: the world replays the participant's demonstrations; the recorder records them."""
    replay_speed = args.replay_speed
    seen = "in front of the camera, " if camera else ""
    if camera:
        operator.wait_for_perception(timeout=60.0)
    print(f"== 2. a person demonstrates the {args.task} task ({task.skill_style} style) {args.demos or task.demos} "
          f"times ({seen}replayed at "
          f"{replay_speed}x; recorded by recorder_node)")
    replay = call_service(operator.replay, Replay.Request(participant=args.participant,
                                                           demonstrations=args.demos, speed=replay_speed),
                          timeout=600)
    if not replay.success:
        raise RuntimeError(f"replay failed: {replay.message}")
    for label in replay.recorded:
        print(f"   recorded {label}")


def _report_learned(learned: LearnedTree, learned_dir: Path, task: TaskDefinition) -> None:
    """Step 3, once built: the tree, N_nbt, N_cs, the threshold and the conditions on distractors."""
    tree = from_xml(learned.xml)
    print(render_ascii(tree))
    report = json.loads((learned_dir / "report.json").read_text())
    conditions = json.loads((learned_dir / "conditions.json").read_text())
    spec = task.task_spec()
    needed = len(spec.necessary_conditions)
    found = needed - len(missing_from(conditions, spec))
    n_cs = f", N_cs = {score_from(conditions, spec):.2f} ({found} of {needed} necessary conditions)"
    print(f"   N_nbt = {learned.n_nodes} nodes{n_cs}, {len(learned.features_selected)} features in conditions, "
          f"learned in {learned.learning_seconds * 1000:.0f} ms from {len(learned.demonstrations)} demonstrations")
    print(f"   selector {report['selector']}, threshold {report['threshold']:.3g} m^2"
          f"{' (chosen from the data)' if report.get('threshold_automatic') else ''}, "
          f"pre-selection {report['preselect']}"
          + (f" (task objects: {', '.join(report['task_objects'])})" if report.get("task_objects") else ""))
    on_distractors = [c for c in iter_nodes(tree) if isinstance(c, Condition)
                      and set(feature_objects(c.feature) or ()) & set(task.distractors)]
    print(f"   conditions on distractors ({', '.join(task.distractors)}) in the tree: {len(on_distractors)}")
    print(f"   {replay_summary(report)}")


def replay_summary(report: dict) -> str:
    """One line: the learned tree replayed on its demonstrations (``report.json``'s ``replay``,
    :mod:`bt_learner_ros.learning.replay`): each action's agreement (the share of the samples the person
    labelled with it at which the tree runs it), the actions skipped, and the lowest agreement leaving
    each demonstration out when the learner computed it."""
    replay = report.get("replay")
    if not replay:
        return "replay on the demonstrations: not computed"
    agreement = {a: v for a, v in (replay.get("agreement") or {}).items() if v is not None}
    shown = ", ".join(f"{a} {v:.2f}" for a, v in agreement.items()) or "no action demonstrated"
    skipped = replay.get("skipped") or []
    text = (f"replay on its {len(replay.get('demonstrations') or [])} demonstrations: agreement {shown}; "
            + (f"{len(skipped)} actions skipped" if skipped else "no action skipped"))
    held_out = replay.get("leave_one_out")
    if held_out:
        values = [v for v in (held_out.get("agreement") or {}).values() if v is not None]
        if values:
            text += f"; leaving each out: agreement >= {min(values):.2f}, {len(held_out.get('skipped') or [])} skipped"
    return text


def _run_robot(operator: Operator, processes: Processes, args: argparse.Namespace, task: TaskDefinition,
               camera: bool) -> bool:
    """Step 4: the executor runs the learned tree on the simulated robot, perturbed while carrying, until
    the goal is reached after the perturbation or the time limit; True when the perturbation came."""
    where = ("a table arranged anew: start poses drawn anew, every distractor moved 3-8 cm, the robot's own "
             "skills" if args.scene == "new" else "the participant's demonstrated table")
    through = ", on the perceived features" if camera else ""
    print(f"== 4. the robot runs the learned tree on {where}{through} (executor_node -> ExecuteSkill -> "
          "sim_world_node)")
    operator.cost.measuring = camera
    # the perturbation: while the robot carries the object, just before it reaches its target
    # (its horizontal distance to the target below a third of where it started), the object
    # slips out of the hand and lands back in its start region
    carry = next(a for a in task.actions if a.kind == "carry")
    pair = next(f"{carry.obj}_{carry.target}" if f"dx_{carry.obj}_{carry.target}" in task.feature_names
                else f"{carry.target}_{carry.obj}" for _ in (0,))
    perturbed, carry_start = False, math.nan
    deadline = time.monotonic() + args.time_limit
    while time.monotonic() < deadline:
        processes.check()
        status = operator.status
        value = math.hypot(operator.features.get(f"dx_{pair}", math.nan),
                           operator.features.get(f"dy_{pair}", math.nan))
        if not perturbed and status is not None and status.current_action == carry.name:
            carry_start = value if math.isnan(carry_start) else carry_start
            if value < carry_start / 3:
                message = call_service(operator.perturb, Trigger.Request(), timeout=10).message
                print(f"   during {carry.name}, {value:.3f} m from the {carry.target}: perturbation! {message}")
                perturbed = True
                operator.goal_reached = False
        if perturbed and operator.goal_reached:
            break
        time.sleep(0.01)
    operator.cost.measuring = False
    print(f"   actions run: {' -> '.join(operator.actions_started)}")
    if camera:
        print(f"   perception while the robot ran: {operator.cost.summary()}")
    return perturbed


def _print_artifacts(learned: LearnedTree, learned_dir: Path, demos_dir: Path,
                     snapshot: ExecutorStatus | None) -> None:
    """The files the demo leaves: tree XML, conditions, report, a picture of the tree's last statuses."""
    picture = render_picture(from_xml(learned.xml), learned_dir,
                             [n.status for n in snapshot.nodes] if snapshot is not None else None,
                             [n.message for n in snapshot.nodes] if snapshot is not None else None)
    print("== artifacts")
    print(f"   tree XML:        {learned_dir / 'tree.xml'}")
    print(f"   conditions:      {learned_dir / 'conditions.json'}")
    print(f"   report:          {learned_dir / 'report.json'}")
    print(f"   tree picture:    {picture}")
    print(f"   demonstrations:  {demos_dir} (CSV + MCAP bags)")


def _share_config(name: str) -> str:
    """A parameter file of the installed package (``share/bt_learner_ros/config/<name>``)."""
    from ament_index_python.packages import get_package_share_directory

    return str(Path(get_package_share_directory("bt_learner_ros")) / "config" / name)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="trash", choices=TASK_NAMES)
    parser.add_argument("--style", default=DEFAULT_SKILL_STYLE, choices=SKILL_STYLES,
                        help="the skill style of the demonstrations and of the robot's skills: descend (the reach "
                             "stops above the object, the grasp descends; default) or lift (the reach ends at "
                             "the grasp pose, the grasp lifts)")
    parser.add_argument("--out", default="out/demo", help="folder for demonstrations, tree and logs")
    parser.add_argument("--participant", type=int, default=3, help="simulated participant (0-based) who demonstrates")
    parser.add_argument("--demos", type=int, default=0, help="demonstrations to record (0 = the task's usual)")
    parser.add_argument("--selector", default=None, choices=SELECTORS, help="default: the learner's (vad)")
    parser.add_argument("--threshold", type=float, default=None)
    parser.add_argument("--preselect", default=None, choices=PRESELECTORS, help="default: the learner's (task)")
    parser.add_argument("--scene", default=None, choices=("new", "demonstrated"),
                        help="the robot's table: arranged anew, distractors moved (default), "
                             "or the participant's demonstrated one")
    parser.add_argument("--jitter-copies", type=int, default=None, help="default: the task's (trash: as the paper)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--replay-speed", type=float, default=4.0,
                        help="playback speed of the demonstrations; through the camera they are seen at its 30 "
                             "frames/s (at 4x: every 4th sample)")
    parser.add_argument("--contact-radius", type=float, default=None,
                        help="the learner's contact radius, metres (default: the learner's, 0.10, with the camera "
                             "too: perception reports the objects' points, its markers files give where each "
                             "marker sits on its object)")
    parser.add_argument("--features-only", action="store_true",
                        help="no camera and no perception node: the world publishes its exact features (faster)")
    parser.add_argument("--markers-file", default="", help="markers YAML of the simulated objects "
                        "(default: the package's config/sim_markers_<task>.yaml)")
    parser.add_argument("--image-encoding", default="mono8", choices=["mono8", "bgr8"],
                        help="what the simulated webcam publishes")
    parser.add_argument("--tick-rate-hz", type=float, default=20.0)
    parser.add_argument("--time-limit", type=float, default=120.0, help="seconds for the robot to reach the goal")
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
