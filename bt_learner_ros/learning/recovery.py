"""Recovery expansions: achievers for the conditions the plan left bare (:mod:`.backchain`).

The plan's loop expands only the conditions that fail in the model's nominal run, so a condition
that held there stays a bare leaf -- and when the world later breaks it (the trash is knocked out of
the hand), nothing in the tree can make it true again. Once the plan is found, such bare conditions
are given their achievers too (depth first, an achiever not yet on the branch). The conditions of one
PPA that the same action achieves share one subtree, ``Fallback(Sequence(c1, c2), PPA(a))`` -- also when
the plan expanded ``c1`` with several achievers, ``a`` the first, which its Fallback tries first
(instead of a second copy of ``PPA(a)`` for ``c2``; the budget it saves goes to other bare conditions) -- so
each achieving action appears once per PPA (checking only one of them lets a condition that holds by
coincidence skip the action the other needs). The recovery expansions add at most a budget of nodes
(``recovery_budget`` times the plan's nodes); an expansion that does not fit is skipped.

A condition checked once before its action starts (transient) and one re-checked while it runs (stable) do
not share a subtree: the transient one would then be re-checked too, and the action invalidates it. But
where a transient condition's subtree is the achiever of a stable one, the stable condition is also checked
in the transient one's ``Sequence`` before the action starts (one node; two with the Sequence); its own leaf
still re-checks it while the action runs. Without that, the carry's "held" pre-conditions on the hand--cube
offsets failed in new scenes where the hand started level with the cube: the transient ``dy`` held by
coincidence, so the reach was skipped, and the stable ``dx``, left bare by the budget, failed the tree
(stacking, undisturbed runs stuck at root FAILURE). That check is added whatever the budget: taken out of
it, it was left out where the budget had run out, and the same coincidence stopped the lift-style stacking
after placing cube2, the hand level with cube3 in ``y`` and 20 cm from it in ``x`` (seed 21: p07 reached the
goal in 8 of 10 undisturbed and 5 of 10 perturbed runs; with it, in all 20). The reverse case -- a transient
condition left bare whose achiever already expands a stable sibling -- cannot share that check (it would be
re-checked while the action runs), so it gets its own expansion *whatever the budget*: the budget may trim
rare recoveries, but here the stable condition holding by coincidence skips the achiever in an undisturbed
run (stacking, seed 0, p08: the hand level with cube3 in ``y`` skipped the reach to cube3, and
``dx_hand_cube3``, bare, failed the tree in 2 of 10 new scenes). The copy is the achiever's PPA, usually a
few nodes (the reach's pre-conditions are scene conditions).
"""

from __future__ import annotations

from typing import Callable, Mapping, Sequence

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.learning.achievers import achievers
from bt_learner_ros.learning.plan_tree import InTree, Slot, make_ppa, ppa_size
from bt_learner_ros.learning.retries import RETRY_NODES
from bt_learner_ros.learning.strips import ActionModel


def expand_for_recovery(slots: list[Slot], actions: Sequence[ActionModel], in_tree: InTree,
                        budget: list[int], split_transient: bool,
                        restore: Callable[[Condition, str | None], list[ActionModel]] | None = None,
                        retries: Mapping[str, str] | None = None) -> None:
    """Give every bare condition in ``slots`` that an action not yet on its branch achieves an
    achiever, depth first (module doc). Conditions of one PPA (or of the goal) with the same achiever
    share one subtree; merged slots are removed from ``slots`` (their condition moves to the shared
    slot's ``also``).

    Args:
        slots: the slots of one PPA (or the goal slots), changed in place.
        actions: the action models, in demonstrated order.
        in_tree: whether a pre-condition belongs in the tree (not a scene condition).
        budget: ``[nodes]`` the expansions may still add, decreased in place.
        split_transient: the layout's (for the size of a PPA).
        restore: ``restore(condition, owner)``: the restorers of an undone pre-condition (the plain ILBERT
            rule, :meth:`.backchain._SceneConditions.restorers`), for a condition without a regular
            achiever; default None: regular achievers only.
        retries: the actions whose leaves retry (:mod:`.retries`): their PPAs cost
            :data:`~.retries.RETRY_NODES` more; default None: none.
    """
    retries = retries or {}
    _expand_one(slots, actions, in_tree, budget, split_transient, restore, retries)
    for slot in slots:
        for ppa in slot.expansion or []:
            expand_for_recovery(ppa.slots, actions, in_tree, budget, split_transient, restore, retries)


def _expand_one(slots: list[Slot], actions: Sequence[ActionModel], in_tree: InTree, budget: list[int],
                split_transient: bool, restore: Callable[[Condition, str | None], list[ActionModel]] | None,
                retries: Mapping[str, str]) -> None:
    """The recovery expansions of one PPA's (or the goal's) bare slots (:func:`expand_for_recovery`)."""
    # keyed by (achieving action, stable): a condition checked once (transient) must not share the
    # check of a condition re-checked every tick, or it would be re-checked too
    by_action: dict[tuple[str, bool], Slot] = {}
    for slot in slots:  # an expansion whose first achiever is the action: its Fallback tries that one first
        if slot.expansion:
            by_action.setdefault((slot.expansion[0].model.action, slot.stable), slot)
    merged: list[Slot] = []
    for slot in list(slots):
        if slot.expansion is not None:
            continue
        usable = [m for m in achievers(slot.condition, actions, slot.owner) if m.action not in slot.excluded]
        if not usable and restore is not None:
            usable = [m for m in restore(slot.condition, slot.owner) if m.action not in slot.excluded]
        if not usable:
            continue
        model = usable[0]
        checked_once = by_action.get((model.action, False)) if slot.stable else None
        if checked_once is not None and slot.condition not in (checked_once.condition, *checked_once.also):
            cost = 1 if checked_once.also else 2  # the check, and the Sequence it makes
            # the module doc's stable condition, checked before the start too, whatever the budget
            checked_once.also.append(slot.condition)
            budget[0] = max(0, budget[0] - cost)
        if (model.action, slot.stable) in by_action:
            shared = by_action[(model.action, slot.stable)]
            if slot.condition != shared.condition and slot.condition not in shared.also:  # one check per range
                shared.also.append(slot.condition)
                budget[0] -= 1
            merged.append(slot)
            continue
        cost = 1 + ppa_size(model, split_transient) + (RETRY_NODES if model.action in retries else 0)
        # the reverse case of the module doc: a transient condition whose achiever already expands a stable
        # sibling is expanded whatever the budget, or the stable one holding by coincidence skips the action
        needed = not slot.stable and (model.action, True) in by_action
        if cost > budget[0] and not needed:
            continue
        budget[0] = max(0, budget[0] - cost)
        slot.expansion = [make_ppa(model, slot.path, in_tree)]
        by_action[(model.action, slot.stable)] = slot
    for slot in merged:
        slots.remove(slot)
