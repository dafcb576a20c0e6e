"""Build a tree of the model (:mod:`bt_learner_ros.bt.tree`) as a py_trees tree that can be ticked.

Control nodes map to py_trees composites: ``ReactiveSequence`` -> ``Sequence(memory=False)``,
``ReactiveFallback`` -> ``Selector(memory=False)``, ``Sequence`` -> ``Sequence(memory=True)``,
``Fallback`` -> ``Selector(memory=True)``. The two leaves read the world through two small
interfaces, so that the same tree runs against the simulated world (directly) and against the robot
(the executor node, over ROS actions):

- a *feature source*: ``Callable[[str], float]``, the latest value of a feature, NaN when unknown;
- a :class:`SkillRunner`: starts, polls and cancels the skill of a demonstrated action.

py_trees is imported only here, so importing the rest of the core does not pull it in.
"""

from __future__ import annotations

import enum
import math
from typing import Callable, Iterator, Protocol

import py_trees

from bt_learner_ros.bt.tree import Action, Condition, Control, Node
from bt_learner_ros.errors import InvalidTreeError

FeatureSource = Callable[[str], float]
_SUCCESS, _FAILURE = py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE


class SkillState(enum.Enum):
    """What a skill reports when polled."""

    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


class SkillRunner(Protocol):
    """Runs the robot skills behind ``RunAction`` leaves. ``poll`` and ``start`` never block."""

    def start(self, action: str) -> None:
        """Start the skill of ``action`` (a new goal)."""

    def poll(self, action: str) -> SkillState:
        """The state of the skill of ``action`` started last."""

    def cancel(self, action: str) -> None:
        """Stop the skill of ``action``: the tree halted it (reactivity) or was torn down."""


class FeatureInRange(py_trees.behaviour.Behaviour):
    """``FeatureInRange``: SUCCESS iff the feature's live value lies in ``[min, max]``."""

    def __init__(self, condition: Condition, features: FeatureSource) -> None:
        self.value: float | None = None  # the value read at the last tick (None: not ticked yet)
        super().__init__(name=condition.name or f"{condition.feature} in [{condition.min:.3g}, {condition.max:.3g}]")
        self.condition = condition
        self.features = features

    @property
    def feedback_message(self) -> str:  # type: ignore[override]
        """``"<feature> = <value>"`` or ``"<feature> unknown"``, formatted only when asked for (snapshots)."""
        if self.value is None:
            return ""
        if math.isnan(self.value):
            return f"{self.condition.feature} unknown"
        return f"{self.condition.feature} = {self.value:.4g}"

    @feedback_message.setter
    def feedback_message(self, _message: str) -> None:
        pass  # py_trees resets it in __init__; the message is derived from the value

    def update(self) -> py_trees.common.Status:
        value = self.value = self.features(self.condition.feature)
        if not math.isnan(value) and self.condition.holds(value):
            return _SUCCESS
        return _FAILURE

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        """``Behaviour.tick`` for a leaf that never runs: the same status transitions (update, then stop
        with the new status), without the per-tick debug-string formatting of the base class -- most of
        the cost of ticking a large tree, whose nodes are mostly conditions."""
        status = self.update()
        if status is not self.status:
            self.terminate(status)
        self.status = status
        yield self

    def stop(self, new_status: py_trees.common.Status) -> None:
        """``Behaviour.stop`` (a parent halting this leaf) without its debug-string formatting."""
        self.terminate(new_status)
        self.status = new_status


class RunAction(py_trees.behaviour.Behaviour):
    """``RunAction``: starts the skill on first tick, polls it after, cancels it when halted.

    A tree may hold several leaves of one action (backchaining puts an achiever under every condition it
    achieves), and the robot has one skill of each: when a reactive parent switches from one leaf of an
    action to another, the new leaf starts the skill (a new goal, which replaces the running one) in the
    tick before the parent halts the old leaf. ``owners`` (shared by the leaves of one tree) records which
    leaf started each action's goal last, so that halting a leaf cancels only a goal it started itself;
    without it the old leaf's halt cancelled the new leaf's goal, the new leaf failed, and its fallback
    went on to another achiever while the right one had only changed hands.
    """

    def __init__(self, action: Action, skills: SkillRunner, owners: dict[str, RunAction] | None = None) -> None:
        super().__init__(name=action.name or action.action)
        self.action = action
        self.skills = skills
        self.owners: dict[str, RunAction] = {} if owners is None else owners
        self._started = False

    def initialise(self) -> None:
        self.skills.start(self.action.action)
        self.owners[self.action.action] = self
        self._started = True

    def update(self) -> py_trees.common.Status:
        state = self.skills.poll(self.action.action)
        self.feedback_message = f"{self.action.action}: {state.value}"
        if state is SkillState.RUNNING:
            return py_trees.common.Status.RUNNING
        self._release()
        return py_trees.common.Status.SUCCESS if state is SkillState.SUCCEEDED else py_trees.common.Status.FAILURE

    def terminate(self, new_status: py_trees.common.Status) -> None:
        if new_status == py_trees.common.Status.INVALID and self._started:
            if self.owners.get(self.action.action) is self:  # else another leaf has started this skill since
                self.skills.cancel(self.action.action)
            self.feedback_message = f"{self.action.action}: cancelled"
        self._release()

    def _release(self) -> None:
        self._started = False
        if self.owners.get(self.action.action) is self:
            del self.owners[self.action.action]


_COMPOSITES: dict[str, tuple[type, bool]] = {
    "ReactiveSequence": (py_trees.composites.Sequence, False),
    "ReactiveFallback": (py_trees.composites.Selector, False),
    "Sequence": (py_trees.composites.Sequence, True),
    "Fallback": (py_trees.composites.Selector, True),
}


def build(node: Node, features: FeatureSource, skills: SkillRunner,
          owners: dict[str, RunAction] | None = None) -> py_trees.behaviour.Behaviour:
    """The py_trees behaviour tree for ``node``; each behaviour keeps its model node as ``.model``.
    ``owners``: which ``RunAction`` leaf started each action's skill last (:class:`RunAction`; one per tree,
    made here when None)."""
    behaviour: py_trees.behaviour.Behaviour
    owners = {} if owners is None else owners
    if isinstance(node, Condition):
        behaviour = FeatureInRange(node, features)
    elif isinstance(node, Action):
        behaviour = RunAction(node, skills, owners)
    elif isinstance(node, Control):
        composite, memory = _COMPOSITES[node.kind]
        children = [build(child, features, skills, owners) for child in node.children]
        behaviour = composite(name=node.name or node.kind, memory=memory, children=children)
    else:
        raise InvalidTreeError(f"not a tree node: {node!r}")
    behaviour.model = node  # type: ignore[attr-defined]
    return behaviour


def halt(root: py_trees.behaviour.Behaviour) -> None:
    """Stop every running node (running skills are cancelled), e.g. before swapping the tree."""
    if root.status != py_trees.common.Status.INVALID:
        root.stop(py_trees.common.Status.INVALID)
