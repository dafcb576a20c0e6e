"""Ticking a learned tree reactively against live features: the core of the executor node (no rclpy).

:class:`TreeExecutor` owns the py_trees tree built from the model (:func:`bt_learner_ros.bt.behaviours.build`)
and ticks it against a :class:`FeatureCache`. The policies the node relies on live here so that they
are testable without ROS:

- **Staleness.** Features whose latest frame arrived longer than ``feature_timeout_s`` ago (by the
  monotonic clock of arrival, not the header stamp, so clock offsets between machines do not matter)
  are *unknown*: every ``FeatureInRange`` reads NaN and fails, and the skills are gated off
  (:class:`GatedSkills`): running skills are cancelled and none is started until fresh features
  arrive -- the robot never acts blind, even through a ``RunAction`` no condition guards.
- **Tree swap.** :meth:`TreeExecutor.set_tree` halts the old tree (its running skill is cancelled)
  before the new one is built; :func:`parse_tree` rejects an invalid tree with the reason, before
  anything is halted, so the old tree keeps running.
- **After SUCCESS.** The tree is reactive: by default it keeps being ticked after the root succeeds,
  so that a later perturbation of the world (a feature leaving its range) is recovered;
  ``stop_on_success=True`` stops ticking at the first SUCCESS until a new tree is set.
- **Snapshots.** The per-node statuses in depth-first order (parents first, ids as in
  ``ExecutorStatus.nodes``) and a text picture of the tree.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Callable, Mapping

import py_trees

from bt_learner_ros.bt.behaviours import SkillRunner, SkillState, build, halt
from bt_learner_ros.bt.tree import ACTION_TAG, CONDITION_TAG, Action, Condition, Node, from_xml, render_ascii
from bt_learner_ros.errors import ConfigError, InvalidTreeError

# Same values as bt_learner_msgs/NodeStatus STATUS_* and ExecutorStatus STATE_*.
STATUS_INVALID, STATUS_RUNNING, STATUS_SUCCESS, STATUS_FAILURE = 0, 1, 2, 3
STATE_NO_TREE, STATE_RUNNING, STATE_SUCCESS, STATE_FAILURE = 0, 1, 2, 3
_STATUS_CODE = {
    py_trees.common.Status.INVALID: STATUS_INVALID,
    py_trees.common.Status.RUNNING: STATUS_RUNNING,
    py_trees.common.Status.SUCCESS: STATUS_SUCCESS,
    py_trees.common.Status.FAILURE: STATUS_FAILURE,
}
_STATUS_MARK = {STATUS_INVALID: "-", STATUS_RUNNING: "RUNNING", STATUS_SUCCESS: "SUCCESS", STATUS_FAILURE: "FAILURE"}


@dataclass(frozen=True)
class TreeNodeInfo:
    """One node of the executed tree: ``id`` in depth-first order (root 0), the root is its own parent."""

    id: int
    parent_id: int
    type: str
    name: str


@dataclass(frozen=True)
class TickReport:
    """What one tick did.

    Attributes:
        state: a ``STATE_*`` value (the root's status; ``STATE_NO_TREE`` without a tree).
        current_action: the action of the first running ``RunAction`` (depth first), ``""`` when none.
        tick_count: ticks since the tree was set.
        stale: the features were stale (unknown) at this tick.
        changed: some node's status differs from the previous tick's.
    """

    state: int
    current_action: str
    tick_count: int
    stale: bool
    changed: bool


def parse_tree(xml: str, built: bool = True, reason: str = "") -> Node:
    """The tree model of a learned tree; raise :class:`InvalidTreeError` saying why it cannot run."""
    if not built:
        raise InvalidTreeError(f"the learner did not build a tree: {reason or 'no reason given'}")
    if not xml.strip():
        raise InvalidTreeError("the tree message has built=true but no XML")
    return from_xml(xml)


class FeatureCache:
    """The latest feature values and when they arrived; thread-safe (callbacks write, the tick reads).

    Args:
        timeout_s: features older than this (seconds since arrival) are stale, i.e. unknown.
    """

    def __init__(self, timeout_s: float) -> None:
        if not timeout_s > 0:
            raise ConfigError(f"feature timeout must be > 0 seconds, got {timeout_s}")
        self.timeout_s = timeout_s
        self._lock = threading.Lock()
        self._values: Mapping[str, float] = {}
        self._received = -math.inf

    def update(self, values: Mapping[str, float], received: float) -> None:
        """Replace the values (metres, NaN = unseen) with a frame that arrived at ``received`` (monotonic s)."""
        with self._lock:
            self._values, self._received = values, received

    def fresh_values(self, now: float) -> Mapping[str, float] | None:
        """The latest values, or None when there are none or they are older than the timeout at ``now``."""
        with self._lock:
            if now - self._received > self.timeout_s:
                return None
            return self._values

    def age(self, now: float) -> float:
        """Seconds since the latest frame arrived (inf before the first)."""
        with self._lock:
            return now - self._received


class GatedSkills:
    """A :class:`SkillRunner` that can be switched off: off, running skills are cancelled, none starts.

    While off, ``start`` sends nothing and ``poll`` answers FAILED, so ``RunAction`` leaves fail.
    """

    def __init__(self, inner: SkillRunner) -> None:
        self.inner = inner
        self.enabled = True
        self._active: set[str] = set()

    def start(self, action: str) -> None:
        if self.enabled:
            self.inner.start(action)
            self._active.add(action)

    def poll(self, action: str) -> SkillState:
        if not self.enabled or action not in self._active:
            return SkillState.FAILED
        state = self.inner.poll(action)
        if state is not SkillState.RUNNING:
            self._active.discard(action)
        return state

    def cancel(self, action: str) -> None:
        if action in self._active:
            self._active.discard(action)
            self.inner.cancel(action)

    def disable(self) -> list[str]:
        """Switch off; returns the actions whose skills were cancelled."""
        self.enabled = False
        cancelled = sorted(self._active)
        for action in cancelled:
            self.cancel(action)
        return cancelled

    def enable(self) -> None:
        self.enabled = True

    @property
    def active(self) -> list[str]:
        """Actions whose skill was started and has not finished or been cancelled."""
        return sorted(self._active)


def _node_type(node: Node) -> str:
    if isinstance(node, Condition):
        return CONDITION_TAG
    if isinstance(node, Action):
        return ACTION_TAG
    return node.kind


def _node_label(node: Node) -> str:
    if isinstance(node, Condition):
        return node.name or f"{node.feature} in [{node.min:.4g}, {node.max:.4g}]"
    if isinstance(node, Action):
        return node.name or node.action
    return node.name or node.kind


class TreeExecutor:
    """Ticks one tree at a time against a :class:`FeatureCache`, dispatching skills to ``skills``.

    Args:
        skills: runs the skills of ``RunAction`` leaves (the node's action client, or a simulation).
        feature_timeout_s: features older than this are unknown (see the module docstring).
        stop_on_success: stop ticking at the first root SUCCESS (default: keep ticking, reactive).
        clock: monotonic seconds, for staleness.
    """

    def __init__(self, skills: SkillRunner, feature_timeout_s: float = 0.5, stop_on_success: bool = False,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.skills = GatedSkills(skills)
        self.features = FeatureCache(feature_timeout_s)
        self.stop_on_success = stop_on_success
        self.clock = clock
        self.tree: Node | None = None
        self.root: py_trees.behaviour.Behaviour | None = None
        self.nodes: list[TreeNodeInfo] = []
        self.tick_count = 0
        self._behaviours: list[py_trees.behaviour.Behaviour] = []
        self._action_indices: list[int] = []
        self._values: Mapping[str, float] = {}
        self._last_statuses: list[int] = []
        self._done = False

    # -- the tree ----------------------------------------------------------------------------------------
    def _feature(self, name: str) -> float:
        return self._values.get(name, math.nan)

    def set_tree(self, tree: Node) -> None:
        """Halt the current tree (cancelling its running skill) and switch to ``tree`` (validated model)."""
        root = build(tree, self._feature, self.skills)  # may raise: then nothing was halted
        self.halt()
        behaviours: list[py_trees.behaviour.Behaviour] = []
        infos: list[TreeNodeInfo] = []
        stack: list[tuple[py_trees.behaviour.Behaviour, int]] = [(root, 0)]
        while stack:  # depth first, parents before children, like tree.iter_nodes
            behaviour, parent = stack.pop()
            index = len(behaviours)
            behaviours.append(behaviour)
            model = behaviour.model  # type: ignore[attr-defined]
            infos.append(TreeNodeInfo(index, parent, _node_type(model), _node_label(model)))
            stack.extend((child, index) for child in reversed(behaviour.children))
        self.tree, self.root, self.nodes, self._behaviours = tree, root, infos, behaviours
        self._action_indices = [i for i, info in enumerate(infos) if info.type == ACTION_TAG]
        self._last_statuses = [STATUS_INVALID] * len(infos)
        self.tick_count, self._done = 0, False

    def halt(self) -> None:
        """Stop every running node of the current tree; running skills are cancelled."""
        if self.root is not None:
            halt(self.root)

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)

    # -- ticking -----------------------------------------------------------------------------------------
    def tick(self, now: float | None = None) -> TickReport:
        """Tick the tree once against the features fresh at ``now`` (monotonic seconds)."""
        now = self.clock() if now is None else now
        fresh = self.features.fresh_values(now)
        stale = fresh is None
        if stale and self.skills.enabled:
            self.skills.disable()
        elif not stale and not self.skills.enabled:
            self.skills.enable()
        if self.root is None:
            return TickReport(STATE_NO_TREE, "", 0, stale, False)
        self._values = {} if fresh is None else fresh
        if not self._done:
            self.root.tick_once()
            self.tick_count += 1
            if self.stop_on_success and self.root.status == py_trees.common.Status.SUCCESS:
                self._done = True
        statuses = self.statuses()
        changed = statuses != self._last_statuses
        self._last_statuses = statuses
        current = ""
        for index in self._action_indices:
            if statuses[index] == STATUS_RUNNING:
                current = self._behaviours[index].model.action  # type: ignore[attr-defined]
                break
        state = {STATUS_RUNNING: STATE_RUNNING, STATUS_SUCCESS: STATE_SUCCESS}.get(statuses[0], STATE_FAILURE)
        return TickReport(state, current, self.tick_count, stale, changed)

    def statuses(self) -> list[int]:
        """Each node's ``STATUS_*`` after the last tick, depth first."""
        code = _STATUS_CODE
        return [code[b.status] for b in self._behaviours]

    def messages(self) -> list[str]:
        """Each node's feedback message after the last tick, depth first."""
        return [b.feedback_message for b in self._behaviours]

    def snapshot_text(self, statuses: list[int] | None = None) -> str:
        """A text picture of the tree with each node's status (and a leaf's feedback)."""
        if self.tree is None:
            return "(no tree)"
        statuses = self.statuses() if statuses is None else statuses
        marks = {}
        for behaviour, status in zip(self._behaviours, statuses):
            mark = _STATUS_MARK[status]
            if not behaviour.children and behaviour.feedback_message:
                mark += f": {behaviour.feedback_message}"
            marks[id(behaviour.model)] = mark  # type: ignore[attr-defined]
        return render_ascii(self.tree, marks)


__all__ = [
    "FeatureCache", "GatedSkills", "TickReport", "TreeExecutor", "TreeNodeInfo", "parse_tree",
    "STATUS_INVALID", "STATUS_RUNNING", "STATUS_SUCCESS", "STATUS_FAILURE",
    "STATE_NO_TREE", "STATE_RUNNING", "STATE_SUCCESS", "STATE_FAILURE",
]
