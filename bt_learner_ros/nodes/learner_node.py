"""learner_node: learns a Behavior Tree from recorded demonstrations and publishes it (latched)."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

import rclpy
from bt_learner_msgs.msg import ConditionSet, LearnedTree, RecorderStatus
from bt_learner_msgs.srv import Correct, Learn
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from bt_learner_ros.errors import BtLearnerError
from bt_learner_ros.learning import config as learning
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.corrections import correct
from bt_learner_ros.learning.from_folder import learn_from_folder, select_demonstrations
from bt_learner_ros.learning.pipeline import LearnResult, write_outputs
from bt_learner_ros.learning.replay import Replay, leave_one_out
from bt_learner_ros.nodes.conversions import condition_set_msg, learned_tree_msg
from bt_learner_ros.nodes.params import declare, parameter
from bt_learner_ros.nodes.spinning import spin_until_shutdown

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


@dataclass(frozen=True)
class LearnerParameters:
    """The node's parameters, read once at start-up (see :class:`LearnerNode`)."""

    demonstrations_dir: str = parameter("demonstrations", "folder of recorded demonstrations "
                                        "(<participant>/<demo>.csv)")
    output_dir: str = parameter("learned", "folder for tree.xml, conditions.json and report.json")
    selector: str = parameter("vad", f"condition selection: {', '.join(learning.SELECTORS)}")
    threshold: float | None = parameter(None, "selector threshold M, m^2; not set = chosen from the data "
                                        f"(where they do not split: {learning.thresholds_help()})", ros_type=float)
    preselect: str = parameter("task", f"feature pre-selection: {', '.join(learning.PRESELECTORS)} (task: the "
                               "objects the demonstrations interact with)")
    contact_radius: float = parameter(learning.DEFAULT_CONTACT_RADIUS, "metres between two markers that count as "
                                      "contact for the task pre-selection (markers mounted off the objects' "
                                      "centres need more)", low=0.001, high=10.0)
    n_p: int = parameter(learning.DEFAULT_N_P, "pre/post-condition phase length N_p, samples", low=1, high=10000)
    window: int = parameter(learning.DEFAULT_WINDOW, "VCA rolling window, samples", low=1, high=10000)
    baseline_features: list[str] = parameter([], "pre-defined features of the baseline selector "
                                             "(not set = task.yaml's baseline_features)", ros_type=list)
    jitter_copies: int = parameter(0, "jittering augmentation: extra noisy copies per demonstration", low=0,
                                   high=1000)
    learn_on_new_demonstration: bool = parameter(False, "learn again after every new demonstration")
    min_demonstrations: int = parameter(2, "fewest demonstrations to learn from automatically", low=1, high=100000)
    write_plots: bool = parameter(False, "also write the condition, criterion and tree pictures (PNG) to output_dir "
                                  "after every tree built")
    leave_one_out: bool = parameter(True, "after every tree built, also replay each demonstration on the tree "
                                    "learned without it (learns once more per demonstration)")


class LearnerNode(Node):
    """Learns pre/post-conditions and a backchained Behavior Tree, and publishes them.

    Parameters:
        demonstrations_dir (string): the recorder's output folder (``<participant>/<demo>.csv``).
        output_dir (string): where ``tree.xml``, ``conditions.json`` and ``report.json`` are written.
        selector (string): condition selection, ``vad``, ``ssd``, ``vca`` or ``baseline``.
        threshold (double): the selector's threshold, m^2; not set = chosen from the data.
        preselect (string): feature pre-selection, ``task`` (default), ``none``, ``dt`` or ``corr``.
        n_p (int): phase length N_p in samples (5). window (int): VCA window in samples (10).
        baseline_features (string[]): the pre-defined feature list of the ``baseline`` selector (not set =
            ``task.yaml``'s ``baseline_features``).
        jitter_copies (int): jittering augmentation, extra noisy copies of each demonstration (0 = none).
        learn_on_new_demonstration (bool): learn again whenever the recorder reports a new demonstration.
        min_demonstrations (int): do not learn automatically from fewer demonstrations than this.
        write_plots (bool): after every tree built (learned or corrected), also draw the pictures of
            ``bt-learn plot`` into ``output_dir`` (conditions, criteria, tree and replay PNGs; takes seconds).
        leave_one_out (bool): after every tree learned, also replay each demonstration on the tree learned
            without it (:func:`~bt_learner_ros.learning.replay.leave_one_out`; one more learning per
            demonstration). The tree replayed on its own demonstrations, and this, are logged, written
            to ``report.json`` (``replay``) and returned in the ``~/learn`` response's ``message``.

    Publishes:
        ``~/tree`` (bt_learner_msgs/LearnedTree, transient-local): the last tree that was built.
        ``~/result`` (bt_learner_msgs/LearnedTree, transient-local): every learning outcome, including
            failures with their reason (``built`` false); ``~/tree`` then keeps the previous tree.
        ``~/conditions`` (bt_learner_msgs/ConditionSet, transient-local): the conditions of the last tree.

    Subscribes:
        ``recorder_status`` (bt_learner_msgs/RecorderStatus): new demonstrations, when learning on them.

    Services:
        ``~/learn`` (bt_learner_msgs/Learn): learn from the named demonstrations (empty = all).
        ``~/correct`` (bt_learner_msgs/Correct): edit the conditions in ``output_dir`` (``bt-learn edit``
            syntax), rebuild the tree without learning again, publish it; a bad edit changes nothing.
    """

    def __init__(self) -> None:
        super().__init__("learner")
        self.params = declare(self, LearnerParameters)
        self._lock = threading.Lock()
        self._known_demonstrations: set[str] | None = None
        self.tree_pub = self.create_publisher(LearnedTree, "~/tree", LATCHED)
        self.result_pub = self.create_publisher(LearnedTree, "~/result", LATCHED)
        self.conditions_pub = self.create_publisher(ConditionSet, "~/conditions", LATCHED)
        self.create_service(Learn, "~/learn", self._on_learn)
        self.create_service(Correct, "~/correct", self._on_correct)
        if self.params.learn_on_new_demonstration:
            self.create_subscription(RecorderStatus, "recorder_status", self._on_recorder_status, LATCHED)
        self.get_logger().info(
            f"learning from {self.params.demonstrations_dir} with selector={self.params.selector} "
            f"preselect={self.params.preselect}; results in {self.params.output_dir}"
        )

    def config(self) -> LearnConfig:
        """The LearnConfig for the current parameters (not set = the core's defaults)."""
        p = self.params
        return LearnConfig.from_options(selector=p.selector, threshold=p.threshold, preselect=p.preselect, n_p=p.n_p,
                                        window=p.window, baseline_features=p.baseline_features,
                                        jitter_copies=p.jitter_copies, contact_radius=p.contact_radius)

    def learn(self, selection: list[str]) -> tuple[LearnedTree, str]:
        """Learn from the selected demonstrations, publish, and write the outputs; returns (msg, why it was not
        built -- or, when it was, the replay of the tree on its demonstrations in one line)."""
        stamp = self.get_clock().now().to_msg()
        with self._lock:
            started = time.perf_counter()
            try:
                result, labels = learn_from_folder(Path(self.params.demonstrations_dir), selection, self.config())
            except BtLearnerError as err:
                msg = LearnedTree(built=False, reason=str(err), selector=self.params.selector,
                                  preselect=self.params.preselect, learning_seconds=time.perf_counter() - started)
                msg.header.stamp = stamp
                self.result_pub.publish(msg)
                self.get_logger().error(f"learning failed: {err}")
                return msg, str(err)
            msg = learned_tree_msg(result, labels, stamp)
            if result.built and self.params.leave_one_out:
                result.leave_one_out = self._leave_one_out(selection, result)
            self._write(result)
            if result.built:
                self._plots()
            self.result_pub.publish(msg)
            if result.built:
                self.tree_pub.publish(msg)
                self.conditions_pub.publish(condition_set_msg(result, stamp))
                self.get_logger().info(
                    f"tree built from {len(labels)} demonstrations: {result.n_nodes} nodes, "
                    f"features {', '.join(result.features_selected)}"
                )
                replayed = self._replay_text(result)
                self.get_logger().info(replayed)
                return msg, replayed
            self.get_logger().warning(f"tree not built ({result.reason}); keeping the previous tree")
            return msg, result.reason

    def _leave_one_out(self, selection: list[str], result: LearnResult) -> Replay | None:
        """Each demonstration replayed on the tree learned without it; None when that fails or there are
        fewer than three (the failure is logged: the tree is published anyway)."""
        try:
            demos = select_demonstrations(Path(self.params.demonstrations_dir), selection)
            return leave_one_out(demos, result.config, result.actions)
        except BtLearnerError as err:
            self.get_logger().error(f"leaving one demonstration out failed: {err}")
            return None

    @staticmethod
    def _replay_text(result: LearnResult) -> str:
        """``replay: ...; leave one out: ...`` (see :meth:`~bt_learner_ros.learning.replay.Replay.describe`)."""
        text = f"replay: {result.replay.describe()}" if result.replay is not None else "replay: none"
        if result.leave_one_out is not None:
            text += f"; leave one out: {result.leave_one_out.describe()}"
        return text

    def _write(self, result: LearnResult) -> None:
        try:
            write_outputs(result, Path(self.params.output_dir))
        except (BtLearnerError, OSError) as err:
            self.get_logger().error(f"could not write results to {self.params.output_dir}: {err}")

    def _plots(self) -> None:
        if not self.params.write_plots:
            return
        from bt_learner_ros.learning.plots import write_plots  # matplotlib only when asked for

        try:
            written = write_plots(Path(self.params.output_dir))
        except (BtLearnerError, OSError) as err:
            self.get_logger().error(f"could not draw the pictures in {self.params.output_dir}: {err}")
            return
        self.get_logger().info(f"wrote {len(written.files)} pictures to {self.params.output_dir}")

    def correct(self, edits: list[str]) -> tuple[LearnedTree | None, str]:
        """Apply ``edits`` to the learned conditions, rebuild and publish; returns (msg or None, what
        changed or why nothing did)."""
        stamp = self.get_clock().now().to_msg()
        with self._lock:
            try:
                rebuilt = correct(Path(self.params.output_dir), edits)
            except BtLearnerError as err:
                self.get_logger().error(f"correction refused, nothing changed: {err}")
                return None, str(err)
            result = rebuilt.result
            msg = learned_tree_msg(result, [d.label for d in rebuilt.demonstrations], stamp)
            self.result_pub.publish(msg)
            self.tree_pub.publish(msg)
            self.conditions_pub.publish(condition_set_msg(result, stamp))
            self._plots()
        changes = [c for entry in rebuilt.report["edits"][-len(edits):] for c in entry.get("changes", [])]
        summary = (f"rebuilt a tree of {result.n_nodes} nodes after {len(edits)} edit(s): "
                   + ("; ".join(changes[:5]) or "nothing changed")
                   + (f"; ... ({len(changes)} changes)" if len(changes) > 5 else ""))
        self.get_logger().info(summary)
        return msg, summary

    def _on_correct(self, request: Correct.Request, response: Correct.Response) -> Correct.Response:
        msg, text = self.correct(list(request.edits))
        response.ok = msg is not None
        response.message = text
        if msg is not None:
            response.tree = msg
        return response

    def _on_learn(self, request: Learn.Request, response: Learn.Response) -> Learn.Response:
        msg, text = self.learn(list(request.demonstrations))
        response.success = msg.built
        response.tree = msg
        built = f"built a tree of {msg.n_nodes} nodes from {len(msg.demonstrations)} demonstrations"
        response.message = f"{built}; {text}" if msg.built else text
        return response

    def _on_recorder_status(self, status: RecorderStatus) -> None:
        finished = set(status.demonstrations)
        if self._known_demonstrations is None:
            self._known_demonstrations = finished
            self.get_logger().info(f"the recorder holds {len(finished)} finished demonstration(s): learning when "
                                   "a new one is reported")
            return
        new = finished - self._known_demonstrations
        self._known_demonstrations = finished
        if new and len(finished) >= self.params.min_demonstrations:
            self.get_logger().info(f"new demonstration(s) {sorted(new)}: learning again")
            self.learn([])
        elif new:
            self.get_logger().info(f"new demonstration(s) {sorted(new)}: {len(finished)} of min_demonstrations="
                                   f"{self.params.min_demonstrations}, not learning yet")


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    spin_until_shutdown(LearnerNode())


if __name__ == "__main__":
    main()
