"""The PPA layout (learning/tree_layout.py): runs of bare pre-conditions grouped into at most two blocks,
with the same ticks as the earliest-first nesting."""

from __future__ import annotations

import py_trees
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_learner_ros.bt import behaviours
from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.tree import Action, Condition, Control, Node, count_nodes
from bt_learner_ros.learning.plan_tree import PPA, Slot
from bt_learner_ros.learning.strips import ActionModel
from bt_learner_ros.learning.tree_layout import Layout, _runs, ppa_node

LAYOUT = Layout(split_transient=True, reactive_fallback=False)


def _slot(feature: str, stable: bool, achiever: str | None = None) -> Slot:
    expansion = None if achiever is None else [PPA(ActionModel(achiever), [])]
    return Slot(Condition(feature, 0.5, 1.5), stable, "Place", ("Place",), expansion)


def test_a_run_of_bare_preconditions_is_two_blocks_in_earliest_first_order_within_each():
    # t1 r1 t2 r2, none expanded: ReactiveSequence(r1, r2, Sequence(t1, t2, Place)), 2 controls instead of 4
    slots = [_slot("t1", False), _slot("r1", True), _slot("t2", False), _slot("r2", True)]
    tree = ppa_node(PPA(ActionModel("Place"), slots), LAYOUT)
    c = {s.condition.feature: s.condition for s in slots}
    assert tree == Control("ReactiveSequence", [c["r1"], c["r2"], Control("Sequence", [c["t1"], c["t2"],
                                                                                     Action("Place")])])
    assert count_nodes(tree) == 7
    assert count_nodes(_runs(slots, Action("Place"), LAYOUT)) == 9


def test_an_expanded_precondition_keeps_its_place_and_the_runs_around_it_join_it():
    # r1 t1 [e stable, achieved by Reach] t2 r2: with nothing before the first run and a stable e after it,
    # its transient block goes first and its stable block joins e; after e the stable block continues e's run
    slots = [_slot("r1", True), _slot("t1", False), _slot("e", True, "Reach"), _slot("t2", False),
             _slot("r2", True)]
    tree = ppa_node(PPA(ActionModel("Place"), slots), LAYOUT)
    c = {s.condition.feature: s.condition for s in slots}
    reach = Control("Fallback", [c["e"], Action("Reach")])
    assert tree == Control("Sequence", [c["t1"], Control("ReactiveSequence", [
        c["r1"], reach, c["r2"], Control("Sequence", [c["t2"], Action("Place")])])])


class _World:
    """Conditions read 1 (hold) or 0 per tick from a script; every skill runs for two polls, then succeeds."""

    def __init__(self, script: list[dict[str, int]]) -> None:
        self.script, self.tick = script, 0
        self.polls: dict[str, int] = {}
        self.log: list[tuple[int, str, str]] = []

    def feature(self, name: str) -> float:
        return float(self.script[self.tick % len(self.script)].get(name, 1))

    def start(self, action: str) -> None:
        self.polls[action] = 0
        self.log.append((self.tick, "start", action))

    def poll(self, action: str) -> SkillState:
        self.polls[action] = self.polls.get(action, 0) + 1
        return SkillState.SUCCEEDED if self.polls[action] > 2 else SkillState.RUNNING

    def cancel(self, action: str) -> None:
        self.log.append((self.tick, "cancel", action))


def _ticks(tree: Node, script: list[dict[str, int]], n: int) -> list[object]:
    world = _World(script)
    root = behaviours.build(tree, world.feature, world)
    statuses = []
    for world.tick in range(n):
        root.tick_once()
        statuses.append(root.status)
        if root.status != py_trees.common.Status.RUNNING:
            behaviours.halt(root)
    return [statuses, world.log]


@settings(max_examples=60, deadline=None)
@given(kinds=st.lists(st.sampled_from(["r", "t", "R", "T"]), min_size=1, max_size=7),
       script=st.lists(st.dictionaries(st.sampled_from([f"c{i}" for i in range(7)]), st.integers(0, 1)),
                       min_size=1, max_size=6))
def test_the_grouped_layout_ticks_exactly_as_the_earliest_first_nesting(kinds, script):
    # r/t: a bare stable/transient pre-condition; R/T: one expanded with its achiever (Reach<i>)
    slots = [_slot(f"c{i}", k.lower() == "r", f"Reach{i}" if k.isupper() else None) for i, k in enumerate(kinds)]
    grouped = ppa_node(PPA(ActionModel("Place"), slots), LAYOUT)
    nested = _runs(slots, Action("Place"), LAYOUT)
    assert count_nodes(grouped) <= count_nodes(nested)
    assert _ticks(grouped, script, 24) == _ticks(nested, script, 24)
