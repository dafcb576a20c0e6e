"""The py_trees engine adapter: a tree model (or its XML) as a :class:`~bt_learner_ros.bt.engines.Ticker`.

The tree is built by :func:`bt_learner_ros.bt.behaviours.build` (the executor node's behaviours:
``FeatureInRange``, ``RunAction`` and py_trees composites), so a run here is a run of what the executor
node ticks, without its wall clock.
"""

from __future__ import annotations

from bt_learner_ros.bt.behaviours import FeatureSource, SkillRunner, build, halt
from bt_learner_ros.bt.tree import Node, from_xml


class PyTreesTicker:
    """``tree`` built in py_trees, its conditions reading ``features`` and its actions driving ``skills``.

    Args:
        tree: the tree model, or BT.CPP v4 XML of it (parsed with :func:`~bt_learner_ros.bt.tree.from_xml`).
        features: the live value of a feature, metres (NaN = unknown).
        skills: starts, polls and cancels the skills of ``RunAction`` leaves.

    Attributes:
        root: the py_trees root behaviour.
    """

    def __init__(self, tree: Node | str, features: FeatureSource, skills: SkillRunner) -> None:
        model = from_xml(tree) if isinstance(tree, str) else tree
        self.root = build(model, features, skills)

    def tick(self) -> str:
        """Tick the root once; ``SUCCESS``, ``FAILURE`` or ``RUNNING``."""
        self.root.tick_once()
        return str(self.root.status.name)

    def halt(self) -> None:
        """Stop every running node (running skills are cancelled)."""
        halt(self.root)
