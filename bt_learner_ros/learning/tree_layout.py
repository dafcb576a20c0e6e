"""From the planned slots and PPAs (:mod:`.plan_tree`) to the tree of control nodes and leaves.

Reactivity without oscillation. A pre-condition is re-checked every tick (ReactiveSequence) so that
the tree reacts to real changes of the world -- except a pre-condition that the action's own motion
invalidates (in the demonstrations its feature leaves the pre-condition range while the action runs,
e.g. the height of a cube that is being placed). Re-checking such a condition would halt the action
halfway and re-run the achiever of the condition, then the action again, for ever. Those
*transient* pre-conditions are checked once before the action starts, in a memory ``Sequence``
(which a halt from above resets, so they are checked again on the next attempt). The
pre-conditions of an action are ordered by when they became true before the action in the
demonstrations, earliest first, and laid out as nested ReactiveSequence / Sequence runs in that
order, e.g. ``ReactiveSequence(r1, Sequence(t1, ReactiveSequence(r2, RunAction(a))))``: each
condition is re-checked (or not) only while conditions and actions established after it run.

Within a run of bare pre-conditions (none with an achiever between them) the order is free: a bare
condition runs nothing, so while a later child runs, a ReactiveSequence ancestor re-checks exactly the
stable conditions before it and a memory Sequence skips exactly the transient ones, whatever their order
among themselves; on the first pass every one is checked and the first that fails fails the PPA either
way. Such a run is therefore laid out as at most two blocks, stable and transient, in the order that
continues the run before it (and ends as the run after it begins): ``t1 r1 t2 r2 a`` becomes
``ReactiveSequence(r1, r2, Sequence(t1, t2, a))``, two control nodes instead of four, with the same ticks
(``test/learning/test_tree_layout.py`` ticks both layouts side by side).

An expanded condition becomes ``Fallback(c, PPA(a_1), PPA(a_2), ...)`` (``ReactiveFallback`` on
request); conditions of one PPA that share an achiever (:mod:`.recovery`) are checked together,
``Fallback(Sequence(c1, c2), PPA(a))``; several goal conditions are a ``ReactiveSequence``. An action
with a retry (:mod:`.retries`) is ``Fallback(RunAction(a), Sequence(RunAction(b), RunAction(a)))``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

from bt_learner_ros.bt.tree import Action, Control, Node
from bt_learner_ros.learning.plan_tree import PPA, Slot
from bt_learner_ros.learning.retries import retry_leaf


@dataclass(frozen=True)
class Layout:
    """How slots become nodes.

    Attributes:
        split_transient: transient pre-conditions in a memory ``Sequence`` (``False``: every
            pre-condition re-checked every tick, the naive layout).
        reactive_fallback: an expanded condition is a ``ReactiveFallback`` (default ``Fallback``).
        retries: action -> the enabler its leaves retry through (:mod:`.retries`); default none.
    """

    split_transient: bool
    reactive_fallback: bool
    retries: Mapping[str, str] = field(default_factory=dict)


def slot_node(slot: Slot, layout: Layout) -> Node:
    """A bare condition, or ``Fallback(check, PPA(a_1), ...)`` for an expanded one."""
    if slot.expansion is None:
        return slot.condition
    kind = "ReactiveFallback" if layout.reactive_fallback else "Fallback"
    check: Node = Control("Sequence", [slot.condition, *slot.also]) if slot.also else slot.condition
    return Control(kind, [check, *(ppa_node(p, layout) for p in slot.expansion)])


def ppa_node(ppa: PPA, layout: Layout) -> Node:
    """``PPA(a)``: the pre-conditions in runs (module doc), then ``RunAction(a)`` (with its retry, if any)."""
    action = ppa.model.action
    leaf = retry_leaf(Action(action), layout.retries[action]) if action in layout.retries else Action(action)
    return _chain(ppa.slots, leaf, layout)


def _reactive(slot: Slot, layout: Layout) -> bool:
    """Whether ``slot`` is re-checked every tick (stable, or every pre-condition without the split)."""
    return slot.stable or not layout.split_transient


def grouped(slots: Sequence[Slot], layout: Layout) -> list[Slot]:
    """``slots`` with each run of bare ones in at most two blocks, stable and transient (module doc).

    Expanded slots keep their places; within a block the earliest-first order is kept. A block of the
    kind of the slot before the run goes first; with no slot before it, the block of the kind of the
    expanded slot after it goes last.
    """
    out: list[Slot] = []
    i = 0
    while i < len(slots):
        if slots[i].expansion is not None:
            out.append(slots[i])
            i += 1
            continue
        j = i
        while j < len(slots) and slots[j].expansion is None:
            j += 1
        run = slots[i:j]
        stable = [s for s in run if _reactive(s, layout)]
        transient = [s for s in run if not _reactive(s, layout)]
        if out:
            stable_first = _reactive(out[-1], layout)
        else:
            stable_first = j == len(slots) or not _reactive(slots[j], layout)
        out += stable + transient if stable_first else transient + stable
        i = j
    return out


def _chain(slots: Sequence[Slot], action: Node, layout: Layout) -> Node:
    """Nested runs: ReactiveSequence for stable pre-conditions, Sequence (memory) for transient ones."""
    return _runs(grouped(slots, layout), action, layout)


def _runs(slots: Sequence[Slot], action: Node, layout: Layout) -> Node:
    """The runs of ``slots`` in their order, each nesting the rest and finally ``action``."""
    if not slots:
        return action
    reactive = _reactive(slots[0], layout)
    end = 1
    while end < len(slots) and _reactive(slots[end], layout) == reactive:
        end += 1
    children = [slot_node(s, layout) for s in slots[:end]]
    children.append(_runs(slots[end:], action, layout))
    return Control("ReactiveSequence" if reactive else "Sequence", children)


def to_node(goal_slots: Sequence[Slot], layout: Layout) -> Node:
    """The whole tree: the goal slots, one node or a ``ReactiveSequence`` of them."""
    nodes = [slot_node(s, layout) for s in goal_slots]
    return nodes[0] if len(nodes) == 1 else Control("ReactiveSequence", nodes)
