"""sim_world_node: the simulated task world as a robot (skill server + live features) and as a
source of simulated human demonstrations (replayed as live topics for the recorder)."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import cv2
import numpy as np
import rclpy
from bt_learner_msgs.action import ExecuteSkill
from bt_learner_msgs.msg import FeatureFrame, RecorderStatus
from bt_learner_msgs.srv import Replay, StartDemonstration, StopDemonstration
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Bool, String
from std_srvs.srv import SetBool, Trigger

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.errors import BtLearnerError, ConfigError
from bt_learner_ros.nodes.conversions import (
    array_to_image,
    camera_to_camera_info,
    feature_frame,
    seconds_to_stamp,
    stamp_to_seconds,
)
from bt_learner_ros.nodes.params import declare, parameter
from bt_learner_ros.nodes.services import call_service
from bt_learner_ros.nodes.spinning import spin_until_shutdown
from bt_learner_ros.perception.config import load_camera, load_markers, package_config_file
from bt_learner_ros.perception.webcam import ImageQuality, SimulatedCamera
from bt_learner_ros.simulation.camera import replayed_scenes
from bt_learner_ros.simulation.demonstrations import demonstrated_scene, simulate_demonstration
from bt_learner_ros.simulation.scenes import new_scene
from bt_learner_ros.simulation.tasks import DEFAULT_SKILL_STYLE, SKILL_STYLES, TASK_NAMES, get_task
from bt_learner_ros.simulation.world import World, skill_geometry

REPLAY_FRAME_TIMEOUT = 1.0
"""Seconds a replay through the camera waits for perception's features of a frame before it counts the frame
as lost and goes on (perception takes about 10 ms a frame, 30 ms on a loaded machine: a second is a frame that
will not come)."""

REPLAY_LABEL_TIMEOUT = 1.0
"""Seconds a replay waits for the recorder to report an action's label (its ``~/status``, published on every
new label) before it sends that action's first sample. The label and the features travel on two topics, and a
loaded machine delivered the label up to 12 samples after the features it belongs to (the grasp recorded
12 samples long under the reach's label), which moved learned ranges by millimetres from one run to the next.
Waiting makes the recorded segments the demonstrated ones however slow the machine; a second is a recorder
that will not answer (then the replay goes on, as before)."""

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The image frame's name (``header.frame_id`` of ``image`` and ``camera_info``).
CAMERA_FRAME = "sim_camera"


@dataclass(frozen=True)
class SimWorldConfig:
    """The world's parameters (see :class:`SimWorldNode`)."""

    task: str = parameter("trash", f"simulated task: {', '.join(TASK_NAMES)}")
    seed: int = parameter(0, "world and demonstration seed")
    skill_style: str = parameter(DEFAULT_SKILL_STYLE, f"how the hand picks objects up, in the replayed demonstrations "
                                 f"and in the robot's skills: {', '.join(SKILL_STYLES)}", read_only=True)
    rate_hz: float = parameter(30.0, "simulation step and feature publishing rate, Hz", low=0.1, high=10000.0)
    replay_speed: float = parameter(1.0, "default playback speed factor of ~/replay", low=0.01, high=1000.0)
    recorder: str = parameter("/recorder", "namespace of the recorder's services")
    participant: int = parameter(0, "whose demonstrations are replayed (and, with scene 'demonstrated', whose "
                                 "table and skill geometry the robot's world has)", low=0, high=100000)
    scene: str = parameter("new", "where the robot works: 'new' (a table arranged anew: start poses drawn from the "
                           "task's distribution, every distractor moved 3-8 cm, the robot's nominal skills) or "
                           "'demonstrated' (the participant's first demonstrated scene, skills fitted to them)")
    camera: bool = parameter(False, "publish webcam images (image, camera_info) instead of features", read_only=True)
    camera_file: str = parameter("", "webcam intrinsics, camera_info YAML (empty: config/sim_camera.yaml)",
                                 read_only=True)
    markers_file: str = parameter("", "markers YAML the objects wear (empty: config/sim_markers_<task>.yaml)",
                                  read_only=True)
    camera_rate_hz: float = parameter(30.0, "webcam frames per second", low=0.1, high=1000.0, read_only=True)
    image_encoding: str = parameter("mono8", "mono8 or bgr8", read_only=True)
    blur_sigma: float = parameter(ImageQuality.blur_sigma, "webcam blur, pixels", low=0.0, high=20.0, read_only=True)
    noise_sigma: float = parameter(ImageQuality.noise_sigma, "webcam pixel noise, grey levels", low=0.0, high=100.0,
                                   read_only=True)
    jpeg_quality: int = parameter(ImageQuality.jpeg_quality, "JPEG quality of the webcam's frames, 0 = none",
                                  low=0, high=100, read_only=True)
    occlusion_rate: float = parameter(ImageQuality.occlusion_rate, "extra random occlusions per second",
                                      low=0.0, high=100.0, read_only=True)


class SimWorldNode(Node):
    """The simulated world of a task (``trash``, ``stacking`` or ``tidy``), in a skill style.

    Parameters:
        task (string): ``trash``, ``stacking`` or ``tidy``. seed (int): world and demonstration seed.
        skill_style (string, ``descend``): how the hand picks objects up
            (:data:`~bt_learner_ros.simulation.tasks.SKILL_STYLES`; ``bt-learn simulate --style``): ``descend``
            -- the reach stops above the object, the grasp descends and closes; ``lift`` -- the reach ends at
            the grasp pose, the grasp closes and lifts. The replayed demonstrations and the robot's skills
            alike.
        participant (int): the simulated participant whose demonstrations ``~/replay`` plays.
        scene (string): where the robot works. ``new`` (default): a table arranged anew -- start poses
            drawn from the task's distribution and every distractor moved 3-8 cm from where it stood in
            the demonstrations (:func:`bt_learner_ros.simulation.scenes.new_scene`), the robot's skills
            with the task's nominal geometry. ``demonstrated``: the participant's first demonstrated
            scene, the robot's skills ending where that participant's actions ended.
        rate_hz (double): simulation step and feature publishing rate.
        replay_speed (double): default playback speed factor of ``~/replay``.
        recorder (string): namespace of the recorder's services (``<recorder>/start``, ``<recorder>/stop``).
        camera (bool, false): be seen through a webcam instead of publishing features: publish ``image``
            and ``camera_info`` at ``camera_rate_hz`` (the replayed demonstrations rendered frame by
            frame while a replay runs); the perception node then makes the features.
        camera_file (string): the webcam's intrinsics, camera_info YAML (default: ``config/sim_camera.yaml``).
        markers_file (string): the markers the objects wear, the perception markers YAML (default:
            ``config/sim_markers_<task>.yaml``; give the perception node the same file).
        camera_rate_hz (double, 30): frames per second of the robot's world.
        image_encoding (string, ``mono8``): ``mono8`` (a monochrome webcam, 300 kB a frame) or ``bgr8``
            (colour, 900 kB: beyond Fast DDS's default shared-memory segment, see docs/nodes.md).
        blur_sigma (double, pixels), noise_sigma (double, grey levels), jpeg_quality (int, 0 = none),
            occlusion_rate (double, per second): what the webcam adds (``perception.webcam.ImageQuality``).

    Publishes:
        ``features`` (bt_learner_msgs/FeatureFrame): the world's features at ``rate_hz`` (the replayed
            demonstration's while a replay runs), stamped with the current time. Not with ``camera``.
        ``~/true_features`` (bt_learner_msgs/FeatureFrame): with ``camera``, the world's exact features at
            ``rate_hz`` (what a motion-capture system would say; for monitoring, not for the robot).
        ``image`` (sensor_msgs/Image), ``camera_info`` (sensor_msgs/CameraInfo): with ``camera``, sensor-data
            QoS, the same stamp on both.
        ``action_label`` (std_msgs/String): during a replay, the demonstrated action of each sample.
        ``~/goal_reached`` (std_msgs/Bool, transient-local): whether the task's goal holds, on change.

    Action servers:
        ``execute_skill`` (bt_learner_msgs/ExecuteSkill): runs the robot's skill of a demonstrated action;
            cancelling it stops the skill where it is. A new goal preempts the running one.

    Services:
        ``~/replay`` (bt_learner_msgs/Replay): replay simulated human demonstrations through the recorder.
        ``~/perturb`` (std_srvs/Trigger): change the world under the robot (e.g. move an object back).
        ``~/reset`` (std_srvs/Trigger): start the task again from its initial state.
        ``~/camera_connected`` (std_srvs/SetBool): with ``camera``, unplug (false) or plug in (true) the
            webcam: no frames are published while it is unplugged.
    """

    def __init__(self) -> None:
        super().__init__("sim_world")
        self.config = declare(self, SimWorldConfig)
        self.task_name, self.seed, self.participant = self.config.task, self.config.seed, self.config.participant
        self.rate_hz, self.replay_speed = self.config.rate_hz, self.config.replay_speed
        recorder = self.config.recorder
        if self.config.skill_style not in SKILL_STYLES:
            raise ConfigError(f"parameter skill_style: expected one of {', '.join(SKILL_STYLES)}, "
                              f"got {self.config.skill_style!r}")
        self.task = get_task(self.task_name, self.config.skill_style)
        if self.config.scene not in ("new", "demonstrated"):
            raise ConfigError(f"parameter scene: expected 'new' or 'demonstrated', got {self.config.scene!r}")
        self._lock = threading.RLock()
        self.world = self._make_world(self.participant)
        self._replaying = False
        self._goal_reached: bool | None = None
        self._skill_owner: object | None = None
        self._last_step = time.monotonic()

        self.camera: SimulatedCamera | None = self._make_camera() if self._camera_settings() else None
        self.camera_connected = True
        self.frames_published = 0
        self.features_pub = self.create_publisher(FeatureFrame, "~/true_features" if self.camera else "features", 10)
        if self.camera is not None:
            self.image_pub = self.create_publisher(Image, "image", qos_profile_sensor_data)
            self.info_pub = self.create_publisher(CameraInfo, "camera_info", qos_profile_sensor_data)
            self.create_timer(1.0 / self.camera_rate_hz, self._on_camera_frame, MutuallyExclusiveCallbackGroup())
            # what perception made of the replayed frames: a replay waits for each frame's features (below)
            self._perceived = threading.Condition()
            self._perceived_stamps: set[int] = set()
            self.create_subscription(FeatureFrame, "features", self._on_perceived, 100,
                                     callback_group=MutuallyExclusiveCallbackGroup())
            self.create_service(SetBool, "~/camera_connected", self._on_camera_connected,
                                callback_group=MutuallyExclusiveCallbackGroup())
        self.label_pub = self.create_publisher(String, "action_label", 10)
        # the recorder's label, as it reports it: a replay waits for each new label (see _wait_labelled)
        self._labelled = threading.Condition()
        self._recorder_label: str | None = None
        self._status_topic = f"{recorder}/status"
        self.create_subscription(RecorderStatus, self._status_topic, self._on_recorder_status, LATCHED,
                                 callback_group=MutuallyExclusiveCallbackGroup())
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
        seen = (f"; seen through a {self.camera.camera.width}x{self.camera.camera.height} webcam at "
                f"{self.camera_rate_hz:g} frames/s ({self.markers_file})" if self.camera else "")
        self.get_logger().info(f"simulated {self.task_name} world ({self.task.skill_style} style) with "
                               f"{len(self.world.feature_names)} features{seen}")

    # --- the webcam ----------------------------------------------------------------------------------

    def _camera_settings(self) -> bool:
        """Read the webcam's parameters; whether the world is seen through it."""
        config = self.config
        self.camera_file = config.camera_file or str(package_config_file("sim_camera.yaml"))
        self.markers_file = config.markers_file or str(package_config_file(f"sim_markers_{self.task_name}.yaml"))
        self.camera_rate_hz = config.camera_rate_hz
        self.image_encoding = config.image_encoding
        self.image_quality = ImageQuality(blur_sigma=config.blur_sigma, noise_sigma=config.noise_sigma,
                                          jpeg_quality=config.jpeg_quality, occlusion_rate=config.occlusion_rate)
        if self.image_encoding not in ("bgr8", "mono8"):
            raise BtLearnerError(f"parameter 'image_encoding': expected mono8 or bgr8, got {self.image_encoding!r}")
        return config.camera

    def _make_camera(self) -> SimulatedCamera:
        return SimulatedCamera(load_camera(self.camera_file), load_markers(self.markers_file), self.task.object_names,
                               quality=self.image_quality, seed=self.seed)

    def _publish_image(self, positions: np.ndarray, stamp_seconds: float | None = None) -> None:
        """Render ``positions`` (n_objects, 3) and publish the image and camera_info, stamped ``stamp_seconds``
        (None: the time the rendered frame is out -- as a camera driver stamps a frame it has read out)."""
        camera = self.camera
        if camera is None or not self.camera_connected:
            return
        image = camera.render(positions, stamp_seconds if stamp_seconds is not None else time.time())
        if self.image_encoding == "mono8":
            image = np.ascontiguousarray(image[:, :, 0])
        stamp = seconds_to_stamp(stamp_seconds) if stamp_seconds is not None else self.get_clock().now().to_msg()
        self.image_pub.publish(array_to_image(image, self.image_encoding, stamp, CAMERA_FRAME))
        self.info_pub.publish(camera_to_camera_info(camera.camera, stamp, CAMERA_FRAME))
        self.frames_published += 1

    def _on_perceived(self, msg: FeatureFrame) -> None:
        with self._perceived:
            if self._replaying:
                self._perceived_stamps.add(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
                self._perceived.notify_all()

    def _wait_perceived(self, stamp_seconds: float, timeout: float = REPLAY_FRAME_TIMEOUT) -> bool:
        """Block until perception's features of the replayed frame stamped ``stamp_seconds`` are out
        (False after ``timeout``: the frame counts as lost, the replay goes on)."""
        msg = seconds_to_stamp(stamp_seconds)
        key = msg.sec * 1_000_000_000 + msg.nanosec
        with self._perceived:
            return self._perceived.wait_for(lambda: key in self._perceived_stamps, timeout=timeout)

    def _on_recorder_status(self, msg: RecorderStatus) -> None:
        with self._labelled:
            self._recorder_label = msg.action_label.strip()
            self._labelled.notify_all()

    def _wait_labelled(self, label: str, timeout: float = REPLAY_LABEL_TIMEOUT) -> bool:
        """Block until the recorder reports ``label`` as its action label (:data:`REPLAY_LABEL_TIMEOUT`);
        without a recorder's status on the graph, a short pause for the label to travel ahead of its samples."""
        if self.count_publishers(self._status_topic) == 0:
            time.sleep(0.005)
            return False
        with self._labelled:
            return self._labelled.wait_for(lambda: self._recorder_label == label.strip(), timeout=timeout)

    def _on_camera_frame(self) -> None:
        with self._lock:
            if self._replaying:
                return
            positions = self.world.positions.copy()
        self._publish_image(positions)

    def _on_camera_connected(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.camera_connected = bool(request.data)
        response.success = True
        response.message = "camera plugged in" if self.camera_connected else "camera unplugged"
        self.get_logger().info(response.message)
        return response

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
                scenes = replayed_scenes(self.task, int(request.participant), index, self.seed) if self.camera else None
                start = call_service(self.start_client, StartDemonstration.Request(
                    participant=demo.participant, demonstration=demo.name), timeout=10.0)
                if not start.success:
                    raise RuntimeError(f"recorder refused to start {demo.label}: {start.message}")
                self._play(demo, speed, scenes)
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

    def _play(self, demo, speed: float, scenes=None) -> None:  # noqa: ANN001 - a Demonstration, ReplayedScenes
        """Publish the demonstration's samples at ``speed`` times its pace: its features, or (with the
        camera) each sample's scene rendered as an image -- at most ``camera_rate_hz`` images per second
        of wall time, as a real camera would see a person moving ``speed`` times faster (samples in
        between are not seen), and always an action's last sample: a fast replay would otherwise skip
        the few samples that show an action's end (the trash landing in the can), which a camera at
        the person's own pace sees. Through the camera the person waits for perception: each frame is
        followed by perception's features of it (or :data:`REPLAY_FRAME_TIMEOUT`), and a replay that fell
        behind goes on from where it is, so a loaded machine sees the same frames more slowly instead of
        losing whole actions (which then cannot be learned)."""
        base = stamp_to_seconds(self.get_clock().now().to_msg())
        wall_start = time.monotonic()
        label = None
        next_frame = -float("inf")  # the demonstration time of the next frame the camera sees
        frame_period = 0.95 * speed / self.camera_rate_hz
        for index, (t, action, values) in enumerate(zip(demo.t, demo.actions, demo.values)):
            delay = wall_start + (t - demo.t[0]) / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif scenes is not None:
                wall_start -= delay  # behind (perception is slower than the replay): the person waits
            if action != label:
                label = action
                self.label_pub.publish(String(data=str(action)))
                self._wait_labelled(str(action))  # the label travels on its own topic: it goes first
                if scenes is None:
                    wall_start = time.monotonic() - (t - demo.t[0]) / speed  # the person waited for it too
            stamp = base + t - demo.t[0]  # the demonstration's own time, whatever the playback speed
            if scenes is None:
                self.features_pub.publish(feature_frame(demo.feature_names, values, seconds_to_stamp(stamp)))
            elif t >= next_frame or index == len(demo.t) - 1 \
                    or demo.actions[index + 1] != action:  # an action's last sample: its end state is seen
                next_frame = t + frame_period
                self._publish_image(scenes.positions[index], stamp)
                self._wait_perceived(stamp)
        time.sleep(0.2 if scenes is None else 0.5)  # let the last frames arrive before the recorder is told to stop


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    try:
        node = SimWorldNode()
    except BtLearnerError as err:
        print(f"sim_world_node: error: {err}")
        rclpy.try_shutdown()
        raise SystemExit(2) from err
    # the webcam renders one small frame at a time: OpenCV's worker threads would cost more CPU than they
    # save (the world's process with the camera at 30 frames/s: 81 % of a core with one thread per core,
    # 70 % with one), CPU that perception and the executor then lack on a small machine
    cv2.setNumThreads(1)
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    spin_until_shutdown(node, executor.spin)


if __name__ == "__main__":
    main()
