"""The Behavior Tree model and its BehaviorTree.CPP v4 XML form (the tree XML contract).

A tree is made of three kinds of node:

- :class:`Condition` -- the ``FeatureInRange`` leaf: SUCCESS iff the live value of ``feature`` lies in
  ``[min, max]`` (metres for distance features), FAILURE otherwise (and when the value is unknown);
- :class:`Action` -- the ``RunAction`` leaf: runs the demonstrated action ``action`` as a robot skill;
- :class:`Control` -- ``ReactiveSequence``, ``ReactiveFallback``, ``Sequence`` or ``Fallback``.

The reactive controls re-tick every child from the first on each tick (a failed condition halts a
running action); the plain ones remember the running child (BehaviorTree.CPP v4 semantics).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Iterator, Literal, Union

from bt_learner_ros.errors import InvalidTreeError

ControlKind = Literal["ReactiveSequence", "ReactiveFallback", "Sequence", "Fallback"]
CONTROL_KINDS: tuple[str, ...] = ("ReactiveSequence", "ReactiveFallback", "Sequence", "Fallback")
CONDITION_TAG = "FeatureInRange"
ACTION_TAG = "RunAction"
MAIN_TREE_ID = "MainTree"


@dataclass(frozen=True)
class Condition:
    """``FeatureInRange``: SUCCESS iff ``min <= value(feature) <= max``."""

    feature: str
    min: float
    max: float
    name: str = ""

    def holds(self, value: float) -> bool:
        """True iff ``value`` is known (not NaN) and lies in ``[min, max]``."""
        return not math.isnan(value) and self.min <= value <= self.max


@dataclass(frozen=True)
class Action:
    """``RunAction``: runs the demonstrated action ``action`` (e.g. ``Grasp-Trash``)."""

    action: str
    name: str = ""


@dataclass
class Control:
    """A control node with its children, ticked left to right."""

    kind: ControlKind
    children: list["Node"] = field(default_factory=list)
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in CONTROL_KINDS:
            raise InvalidTreeError(f"unknown control node {self.kind!r}; expected one of {CONTROL_KINDS}")


Node = Union[Condition, Action, Control]


def iter_nodes(node: Node) -> Iterator[Node]:
    """Every node of the tree, depth first, parents before children."""
    stack: list[Node] = [node]
    while stack:
        current = stack.pop()
        yield current
        if isinstance(current, Control):
            stack.extend(reversed(current.children))


def count_nodes(node: Node) -> int:
    """Number of nodes, controls and leaves alike: the paper's N_nbt."""
    return sum(1 for _ in iter_nodes(node))


def validate(node: Node) -> None:
    """Raise :class:`InvalidTreeError` unless ``node`` is a well-formed tree of the contract."""
    for current in iter_nodes(node):
        if isinstance(current, Control):
            if not current.children:
                raise InvalidTreeError(f"control node {current.kind} {current.name!r} has no children")
        elif isinstance(current, Condition):
            if not current.feature:
                raise InvalidTreeError("FeatureInRange without a feature")
            if math.isnan(current.min) or math.isnan(current.max) or current.min > current.max:
                raise InvalidTreeError(
                    f"FeatureInRange {current.feature!r}: expected min <= max, got [{current.min}, {current.max}]"
                )
        elif isinstance(current, Action):
            if not current.action:
                raise InvalidTreeError("RunAction without an action")
        else:
            raise InvalidTreeError(f"not a tree node: {current!r}")


def _format_float(value: float) -> str:
    return repr(float(value))


def _to_element(node: Node) -> ET.Element:
    if isinstance(node, Condition):
        attrs = {"feature": node.feature, "min": _format_float(node.min), "max": _format_float(node.max)}
        element = ET.Element(CONDITION_TAG, attrs)
    elif isinstance(node, Action):
        element = ET.Element(ACTION_TAG, {"action": node.action})
    else:
        element = ET.Element(node.kind)
        for child in node.children:
            element.append(_to_element(child))
    if node.name:
        element.set("name", node.name)
    return element


def _nodes_model() -> ET.Element:
    model = ET.Element("TreeNodesModel")
    condition = ET.SubElement(model, "Condition", {"ID": CONDITION_TAG})
    for port, port_type, description in (
        ("feature", "std::string", "feature name, e.g. d_hand_trash"),
        ("min", "double", "lower bound of the range (metres for distances)"),
        ("max", "double", "upper bound of the range (metres for distances)"),
    ):
        ET.SubElement(condition, "input_port", {"name": port, "type": port_type}).text = description
    action = ET.SubElement(model, "Action", {"ID": ACTION_TAG})
    ET.SubElement(action, "input_port", {"name": "action", "type": "std::string"}).text = (
        "demonstrated action label, e.g. Grasp-Trash"
    )
    return model


def to_xml(node: Node, tree_id: str = MAIN_TREE_ID) -> str:
    """The tree as BehaviorTree.CPP v4 XML with a ``TreeNodesModel`` (loads in BT.CPP and Groot2)."""
    validate(node)
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree_id})
    behavior_tree = ET.SubElement(root, "BehaviorTree", {"ID": tree_id})
    behavior_tree.append(_to_element(node))
    root.append(_nodes_model())
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _from_element(element: ET.Element) -> Node:
    tag = element.tag
    name = element.get("name", "")
    if tag == CONDITION_TAG:
        feature = element.get("feature")
        if feature is None or element.get("min") is None or element.get("max") is None:
            raise InvalidTreeError(f"{CONDITION_TAG} needs feature, min and max; got {dict(element.attrib)}")
        try:
            low, high = float(element.get("min", "")), float(element.get("max", ""))
        except ValueError as err:
            raise InvalidTreeError(f"{CONDITION_TAG} {feature!r}: min/max are not numbers ({err})") from err
        if len(element):
            raise InvalidTreeError(f"{CONDITION_TAG} {feature!r} must be a leaf")
        return Condition(feature, low, high, name)
    if tag == ACTION_TAG:
        action = element.get("action")
        if not action:
            raise InvalidTreeError(f"{ACTION_TAG} needs an action attribute; got {dict(element.attrib)}")
        if len(element):
            raise InvalidTreeError(f"{ACTION_TAG} {action!r} must be a leaf")
        return Action(action, name)
    if tag in CONTROL_KINDS:
        return Control(tag, [_from_element(child) for child in element], name)  # type: ignore[arg-type]
    raise InvalidTreeError(
        f"unknown node <{tag}>; expected {CONDITION_TAG}, {ACTION_TAG} or one of {', '.join(CONTROL_KINDS)}"
    )


def from_xml(text: str) -> Node:
    """Parse tree XML of the contract; raise :class:`InvalidTreeError` saying what is wrong."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise InvalidTreeError(f"tree XML does not parse: {err}") from err
    if root.tag != "root":
        raise InvalidTreeError(f"expected <root> element, got <{root.tag}>")
    if root.get("BTCPP_format") != "4":
        raise InvalidTreeError(f"expected BTCPP_format=\"4\", got {root.get('BTCPP_format')!r}")
    trees = {bt.get("ID", ""): bt for bt in root.findall("BehaviorTree")}
    if not trees:
        raise InvalidTreeError("tree XML has no <BehaviorTree>")
    main_id = root.get("main_tree_to_execute") or next(iter(trees))
    if main_id not in trees:
        raise InvalidTreeError(f"main_tree_to_execute={main_id!r} names no <BehaviorTree>; have {sorted(trees)}")
    children = list(trees[main_id])
    if len(children) != 1:
        raise InvalidTreeError(f"<BehaviorTree ID={main_id!r}> must have exactly one root node, got {len(children)}")
    node = _from_element(children[0])
    validate(node)
    return node


def render_ascii(node: Node, statuses: dict[int, str] | None = None) -> str:
    """An indented text picture of the tree; ``statuses`` maps ``id(node)`` to a status mark."""
    lines: list[str] = []

    def visit(current: Node, depth: int) -> None:
        mark = f" [{statuses[id(current)]}]" if statuses and id(current) in statuses else ""
        if isinstance(current, Condition):
            label = f"{CONDITION_TAG} {current.feature} in [{current.min:.4g}, {current.max:.4g}]"
        elif isinstance(current, Action):
            label = f"{ACTION_TAG} {current.action}"
        else:
            label = current.kind + (f" ({current.name})" if current.name else "")
        lines.append("  " * depth + label + mark)
        if isinstance(current, Control):
            for child in current.children:
                visit(child, depth + 1)

    visit(node, 0)
    return "\n".join(lines)
