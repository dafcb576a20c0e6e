"""A picture of a Behavior Tree without Graphviz (matplotlib), executor statuses drawn on it.

:func:`plot_tree` draws one row per node in depth-first order (the ids of ``ExecutorStatus.nodes``),
indented by depth: controls as grey boxes (``*`` = with memory), ``RunAction`` leaves highlighted,
``FeatureInRange`` leaves coloured by the two objects of their feature (fill: ``a``, edge: ``b`` of
``d_<a>_<b>``). Given the executor's per-node statuses, each node is tagged RUNNING (white on
green), FAILURE (white on red; a condition with its live value) or SUCCESS. Matplotlib (Agg backend)
is imported here only; import this module only to draw (the ``make demo`` orchestrator, ``bt-learn
plot``, the learner node with ``write_plots``).

:func:`render_picture` writes the folder's ``tree.png`` (this picture) and ``tree.dot`` (py_trees' dot
text, for Graphviz users).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from bt_learner_ros.bt.behaviours import SkillState, build  # noqa: E402
from bt_learner_ros.bt.tree import Action, Condition, Node, from_xml  # noqa: E402
from bt_learner_ros.data.features import feature_objects  # noqa: E402

STATUS_RUNNING, STATUS_SUCCESS, STATUS_FAILURE = 1, 2, 3  # as bt_learner_msgs/NodeStatus
_STATUS_TEXT = {STATUS_RUNNING: "RUNNING", STATUS_SUCCESS: "SUCCESS", STATUS_FAILURE: "FAILURE"}
_STATUS_COLOUR = {STATUS_RUNNING: "#1a9641", STATUS_SUCCESS: "#4d4d4d", STATUS_FAILURE: "#d7191c"}


@dataclass
class DrawnNode:
    """One node of :func:`plot_tree`: ``index`` depth first (as ``ExecutorStatus.nodes``), its row
    (top = 0) and depth, its label, ``kind`` (control kind, ``FeatureInRange`` or ``RunAction``),
    the objects of a condition's feature, the box colours, and its status (0 = none drawn)."""

    index: int
    parent: int
    depth: int
    label: str
    kind: str
    objects: tuple[str, ...] = ()
    face: str = "white"
    edge: str = "black"
    status: int = 0


_CONTROL_TEXT = {"ReactiveSequence": "ReactiveSequence  →", "Sequence": "Sequence  →*",
                 "ReactiveFallback": "ReactiveFallback  ?", "Fallback": "Fallback  ?*"}


def tree_layout(tree: Node, statuses: Sequence[int] | None = None, messages: Sequence[str] | None = None,
                objects: Sequence[str] | None = None) -> tuple[list[DrawnNode], dict[str, tuple[str, str]]]:
    """The rows of :func:`plot_tree` and the colour of each object.

    Args:
        tree: the tree.
        statuses: per node, depth first, a ``NodeStatus.STATUS_*`` value (e.g. ``ExecutorStatus.nodes``).
        messages: per node, its feedback (the live value), shown after failing conditions.
        objects: the object names, to split feature names whose objects contain ``_``.

    Returns:
        The rows, depth first, and per object its colours ``(fill, edge)``: a condition on
        ``d_<a>_<b>`` is filled with a's fill colour and edged with b's edge colour (a darker shade).
    """
    nodes: list[DrawnNode] = []
    stack: list[tuple[Node, int, int]] = [(tree, 0, 0)]
    while stack:
        node, parent, depth = stack.pop()
        index = len(nodes)
        status = int(statuses[index]) if statuses is not None and index < len(statuses) else 0
        if isinstance(node, Condition):
            pair = feature_objects(node.feature, objects) or ()
            label = f"{node.feature} in [{node.min:.3f}, {node.max:.3f}]"
            if status == STATUS_FAILURE and messages is not None and index < len(messages) and messages[index]:
                label += f"   ({messages[index]})"
            drawn = DrawnNode(index, parent, depth, label, "FeatureInRange", tuple(pair))
        elif isinstance(node, Action):
            drawn = DrawnNode(index, parent, depth, node.action, "RunAction", face="#fdd835", edge="#8d6e00")
        else:
            drawn = DrawnNode(index, parent, depth, _CONTROL_TEXT[node.kind], node.kind, face="#eeeeee", edge="#9e9e9e")
            stack.extend((child, index, depth + 1) for child in reversed(node.children))
        drawn.status = status
        nodes.append(drawn)
    names = list(dict.fromkeys(o for n in nodes for o in n.objects))
    palette = plt.get_cmap("tab20")
    dark = {name: matplotlib.colors.to_hex(palette((2 * i) % 20)) for i, name in enumerate(names)}
    light = {name: matplotlib.colors.to_hex(palette((2 * i) % 20 + 1)) for i, name in enumerate(names)}
    for n in nodes:
        if n.kind == "FeatureInRange":
            n.face, n.edge = (light[n.objects[0]], dark[n.objects[1]]) if n.objects else ("white", "black")
    colours = {name: (light[name], dark[name]) for name in names}
    return nodes, colours


def plot_tree(tree: Node, path: Path | str, statuses: Sequence[int] | None = None,
              messages: Sequence[str] | None = None, title: str = "",
              objects: Sequence[str] | None = None) -> list[DrawnNode]:
    """A PNG of the tree (no Graphviz needed); see the module doc and :func:`tree_layout`.

    Returns:
        The drawn nodes (rows), depth first.
    """
    nodes, colours = tree_layout(tree, statuses, messages, objects)
    depth = max(n.depth for n in nodes)
    width = 3.0 + 0.35 * depth + 0.09 * max(len(n.label) for n in nodes)
    fig = plt.figure(figsize=(width, 1.6 + 0.26 * len(nodes)))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0 - 1.4 / fig.get_figheight()))
    ax.set_xlim(-0.5, depth + 0.5 + 0.11 * max(len(n.label) for n in nodes))
    ax.set_ylim(len(nodes) - 0.4, -0.6)
    ax.axis("off")
    for n in nodes:
        if n.index:
            ax.plot([nodes[n.parent].depth + 0.15, nodes[n.parent].depth + 0.15, n.depth], [n.parent + 0.3, n.index,
                                                                                           n.index],
                    color="#bdbdbd", lw=0.8, zorder=1)
        bold = n.kind == "RunAction" or n.status == STATUS_RUNNING
        lw = 2.2 if n.kind == "FeatureInRange" else 1.0
        text = ax.text(n.depth, n.index, n.label, va="center", ha="left", fontsize=8,
                       fontweight="bold" if bold else "normal", zorder=3,
                       bbox={"boxstyle": "round,pad=0.25", "facecolor": n.face, "edgecolor": n.edge, "linewidth": lw})
        if n.status == STATUS_SUCCESS:
            ax.annotate("SUCCESS", xy=(1.0, 0.5), xycoords=text, xytext=(6, 0), textcoords="offset points",
                        va="center", fontsize=7, color=_STATUS_COLOUR[STATUS_SUCCESS])
        elif n.status in _STATUS_TEXT:  # RUNNING, FAILURE: white on green / red, unlike any object colour
            ax.annotate(_STATUS_TEXT[n.status], xy=(1.0, 0.5), xycoords=text, xytext=(8, 0),
                        textcoords="offset points", va="center", fontsize=7, fontweight="bold", color="white",
                        bbox={"boxstyle": "square,pad=0.2", "facecolor": _STATUS_COLOUR[n.status], "linewidth": 0})
    legend = [Patch(facecolor=fill, edgecolor=edge, linewidth=2, label=name) for name, (fill, edge) in colours.items()]
    legend.append(Patch(facecolor="#fdd835", edgecolor="#8d6e00", label="RunAction"))
    legend.append(Patch(facecolor="#eeeeee", edgecolor="#9e9e9e", label="control (* = with memory)"))
    if statuses is not None:
        legend += [Patch(facecolor=_STATUS_COLOUR[s], label=f"{_STATUS_TEXT[s]} at the last tick")
                   for s in (STATUS_RUNNING, STATUS_FAILURE)]
    fig.legend(handles=legend, loc="upper center", ncol=min(6, len(legend)), fontsize=8,
               title="condition colour: object a (fill), object b (edge) of d_<a>_<b>", title_fontsize=8,
               bbox_to_anchor=(0.5, 1.0 - 0.35 / fig.get_figheight()))
    fig.suptitle(title or f"Behavior Tree ({len(nodes)} nodes)", fontsize=11, y=1.0 - 0.05 / fig.get_figheight(),
                 va="top")
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return nodes


def tree_picture(xml: str, path: Path | str, statuses: Sequence[int] | None = None,
                 messages: Sequence[str] | None = None, title: str = "") -> list[DrawnNode]:
    """:func:`plot_tree` of tree XML (for callers that hold the XML, e.g. the demo)."""
    return plot_tree(from_xml(xml), path, statuses, messages, title)


class _NoSkills:
    """A SkillRunner for drawing: nothing runs."""

    def start(self, action: str) -> None:
        """Nothing to start."""

    def poll(self, action: str) -> SkillState:
        return SkillState.RUNNING

    def cancel(self, action: str) -> None:
        """Nothing to cancel."""


def render_picture(tree: Node, out: Path, statuses: Sequence[int] | None = None,
                   messages: Sequence[str] | None = None) -> Path:
    """Draw ``tree`` into the folder ``out``: ``tree.png`` with matplotlib (:func:`plot_tree`, no Graphviz
    needed; with the executor's per-node ``statuses`` and ``messages`` when given) and ``tree.dot``
    (py_trees' Graphviz text).

    Returns:
        The path of ``tree.png``.
    """
    import py_trees.display  # opt-in: pydot

    out = Path(out)
    title = "the learned tree" + (", with the executor's last statuses" if statuses else "")
    path = out / "tree.png"
    plot_tree(tree, path, statuses or None, messages, title=title)
    root = build(tree, lambda _feature: math.nan, _NoSkills())
    (out / "tree.dot").write_text(py_trees.display.dot_tree(root).to_string())
    return path


__all__ = ["DrawnNode", "feature_objects", "plot_tree", "render_picture", "tree_layout", "tree_picture",
           "STATUS_RUNNING", "STATUS_SUCCESS", "STATUS_FAILURE"]
