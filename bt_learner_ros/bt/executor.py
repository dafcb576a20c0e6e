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
- **Done means seen.** A skill whose result has come is reported done (SUCCEEDED or FAILED) to its
  ``RunAction`` only once a feature frame *stamped* after the result is in the cache (the frame's header
  stamp against the result's stamp, both on the ROS clock, seconds): until then it stays RUNNING, so the
  tree never judges an action's outcome on a frame taken before the action ended (through a camera, an
  older image's features can still arrive after the result). A skill runner that stamps its results
  (:class:`StampedResults`, the node's action client) gets this; if no such frame comes within
  ``feature_timeout_s`` of the result (frames stamped with another clock, a replayed bag), the result
  counts anyway -- by then the features are stale and the skills gated off if no frame came at all.
- **Stuck.** When no action has run and the root has not succeeded for ``stuck_timeout_s``, or one
  action was started ``stuck_restarts`` times without the root succeeding in between (the rule of
  :mod:`bt_learner_ros.bt.restarts`, which the evaluation's runs use too; every start counts, also one
  whose skill fails at once), the tick report names the condition that blocks (:func:`blocking_condition`;
  for a restarted action, from a tick after it ended), with its range and live value:
  ``blocked: Drop-Trash pre dz_trash_trashcan in [-0.37, -0.33], is -0.29``. That is what a person
  corrects (:mod:`bt_learner_ros.learning.corrections`).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
import typing
from dataclasses import dataclass
from typing import Callable, Mapping, Protocol, Sequence, runtime_checkable

import py_trees

from bt_learner_ros.bt.behaviours import SkillRunner, SkillState, build, halt
from bt_learner_ros.bt.restarts import MAX_STARTS, RestartCounter
from bt_learner_ros.bt.tree import ACTION_TAG, CONDITION_TAG, Action, Condition, Control, Node, from_xml, render_ascii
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
        blocked: ``blocked: <action> pre <feature> in [min, max], is <value>`` while the tree is stuck
            (see the module doc), ``""`` otherwise.
        stuck_reason: why the tree counts as stuck (``no action running for 5.0 s``, ``Grasp-Trash
            started 32 times without SUCCESS (Move-to-Trash -> Grasp-Trash -> ...)``), ``""`` when it is not.
    """

    state: int
    current_action: str
    tick_count: int
    stale: bool
    changed: bool
    blocked: str = ""
    stuck_reason: str = ""


_SEQUENCES = ("Sequence", "ReactiveSequence")


@dataclass(frozen=True)
class BlockingCondition:
    """The condition that keeps a stuck tree from going on.

    Attributes:
        owner: the action whose pre-condition it is, or ``goal``.
        condition: the condition (range in metres).
        value: its live value, metres (NaN = unknown).
        node: its index in depth-first order (as ``ExecutorStatus.nodes``).
    """

    owner: str
    condition: Condition
    value: float
    node: int

    def text(self) -> str:
        """``blocked: Drop-Trash pre dz_trash_trashcan in [-0.37, -0.33], is -0.29``."""
        c = self.condition
        what = "goal" if self.owner == "goal" else f"{self.owner} pre"
        value = "unknown" if math.isnan(self.value) else f"{self.value:.3g}"
        return f"blocked: {what} {c.feature} in [{c.min:.3g}, {c.max:.3g}], is {value}"


def _depth_first(tree: Node) -> tuple[list[Node], list[int]]:
    """The nodes depth first (parents first, children in order, as TreeExecutor numbers them) and the
    index of each one's parent (the root is its own parent)."""
    nodes: list[Node] = []
    parents: list[int] = []
    stack: list[tuple[Node, int]] = [(tree, 0)]
    while stack:
        node, parent = stack.pop()
        nodes.append(node)
        parents.append(parent)
        if isinstance(node, Control):
            stack.extend((child, len(nodes) - 1) for child in reversed(node.children))
    return nodes, parents


def condition_owner(nodes: Sequence[Node], parents: Sequence[int], index: int) -> str:
    """The action a condition is a pre-condition of, or ``goal``.

    A pre-condition sits in a PPA: a (Reactive)Sequence whose chain of last children, through nested
    sequences, ends in the action's ``RunAction`` (:mod:`bt_learner_ros.learning.backchain`); the nearest
    such ancestor owns the condition -- also where the chain ends in the action's retry,
    ``Fallback(RunAction(a), Sequence(RunAction(b), RunAction(a)))`` (:mod:`bt_learner_ros.learning.retries`).
    A condition with none is a goal condition.
    """
    current = index
    while current != 0:
        current = parents[current]
        node = nodes[current]
        if isinstance(node, Control) and node.kind in _SEQUENCES:
            last: Node = node
            while isinstance(last, Control) and last.kind in _SEQUENCES:
                last = last.children[-1]
            if (isinstance(last, Control) and last.kind == "Fallback" and last.children
                    and isinstance(last.children[0], Action)):
                last = last.children[0]  # the action with its retry (learning/retries.py)
            if isinstance(last, Action):
                return last.action
    return "goal"


def blocking_condition(tree: Node, statuses: Sequence[int], values: Mapping[str, float], restarted: str = "",
                       flat: tuple[list[Node], list[int]] | None = None) -> BlockingCondition | None:
    """The condition that blocks a stuck tree, from the statuses of its last tick.

    Args:
        tree: the tree.
        statuses: per node, depth first, a ``STATUS_*`` value after the last tick.
        values: the live feature values, metres.
        restarted: the action started over and over, when that is why the tree is stuck: the blocking
            condition is then the failing condition this action is meant to achieve (the condition of
            the innermost Fallback around the action's ``RunAction`` that fails).
        flat: ``tree`` flattened depth first (nodes, parent indices), when the caller keeps it.

    Returns:
        Otherwise the deepest failing condition (the root cause: every condition above it failed
        because its achievers failed on it); ``None`` when no condition fails.
    """
    nodes, parents = flat if flat is not None else _depth_first(tree)
    failing = [i for i, n in enumerate(nodes) if isinstance(n, Condition) and i < len(statuses)
               and statuses[i] == STATUS_FAILURE]
    if not failing:
        return None
    chosen: int | None = None
    if restarted:
        runs = [i for i, n in enumerate(nodes) if isinstance(n, Action) and n.action == restarted]
        runs.sort(key=lambda i: statuses[i] != STATUS_RUNNING if i < len(statuses) else True)
        failing_set = set(failing)
        for run in runs:
            current = run
            while current != 0 and chosen is None:
                current = parents[current]
                node = nodes[current]
                if not (isinstance(node, Control) and node.kind in ("Fallback", "ReactiveFallback")):
                    continue
                first = current + 1  # its first child, depth first: a condition or a group of conditions
                head = nodes[first]
                if isinstance(head, Condition):
                    group = [first]
                elif isinstance(head, Control) and all(isinstance(c, Condition) for c in head.children):
                    group = list(range(first + 1, first + 1 + len(head.children)))
                else:
                    group = []
                hit = [i for i in group if i in failing_set]
                if hit:
                    chosen = hit[0]
            if chosen is not None:
                break
    if chosen is None:
        depth = [0] * len(nodes)
        for i in range(1, len(nodes)):
            depth[i] = depth[parents[i]] + 1
        chosen = max(failing, key=lambda i: (depth[i], -i))
    condition = typing.cast(Condition, nodes[chosen])
    return BlockingCondition(condition_owner(nodes, parents, chosen), condition,
                             float(values.get(condition.feature, math.nan)), chosen)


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
        self._stamp = math.nan

    def update(self, values: Mapping[str, float], received: float, stamp: float = math.nan) -> None:
        """Replace the values (metres, NaN = unseen) with a frame that arrived at ``received`` (monotonic s),
        stamped ``stamp`` (its header stamp, ROS clock seconds; NaN = not stamped)."""
        with self._lock:
            self._values, self._received, self._stamp = values, received, stamp

    @property
    def stamp(self) -> float:
        """The latest frame's header stamp, ROS clock seconds (NaN before the first or when unstamped)."""
        with self._lock:
            return self._stamp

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


@runtime_checkable
class StampedResults(Protocol):
    """A skill runner that knows when each skill's result came (see "Done means seen" in the module doc)."""

    def result_stamp(self, action: str) -> float:
        """When the latest result of ``action``'s skill came, ROS clock seconds (NaN = no result, not known)."""


class GatedSkills:
    """A :class:`SkillRunner` that can be switched off: off, running skills are cancelled, none starts.

    While off, ``start`` sends nothing and ``poll`` answers FAILED, so ``RunAction`` leaves fail. A
    finished skill of a :class:`StampedResults` runner stays RUNNING until ``features`` has a frame stamped
    after its result, or ``settle_timeout_s`` (monotonic ``clock`` seconds) after the result was first
    polled.
    """

    def __init__(self, inner: SkillRunner, features: FeatureCache | None = None,
                 clock: Callable[[], float] = time.monotonic, settle_timeout_s: float = 0.5) -> None:
        self.inner = inner
        self.enabled = True
        self._active: set[str] = set()
        self._features = features
        self._clock = clock
        self.settle_timeout_s = settle_timeout_s
        self._finished_at: dict[str, float] = {}  # action -> monotonic time its result was first polled
        self._started: list[str] = []  # actions started while on, since :meth:`take_started`

    def _seen(self, action: str) -> bool:
        """Whether a feature frame stamped after ``action``'s result is in (or there is nothing to wait for)."""
        if self._features is None or not isinstance(self.inner, StampedResults):
            return True
        result = self.inner.result_stamp(action)
        if math.isnan(result):
            return True
        if self._features.stamp > result:  # NaN (unstamped frames) compares False
            return True
        first = self._finished_at.setdefault(action, self._clock())
        return self._clock() - first >= self.settle_timeout_s

    def start(self, action: str) -> None:
        if self.enabled:
            self.inner.start(action)
            self._active.add(action)
            self._finished_at.pop(action, None)
            self._started.append(action)

    def take_started(self) -> list[str]:
        """The actions started (while on) since the last call, in order; a skill that failed at once included."""
        started, self._started = self._started, []
        return started

    def poll(self, action: str) -> SkillState:
        if not self.enabled or action not in self._active:
            return SkillState.FAILED
        state = self.inner.poll(action)
        if state is not SkillState.RUNNING:
            if not self._seen(action):
                return SkillState.RUNNING  # done, but no frame shows it yet
            self._active.discard(action)
            self._finished_at.pop(action, None)
        return state

    def cancel(self, action: str) -> None:
        if action in self._active:
            self._active.discard(action)
            self._finished_at.pop(action, None)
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
        stuck_timeout_s: seconds without a running action and without root SUCCESS after which the
            tree is stuck (see the module doc); ``inf`` = never.
        stuck_restarts: starts of one action without root SUCCESS in between after which the tree is
            stuck (an action the world keeps undoing, or two actions that keep halting each other); 0 =
            never; default :data:`~bt_learner_ros.bt.restarts.MAX_STARTS`, the evaluation's livelock bound.
    """

    def __init__(self, skills: SkillRunner, feature_timeout_s: float = 0.5, stop_on_success: bool = False,
                 clock: Callable[[], float] = time.monotonic, stuck_timeout_s: float = 5.0,
                 stuck_restarts: int = MAX_STARTS) -> None:
        if not stuck_timeout_s > 0:
            raise ConfigError(f"stuck timeout must be > 0 seconds, got {stuck_timeout_s}")
        if stuck_restarts < 0:
            raise ConfigError(f"stuck restarts must be >= 0, got {stuck_restarts}")
        self.stuck_timeout_s = stuck_timeout_s
        self.stuck_restarts = stuck_restarts
        self._idle_since: float | None = None
        self._restarts = RestartCounter(stuck_restarts)  # starts of each action since the last root SUCCESS
        self._between: tuple[list[int], Mapping[str, float]] | None = None  # last tick the most-started did not run
        self._blocking: BlockingCondition | None = None
        self._flat: tuple[list[Node], list[int]] | None = None
        self.features = FeatureCache(feature_timeout_s)
        self.skills = GatedSkills(skills, self.features, clock, settle_timeout_s=feature_timeout_s)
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
        self._flat = ([b.model for b in behaviours], [info.parent_id for info in infos])  # type: ignore[attr-defined]
        self._action_indices = [i for i, info in enumerate(infos) if info.type == ACTION_TAG]
        self._last_statuses = [STATUS_INVALID] * len(infos)
        self.tick_count, self._done = 0, False
        self._idle_since, self._blocking, self._between = None, None, None
        self._restarts.clear()
        self.skills.take_started()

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
        previous = self._last_statuses
        changed = statuses != previous
        self._last_statuses = statuses
        current = ""
        for index in self._action_indices:
            if statuses[index] == STATUS_RUNNING:
                current = self._behaviours[index].model.action  # type: ignore[attr-defined]
                break
        state = {STATUS_RUNNING: STATE_RUNNING, STATUS_SUCCESS: STATE_SUCCESS}.get(statuses[0], STATE_FAILURE)
        blocked, reason = self._stuck(now, state, current, stale, statuses)
        return TickReport(state, current, self.tick_count, stale, changed, blocked, reason)

    def _stuck(self, now: float, state: int, current: str, stale: bool, statuses: list[int]) -> tuple[str, str]:
        """(``blocked: ...``, why stuck) when the tree is stuck (see the module doc), else ("", "")."""
        cycling = self._restarts.observe(self.skills.take_started(), state == STATE_SUCCESS)
        most = max(self._restarts.starts.items(), key=lambda item: item[1], default=("", 0))[0]
        if most and current != most:
            self._between = (statuses, self._values)
        if state == STATE_SUCCESS:
            self._idle_since, self._blocking, self._between = None, None, None
            return "", ""
        if current:
            self._idle_since = None
        elif self._idle_since is None:
            self._idle_since = now
        restarted = self._restarts.cycling
        if cycling:
            reason = cycling
        elif self._idle_since is not None and now - self._idle_since >= self.stuck_timeout_s:
            reason = f"no action running for {now - self._idle_since:.1f} s"
        else:
            self._blocking = None
            return "", ""
        if stale or self.tree is None:
            return "", reason
        # while the restarted action runs, what it is meant to achieve fails only because it is not done yet:
        # the condition that blocks is named from the last tick at which it did not run, when one failed then
        found = None
        if restarted and current == restarted and self._between is not None:
            found = blocking_condition(self.tree, *self._between, restarted, self._flat)
        if found is None:
            found = blocking_condition(self.tree, statuses, self._values, restarted, self._flat)
        if found is None and self._blocking is not None:
            # a tick that did not reach the condition (a memory node resumed a running child while
            # stuck): it still blocks; its live value
            found = dataclasses.replace(self._blocking, value=float(self._values.get(
                self._blocking.condition.feature, math.nan)))
        self._blocking = found
        return (found.text() if found is not None else ""), reason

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
    "BlockingCondition", "blocking_condition", "condition_owner",
    "FeatureCache", "GatedSkills", "StampedResults", "TickReport", "TreeExecutor", "TreeNodeInfo", "parse_tree",
    "STATUS_INVALID", "STATUS_RUNNING", "STATUS_SUCCESS", "STATUS_FAILURE",
    "STATE_NO_TREE", "STATE_RUNNING", "STATE_SUCCESS", "STATE_FAILURE",
]
