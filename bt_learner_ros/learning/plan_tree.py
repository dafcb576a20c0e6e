"""The tree under construction by backchaining, and its run in the STRIPS model (:mod:`.strips`).

A :class:`Slot` is a condition of the tree (a goal condition or a pre-condition of an action): a bare
leaf until it is expanded into the PPAs (:class:`PPA`, *postcondition-precondition-action*) of its
achievers. :func:`tick_slot` ticks a slot against a :class:`ModelRun`'s state as the reactive tree
would tick it from the root (every action completes in one tick) and records the first bare
condition that fails, which the planner expands next. :func:`ppa_size` is how many nodes a PPA
adds in the unit of the node bounds; :func:`checked` lists which learned conditions the tree checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.learning.strips import ActionModel, holds, well_inside


@dataclass(eq=False)
class Slot:
    """A condition in the tree under construction; ``expansion`` is None while it is a bare leaf."""

    condition: Condition
    stable: bool
    owner: str | None  # the action whose pre-condition this is; None for a goal condition
    path: tuple[str, ...]  # the actions whose PPA encloses this slot, outermost first
    expansion: list["PPA"] | None = None
    also: list[Condition] = field(default_factory=list)  # more conditions the same expansion achieves
    alternatives: list[list[ActionModel]] = field(default_factory=list)  # other achievers, when these cycle

    @property
    def excluded(self) -> tuple[str, ...]:
        """The actions that cannot achieve this slot: those already being expanded on its branch and
        the action that needs it."""
        return self.path + ((self.owner,) if self.owner is not None else ())


@dataclass(eq=False)
class PPA:
    """``PPA(a)``: the pre-conditions of ``model`` (as slots, in check order), then ``RunAction(a)``."""

    model: ActionModel
    slots: list[Slot]


InTree = Callable[[Condition, "str | None"], bool]
"""``in_tree(condition, owner)``: False for a scene condition, left out of the tree (:mod:`.backchain`)."""


def make_ppa(model: ActionModel, path: tuple[str, ...], in_tree: InTree) -> PPA:
    """The PPA of ``model`` under a slot on branch ``path``: its pre-conditions that belong in the tree,
    earliest established first, as bare slots on branch ``path + (model.action,)``."""
    pres = sorted((p for p in model.pre if in_tree(p.condition, model.action)), key=lambda p: p.order)
    inner = path + (model.action,)
    return PPA(model, [Slot(p.condition, p.stable, model.action, inner) for p in pres])


Trail = tuple[tuple[list[Slot], Slot], ...]
"""Where a slot sits in the tree: ``(siblings, slot)`` from the goal down, ``siblings`` being the list
that holds ``slot`` (the goal slots or a PPA's slots)."""


@dataclass
class ModelRun:
    """One run of the tree in the model, from the initial state.

    Attributes:
        state: feature -> value, updated as actions run.
        setter: feature -> the action that last set it.
        executed: the actions run, in order.
        failed: the first bare condition that failed (the one to expand next).
        conflicts: ``(action, condition, value)``: ``action`` was run to achieve ``condition`` and
            left its feature at ``value``, outside the range.
        failed_trail: where ``failed`` sits (its own entry last).
        set_at: feature -> where the PPA of the action that last set it sits (the slot it achieves last).
        trail: where the tick is now (:func:`tick_slots`).
        held_by: a bare slot found holding -> the action that had last set its feature then (absent: it
            held in the initial state), for :mod:`.goal_guards`.
        margin: how far inside its range a value an action set must lie to hold (:func:`holds_in_model`).
        effect_of: feature -> the action that last set it as one of its post-conditions (absent when the last
            action to set it only moved it as a side effect, or none did).
        confirmed: ``(action, feature)`` of every condition ticked and found holding on a value that ``action``
            left ``feature`` at by its post-condition: the tree checks that post-condition of ``action`` there.
    """

    state: dict[str, float]
    setter: dict[str, str] = field(default_factory=dict)
    executed: list[str] = field(default_factory=list)
    failed: Slot | None = None
    conflicts: list[tuple[str, Condition, float]] = field(default_factory=list)
    failed_trail: Trail = ()
    set_at: dict[str, Trail] = field(default_factory=dict)
    trail: list[tuple[list[Slot], Slot]] = field(default_factory=list)
    held_by: dict[Slot, str] = field(default_factory=dict)
    margin: float = 0.0
    effect_of: dict[str, str] = field(default_factory=dict)
    confirmed: set[tuple[str, str]] = field(default_factory=set)


def tick_slots(slots: list[Slot], run: ModelRun) -> bool:
    """Tick ``slots`` in order, as a sequence does; True = every one holds (or was achieved)."""
    for slot in slots:
        run.trail.append((slots, slot))
        held = tick_slot(slot, run)
        run.trail.pop()
        if not held:
            return False
    return True


def holds_in_model(slot: Slot, run: ModelRun) -> bool:
    """Whether ``slot``'s condition holds in the model's state. A bare condition on a feature an action set holds only
    when the value lies inside its range by at least ``run.margin`` (the noise margin,
    :data:`~bt_learner_ros.learning.config.DEFAULT_MARGIN`; 0 in the paper's columns): that value is a
    prediction, the mean of where the demonstrations' instances of the action ended, and one on the edge falls
    either side of it when a robot's skill ends a few millimetres elsewhere or the camera reads it with its
    noise -- then the condition fails at run time, and nothing in the tree makes it true. Taken as failing, it
    is expanded like any other: the reach that ends 4 mm inside "held" (the hand 7.4 cm from the trash, "held"
    up to 7.8 cm, where the grasp starts from 7.5 cm) no longer stands for the grasp, which ends at 4.2 cm
    (leaving one demonstration out, trash descend seed 21: the tree ran the reach again during the person's
    grasp, and a robot whose reach stopped at 8 cm would have reached for ever; replay agreement of the grasp
    0.88 -> 0.92, executions unchanged on the three tasks in both styles). A value the initial state gives, or
    one an expanded condition checks, holds by its range alone, as the scene conditions are judged."""
    if not holds(slot.condition, run.state):
        return False
    if slot.expansion is not None or slot.condition.feature not in run.setter:
        return True
    return well_inside(slot.condition, run.state[slot.condition.feature], run.margin)


def tick_slot(slot: Slot, run: ModelRun) -> bool:
    """Tick ``slot`` (its condition, else its achievers' PPAs in order) in the model; True = it holds
    (:func:`holds_in_model`). ``run.trail`` ends with ``slot``'s entry (:func:`tick_slots`)."""
    if holds_in_model(slot, run):
        feature = slot.condition.feature
        if slot.expansion is None and feature in run.setter:
            run.held_by.setdefault(slot, run.setter[feature])
        if feature in run.effect_of:
            run.confirmed.add((run.effect_of[feature], feature))
        return True
    if slot.expansion is None:
        if run.failed is None:
            run.failed, run.failed_trail = slot, tuple(run.trail)
        return False
    for ppa in slot.expansion:
        if tick_ppa(ppa, run):
            if not holds(slot.condition, run.state):
                # a conflict: the achiever leaves the feature outside the range it was chosen for (their ranges
                # only overlap). The model goes on as if achieved; the conflict is reported with the tree.
                feature = slot.condition.feature
                run.conflicts.append((ppa.model.action, slot.condition, float(run.state.get(feature, math.nan))))
                run.state[feature] = min(max(run.state[feature], slot.condition.min), slot.condition.max)
            return True
    return False


def tick_ppa(ppa: PPA, run: ModelRun) -> bool:
    """Tick a PPA: its pre-condition slots in order, then the action sets its effects; True = it ran."""
    if not tick_slots(ppa.slots, run):
        return False
    for feature, value in (*ppa.model.side_effects.items(), *ppa.model.effects.items()):
        run.state[feature] = value
        run.setter[feature] = ppa.model.action
        run.set_at[feature] = tuple(run.trail)
        if feature in ppa.model.effects:
            run.effect_of[feature] = ppa.model.action
        else:
            run.effect_of.pop(feature, None)
    run.executed.append(ppa.model.action)
    return True


def ppa_size(model: ActionModel, split_transient: bool) -> int:
    """Nodes of ``PPA(model)`` in the earliest-first nesting: its pre-conditions, the action and one
    sequence per run of stable / transient pre-conditions -- the unit of ``max_nodes`` and of the
    recovery budget.

    The tree itself groups each run of bare pre-conditions into at most two blocks (:mod:`.tree_layout`),
    so it has as many nodes or fewer (N_nbt counts the tree). The budget stays in this unit because it was
    measured in it: counted in the grouped nodes, the same ``recovery_budget`` shrinks with the plan
    (stacking and tidy by 3-8 %) and trimmed a recovery that tidy descend, seed 21, needed (livelocks 0 -> 2,
    exec/exec+p 1.00/1.00 -> 0.98/0.99, ``bt-learn evaluate``).
    """
    if not model.pre:
        return 1
    kinds = [p.stable or not split_transient for p in sorted(model.pre, key=lambda p: p.order)]
    runs = 1 + sum(1 for x, y in zip(kinds, kinds[1:]) if x != y)
    return len(model.pre) + 1 + runs


def checked(slots: Sequence[Slot]) -> set[tuple[str, str, str]]:
    """:attr:`~.backchain.BackchainResult.in_tree` of the slots and everything below them."""
    found: set[tuple[str, str, str]] = set()
    for slot in slots:
        for condition in (slot.condition, *slot.also):
            found.add((slot.owner, "pre", condition.feature) if slot.owner else ("goal", "goal", condition.feature))
            for ppa in slot.expansion or []:
                found.add((ppa.model.action, "post", condition.feature))
        for ppa in slot.expansion or []:
            found |= checked(ppa.slots)
    return found
