"""Pictures of a tree: a PNG through Graphviz when its ``dot`` is installed, else the ``.dot`` text.

Opt-in: only the ``make demo`` orchestrator imports this module (it pulls in py_trees' display code and
pydot); the rest of the core never does.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

from bt_learner_ros.bt.behaviours import SkillState, build
from bt_learner_ros.bt.tree import Node


class _NoSkills:
    """A SkillRunner for drawing: nothing runs."""

    def start(self, action: str) -> None:
        """Nothing to start."""

    def poll(self, action: str) -> SkillState:
        return SkillState.RUNNING

    def cancel(self, action: str) -> None:
        """Nothing to cancel."""


def render_picture(tree: Node, out: Path) -> Path:
    """Draw ``tree`` into the folder ``out``: ``tree.png`` when Graphviz's ``dot`` exists, else ``tree.dot``.

    Returns:
        The path of the file written.
    """
    import py_trees.display  # opt-in: pydot

    root = build(tree, lambda _feature: math.nan, _NoSkills())
    if shutil.which("dot") is not None:
        names = py_trees.display.render_dot_tree(root, name="tree", target_directory=str(out),
                                                 with_blackboard_variables=False)
        if names and "png" in names:
            return Path(names["png"])
    dot = Path(out) / "tree.dot"
    dot.write_text(py_trees.display.dot_tree(root).to_string())
    return dot
