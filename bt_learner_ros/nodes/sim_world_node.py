"""sim_world_node: the simulated task world as a robot (skill server + live features) and as a
source of simulated human demonstrations (replayed as live topics for the recorder)."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from bt_learner_msgs.action import ExecuteSkill
from bt_learner_msgs.msg import FeatureFrame
from bt_learner_msgs.srv import Replay, StartDemonstration, StopDemonstration
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.errors import BtLearnerError, ConfigError
from bt_learner_ros.nodes.conversions import feature_frame, seconds_to_stamp, stamp_to_seconds
from bt_learner_ros.nodes.params import declare, parameter
from bt_learner_ros.nodes.services import call_service
from bt_learner_ros.nodes.spinning import spin_until_shutdown
from bt_learner_ros.simulation.demonstrations import demonstrated_scene, simulate_demonstration
from bt_learner_ros.simulation.scenes import new_scene
from bt_learner_ros.simulation.tasks import TASK_NAMES, get_task
from bt_learner_ros.simulation.world import World, skill_geometry

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@dataclass(frozen=True)
class SimWorldConfig:
    """The world's parameters (see :class:`SimWorldNode`)."""

    task: str = parameter("trash", f"simulated task: {', '.join(TASK_NAMES)}")
    seed: int = parameter(0, "world and demonstration seed")
    rate_hz: float = parameter(30.0, "simulation step and feature publishing rate, Hz", low=0.1, high=10000.0)
    replay_speed: float = parameter(1.0, "default playback speed factor of ~/replay", low=0.01, high=1000.0)
    recorder: str = parameter("/recorder", "namespace of the recorder's services")
    participant: int = parameter(0, "whose demonstrations are replayed (and, with scene 'demonstrated', whose "
                                 "table and skill geometry the robot's world has)", low=0, high=100000)
    scene: str = parameter("new", "where the robot works: 'new' (a table arranged anew: start poses drawn from the "
                           "task's distribution, every distractor moved 3-8 cm, the robot's nominal skills) or "
                           "'demonstrated' (the participant's first demonstrated scene, skills fitted to them)")


class SimWorldNode(Node):
    """The simulated world of a task (``trash`` or ``stacking``).

    Parameters:
        task (string): ``trash`` or ``stacking``. seed (int): world and demonstration seed.
        participant (int): the simulated participant whose demonstrations ``~/replay`` plays.
        scene (string): where the robot works. ``new`` (default): a table arranged anew -- start poses
            drawn from the task's distribution and every distractor moved 3-8 cm from where it stood in
            the demonstrations (:func:`bt_learner_ros.simulation.scenes.new_scene`), the robot's skills
            with the task's nominal geometry. ``demonstrated``: the participant's first demonstrated
            scene, the robot's skills ending where that participant's actions ended.
        rate_hz (double): simulation step and feature publishing rate.
        replay_speed (double): default playback speed factor of ``~/replay``.
        recorder (string): namespace of the recorder's services (``<recorder>/start``, ``<recorder>/stop``).

    Publishes:
        ``features`` (bt_learner_msgs/FeatureFrame): the world's features at ``rate_hz`` (the replayed
            demonstration's while a replay runs), stamped with the current time.
        ``action_label`` (std_msgs/String): during a replay, the demonstrated action of each sample.
        ``~/goal_reached`` (std_msgs/Bool, transient-local): whether the task's goal holds, on change.

    Action servers:
        ``execute_skill`` (bt_learner_msgs/ExecuteSkill): runs the robot's skill of a demonstrated action;
            cancelling it stops the skill where it is. A new goal preempts the running one.

    Services:
        ``~/replay`` (bt_learner_msgs/Replay): replay simulated human demonstrations through the recorder.
        ``~/perturb`` (std_srvs/Trigger): change the world under the robot (e.g. move an object back).
        ``~/reset`` (std_srvs/Trigger): start the task again from its initial state.
    """

    def __init__(self) -> None:
        super().__init__("sim_world")
        self.config = declare(self, SimWorldConfig)
        self.task_name, self.seed, self.participant = self.config.task, self.config.seed, self.config.participant
        self.rate_hz, self.replay_speed = self.config.rate_hz, self.config.replay_speed
        recorder = self.config.recorder
        self.task = get_task(self.task_name)
        if self.config.scene not in ("new", "demonstrated"):
            raise ConfigError(f"parameter scene: expected 'new' or 'demonstrated', got {self.config.scene!r}")
        self._lock = threading.RLock()
        self.world = self._make_world(self.participant)
        self._replaying = False
        self._goal_reached: bool | None = None
        self._skill_owner: object | None = None
        self._last_step = time.monotonic()

        self.features_pub = self.create_publisher(FeatureFrame, "features", 10)
        self.label_pub = self.create_publisher(String, "action_label", 10)
        self.goal_pub = self.create_publisher(Bool, "~/goal_reached", LATCHED)
        reentrant = ReentrantCallbackGroup()
        self.create_timer(1.0 / self.rate_hz, self._on_step, MutuallyExclusiveCallbackGroup())
        ActionServer(self, ExecuteSkill, "execute_skill", execute_callback=self._execute,
                     goal_callback=lambda _goal: GoalResponse.ACCEPT,
                     cancel_callback=lambda _handle: CancelResponse.ACCEPT, callback_group=reentrant)
        self.create_service(Replay, "~/replay", self._on_replay, callback_group=reentrant)
        self.create_service(Trigger, "~/perturb", self._on_perturb, callback_group=reentrant)
        self.create_service(Trigger, "~/reset", self._on_reset, callback_group=reentrant)
        self.start_client = self.create_client(StartDemonstration, f"{recorder}/start", callback_group=reentrant)
        self.stop_client = self.create_client(StopDemonstration, f"{recorder}/stop", callback_group=reentrant)
        self.get_logger().info(f"simulated {self.task_name} world with {len(self.world.feature_names)} features")

    # --- the robot's world -------------------------------------------------------------------------

    def _make_world(self, participant: int) -> World:
        if self.config.scene == "demonstrated":
            demos = [simulate_demonstration(self.task, participant, d, seed=self.seed) for d in range(self.task.demos)]
            return World(self.task, seed=self.seed,
                         positions=demonstrated_scene(self.task, participant, 0, self.seed),
                         geometry=skill_geometry(self.task, demos))
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, participant, self.task.seed_key, 13]))
        world = World(self.task, seed=self.seed, positions=new_scene(self.task, rng))
        nominal = self.task.nominal_positions()
        shifts = {name: np.linalg.norm(world.positions[self.task.index(name), :2] - nominal[self.task.index(name), :2])
                  for name in self.task.distractors}
        moved = ", ".join(f"{name} {100 * shift:.1f} cm" for name, shift in shifts.items())
        self.get_logger().info(f"a new scene: distractors moved from where they stood in the demonstrations ({moved})")
        return world

    def _on_step(self) -> None:
        now = time.monotonic()
        dt, self._last_step = now - self._last_step, now
        with self._lock:
            if self._replaying:
                return
            self.world.step(min(dt, 0.2))
            values = self.world.features()
            reached = bool(self.world.goal_reached())
        self.features_pub.publish(feature_frame(self.world.feature_names, values, self.get_clock().now().to_msg()))
        if reached != self._goal_reached:
            self._goal_reached = reached
            self.goal_pub.publish(Bool(data=reached))
            self.get_logger().info("goal reached" if reached else "goal does not hold")

    def _execute(self, goal_handle) -> ExecuteSkill.Result:  # noqa: ANN001 - rclpy's ServerGoalHandle
        action = goal_handle.request.action
        owner = object()
        with self._lock:
            try:
                self.world.start(action)
            except BtLearnerError as err:
                goal_handle.abort()
                return ExecuteSkill.Result(success=False, message=str(err))
            self._skill_owner = owner
        self.get_logger().info(f"skill {action} started")
        feedback = ExecuteSkill.Feedback()
        period = 1.0 / self.rate_hz
        while rclpy.ok():
            with self._lock:
                preempted = self._skill_owner is not owner
                if goal_handle.is_cancel_requested and not preempted:
                    self.world.cancel(action)
                    self._skill_owner = None
                state = self.world.poll(action) if not preempted else SkillState.FAILED
            if goal_handle.is_cancel_requested:
                goal_handle.canceled()
                self.get_logger().info(f"skill {action} cancelled")
                return ExecuteSkill.Result(success=False, message="cancelled")
            if preempted:
                goal_handle.abort()
                return ExecuteSkill.Result(success=False, message="preempted by a newer goal")
            if state is SkillState.SUCCEEDED:
                goal_handle.succeed()
                self.get_logger().info(f"skill {action} succeeded")
                return ExecuteSkill.Result(success=True, message="")
            if state is SkillState.FAILED:
                goal_handle.abort()
                self.get_logger().warning(f"skill {action} failed")
                return ExecuteSkill.Result(success=False, message=f"{action} failed in the world")
            feedback.state = "running"
            goal_handle.publish_feedback(feedback)
            time.sleep(period)
        goal_handle.abort()
        return ExecuteSkill.Result(success=False, message="shutting down")

    def _on_perturb(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            response.message = self.world.perturb()
        response.success = True
        self.get_logger().info(f"perturbation: {response.message}")
        return response

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            self.world = self._make_world(self.participant)
            self._skill_owner = None
        response.success, response.message = True, "world reset to the initial state"
        return response

    # --- replay of simulated human demonstrations ----------------------------------------------------

    def _on_replay(self, request: Replay.Request, response: Replay.Response) -> Replay.Response:
        count = int(request.demonstrations) or int(self.task.demos)
        speed = float(request.speed) or self.replay_speed
        recorded: list[str] = []
        with self._lock:  # the robot's world stops publishing: only the replayed frames are recorded
            self._replaying = True
        try:
            for index in range(count):
                demo = simulate_demonstration(self.task, int(request.participant), index, seed=self.seed)
                start = call_service(self.start_client, StartDemonstration.Request(
                    participant=demo.participant, demonstration=demo.name), timeout=10.0)
                if not start.success:
                    raise RuntimeError(f"recorder refused to start {demo.label}: {start.message}")
                self._play(demo, speed)
                stop = call_service(self.stop_client, StopDemonstration.Request(discard=False), timeout=10.0)
                if not stop.success:
                    raise RuntimeError(f"recorder could not finish {demo.label}: {stop.message}")
                recorded.append(demo.label)
                self.get_logger().info(f"replayed {demo.label} ({demo.n_samples} samples) -> {stop.csv_path}")
            response.success, response.message = True, f"replayed {len(recorded)} demonstrations"
            with self._lock:  # the robot now works on this participant's table
                self.participant = int(request.participant)
                self.world = self._make_world(self.participant)
                self._skill_owner = None
        except (RuntimeError, TimeoutError, BtLearnerError) as err:
            response.success, response.message = False, str(err)
            self.get_logger().error(f"replay failed: {err}")
        finally:
            with self._lock:
                self._replaying = False
        response.recorded = recorded
        return response

    def _play(self, demo, speed: float) -> None:  # noqa: ANN001 - a Demonstration
        base = stamp_to_seconds(self.get_clock().now().to_msg())
        wall_start = time.monotonic()
        label = None
        for t, action, values in zip(demo.t, demo.actions, demo.values):
            delay = wall_start + (t - demo.t[0]) / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if action != label:
                label = action
                self.label_pub.publish(String(data=str(action)))
                time.sleep(0.005)  # the label travels on its own topic: let it arrive before its first frame
            self.features_pub.publish(feature_frame(demo.feature_names, values, seconds_to_stamp(base + t - demo.t[0])))
        time.sleep(0.2)  # let the last frames arrive before the recorder is told to stop


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    try:
        node = SimWorldNode()
    except BtLearnerError as err:
        print(f"sim_world_node: error: {err}")
        rclpy.try_shutdown()
        raise SystemExit(2) from err
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    spin_until_shutdown(node, executor.spin)


if __name__ == "__main__":
    main()
