"""Goal conditions that hold by coincidence: completing a goal check that one offset alone makes.

The goal is a ``ReactiveSequence`` of goal conditions, each ``Fallback(c, PPA(a))``, in the order they
became true for good. A goal condition on one horizontal offset of a pair -- "the trash level with the
trashcan in ``y``", ``dy_trash_trashcan`` in a range a few centimetres wide -- holds wherever the task
starts with the object in line with its target, and then its achiever's subtree (reach, grasp, carry) is
skipped. The next goal condition ("the trash in the trashcan") fails, its achiever (the drop) needs
pre-conditions that only that skipped carry makes true ("the trash over the trashcan" in ``x``), and those
are bare in the drop's PPA: the carry was planned once, under the first goal condition, and in the
model's nominal run they held when the drop was reached. The tree returns FAILURE with the trash on the
table. Leaving one demonstration out (trash, lift style, seed 0: p11 and p14; seed 21: p11 and p14), the
demonstration left out started that way and the tree learned without it failed at its grasp.

So where a goal condition ``g`` checks only one of the two horizontal offsets (``dx``, ``dy``) of its
pair of objects, a bare condition on the other offset of the same pair, found in a later goal
condition's subtree, that held in the nominal run because ``g``'s achiever set it, joins ``g``'s check:
``Fallback(Sequence(g, c), PPA(a))``. Where ``g`` holds by coincidence and ``c`` does not, ``a`` runs.
Both offsets checked need the object at its target already; then nothing is added (stacking's
"cube2 on cube1" checks ``dx`` and ``dy``). The goal conditions are re-checked every tick, so ``c`` must
hold in the state the task ends in, or the finished task would undo itself: it is added only where it
holds, by at least the noise margin, at the end of every demonstration (their last ``n_p`` labelled
samples). A check that one already there implies is not added. One node each (and one ``Sequence``);
the plan, its model run and the recovery expansions are unchanged.

Measured with ``bt-learn evaluate`` on the three tasks in both styles, seeds 0 and 21 (10 new scenes per
participant): trash's actions skipped leaving one out 3 -> 0 (descend, seed 0), 5 -> 2 and 3 -> 0 (lift),
lift seed 21 exec / exec+p 0.97 / 0.98 -> 1.00 / 1.00; stacking and tidy unchanged (no check added). Not
in the paper.
"""

from __future__ import annotations

from typing import Iterator, Mapping, Sequence

import numpy as np

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.data.features import feature_objects, parse_feature
from bt_learner_ros.learning.config import DEFAULT_MARGIN
from bt_learner_ros.learning.plan_tree import Slot
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations
from bt_learner_ros.learning.ranges import end_samples
from bt_learner_ros.learning.strips import well_inside

HORIZONTAL = frozenset({"dx", "dy"})
"""The horizontal offsets of a pair: an object is at its target when both are."""


def guard_goal_slots(goal_slots: Sequence[Slot], held_by: Mapping[Slot, str],
                     final_states: Sequence[Mapping[str, float]], actor: str) -> list[Condition]:
    """Complete the one-offset checks of the expanded goal slots (module doc); returns the conditions added.

    Args:
        goal_slots: the goal slots, in check order, after the recovery expansions; changed in place.
        held_by: a bare slot -> the action that had last set its feature when the nominal run found it
            holding (:attr:`~.plan_tree.ModelRun.held_by`).
        final_states: each demonstration's end state, feature -> value.
        actor: the hand; its relations are never added ("" = none excluded).
    """
    added: list[Condition] = []
    if not final_states:
        return added
    for i, guard in enumerate(goal_slots):
        pair = _pair(guard.condition.feature)
        if not guard.expansion or pair is None or (actor and actor in pair):
            continue
        achiever = guard.expansion[0].model.action
        for later in goal_slots[i + 1:]:
            for slot in _bare_slots(later):
                checks = (guard.condition, *guard.also)
                if HORIZONTAL <= {_kind(c.feature) for c in checks if _pair(c.feature) == pair}:
                    break  # both offsets checked: the object must be at its target already
                condition = slot.condition
                if (held_by.get(slot) == achiever and _pair(condition.feature) == pair
                        and _kind(condition.feature) in HORIZONTAL
                        and all(condition.feature in s and well_inside(condition, s[condition.feature], DEFAULT_MARGIN)
                                for s in final_states)
                        and not any(c.feature == condition.feature and condition.min <= c.min
                                    and c.max <= condition.max for c in checks)):
                    guard.also.append(condition)
                    added.append(condition)
    return added


def _pair(feature: str) -> frozenset[str] | None:
    objects = feature_objects(feature)
    return frozenset(objects) if objects else None


def _kind(feature: str) -> str:
    parsed = parse_feature(feature)
    return parsed.kind if parsed is not None else ""


def _bare_slots(slot: Slot) -> Iterator[Slot]:
    """The bare slots in ``slot``'s subtree (``slot`` itself when it is bare), depth first."""
    if slot.expansion is None:
        yield slot
        return
    for ppa in slot.expansion:
        for inner in ppa.slots:
            yield from _bare_slots(inner)


def final_states(aligned: AlignedDemonstrations, n_p: int) -> list[dict[str, float]]:
    """Each demonstration's end state: feature -> the mean of its last ``n_p`` labelled samples (NaN-free
    features only), for :func:`guard_goal_slots`."""
    names = list(aligned.feature_names)
    states = []
    for samples in end_samples(aligned, list(range(len(names))), n_p):
        seen = np.isfinite(samples)
        counts = seen.sum(axis=0)
        sums = np.where(seen, samples, 0.0).sum(axis=0)
        states.append({f: float(total / n) for f, total, n in zip(names, sums, counts) if n})
    return states
