"""The BehaviorTree.CPP engine adapter: BT.CPP v4 XML run by BehaviorTree.CPP through ``behaviortreepy``.

``behaviortreepy`` (a run dependency of ``bt-learn evaluate`` and ``bt-learn run --engine btcpp``) is
imported only when a :class:`BtcppTicker` is made; without it :func:`import_behaviortreepy` raises
:class:`~bt_learner_ros.errors.EngineError` with one line naming the package to install.

behaviortreepy cannot declare input ports for simple nodes, so each ``FeatureInRange`` leaf is
registered under an ID of its own (``Condition_<k>``, ``k`` its number in document order) reading its
feature from the feature source, and each ``RunAction`` as ``Action_<label>`` (a stateful action
driving the skill runner). The control structure is the exported one, untouched: what runs is what a
BehaviorTree.CPP user loads.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from types import ModuleType

from bt_learner_ros.bt.behaviours import FeatureSource, SkillRunner, SkillState
from bt_learner_ros.bt.tree import ACTION_TAG, CONDITION_TAG, Condition, Node, from_xml, to_xml
from bt_learner_ros.errors import EngineError

BEHAVIORTREEPY_REQUIREMENT = "behaviortreepy==0.1.4"
"""The package of this engine, pinned as in requirements.txt."""
MISSING_BEHAVIORTREEPY = ("BehaviorTree.CPP engine needs the behaviortreepy package: "
                          f"pip install {BEHAVIORTREEPY_REQUIREMENT}")
"""The one line of the :class:`EngineError` raised without it."""


def import_behaviortreepy() -> ModuleType:
    """The ``behaviortreepy`` module; :class:`EngineError` (one line, what to install) when it cannot be imported."""
    try:
        import behaviortreepy
    except ImportError as err:
        raise EngineError(MISSING_BEHAVIORTREEPY) from err
    return behaviortreepy


class BtcppTicker:
    """``tree`` loaded in BehaviorTree.CPP, its conditions reading ``features``, its actions driving ``skills``.

    ``RunAction``: ``onStart`` starts the skill and polls it at once (a skill that fails at start fails
    in that tick, as the py_trees ``RunAction`` does), ``onRunning`` polls it, ``onHalted`` cancels it if
    that leaf started the running goal (``owners``: the uid of the leaf that started each action last; see
    :class:`~bt_learner_ros.bt.behaviours.RunAction` for why).

    Args:
        tree: BT.CPP v4 XML, or a tree model (exported with :func:`~bt_learner_ros.bt.tree.to_xml`).
        features: the live value of a feature, metres (NaN = unknown).
        skills: starts, polls and cancels the skills of ``RunAction`` leaves.

    Attributes:
        conditions: the tree's conditions in document order (``Condition_<k>`` is ``conditions[k]``).

    Raises:
        EngineError: behaviortreepy is not installed.
        InvalidTreeError: XML that is not a tree of the contract.
    """

    def __init__(self, tree: Node | str, features: FeatureSource, skills: SkillRunner) -> None:
        bt = import_behaviortreepy()
        if isinstance(tree, str):
            from_xml(tree)  # validates: an invalid tree fails with the contract's InvalidTreeError
            xml_text = tree
        else:
            xml_text = to_xml(tree)
        self._bt = bt
        self._status = {bt.NodeStatus.SUCCESS: "SUCCESS", bt.NodeStatus.FAILURE: "FAILURE",
                        bt.NodeStatus.RUNNING: "RUNNING"}
        self.conditions: list[Condition] = []
        root = ET.fromstring(xml_text)
        model = root.find("TreeNodesModel")
        if model is not None:
            root.remove(model)
        factory = bt.BehaviorTreeFactory()
        registered: set[str] = set()
        self.owners: dict[str, int] = {}
        for element in root.iter():
            if element.tag == CONDITION_TAG:
                self._register_condition(factory, element, features)
            elif element.tag == ACTION_TAG:
                self._register_action(factory, element, skills, registered)
        self.tree = factory.create_tree_from_text(ET.tostring(root, encoding="unicode"))

    def _register_condition(self, factory: object, element: ET.Element, features: FeatureSource) -> None:
        bt = self._bt
        condition = Condition(element.get("feature", ""), float(element.get("min", "nan")),
                              float(element.get("max", "nan")))
        element.tag = f"Condition_{len(self.conditions)}"
        element.attrib.clear()
        self.conditions.append(condition)

        def check(node: object, condition: Condition = condition) -> object:
            ok = condition.holds(features(condition.feature))
            return bt.NodeStatus.SUCCESS if ok else bt.NodeStatus.FAILURE

        factory.register_simple_condition(element.tag, check)  # type: ignore[attr-defined]

    def _register_action(self, factory: object, element: ET.Element, skills: SkillRunner,
                         registered: set[str]) -> None:
        bt = self._bt
        label = element.get("action", "")
        element.tag = f"Action_{''.join(c if c.isalnum() else '_' for c in label)}"
        element.attrib.clear()
        if element.tag in registered:
            return
        registered.add(element.tag)

        owners = self.owners

        def on_start(node: object, label: str = label) -> object:
            skills.start(label)
            owners[label] = node.uid()  # type: ignore[attr-defined]
            return on_running(node, label)

        def on_running(node: object, label: str = label) -> object:
            state = skills.poll(label)
            if state is SkillState.RUNNING:
                return bt.NodeStatus.RUNNING
            if owners.get(label) == node.uid():  # type: ignore[attr-defined]
                del owners[label]
            return bt.NodeStatus.SUCCESS if state is SkillState.SUCCEEDED else bt.NodeStatus.FAILURE

        def on_halted(node: object, label: str = label) -> None:
            if owners.get(label) == node.uid():  # type: ignore[attr-defined]  # else another leaf started it since
                del owners[label]
                skills.cancel(label)

        factory.register_simple_stateful_action(element.tag, on_start, on_running, on_halted)  # type: ignore[attr-defined]

    def tick(self) -> str:
        """Tick the root exactly once; ``SUCCESS``, ``FAILURE`` or ``RUNNING``."""
        return self._status.get(self.tree.tick_exactly_once(), "FAILURE")

    def halt(self) -> None:
        """Halt the tree (running skills are cancelled)."""
        self.tree.halt_tree()
