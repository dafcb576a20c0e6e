"""PA-BT's conflict handling: a subtree that undoes what a later one needs is moved after it.

Colledanchise & Oegren ("Towards Blended Reactive Planning and Acting using Behavior Trees", 2019,
section "conflicts"): when the subtree that achieves one condition of a sequence undoes a condition
that a subtree to its right needs, the right subtree is moved to the left of the left one (given
higher priority), so that what it needs is used before it is undone. The reference implementation
of learning from demonstration with that planner does the same (its ``handle_priority``).

Here the planner meets a conflict as a dead end: a bare condition fails in the model and it has no
achiever that is not already being expanded on its branch (a cycle), or no achiever at all -- while
the condition held before an action of an earlier sibling subtree set its feature. The textbook case:
placing a cube needs it held and the way cleared; pushing the obstacle away needs the hand free, and
grasping the cube, ticked first, takes the hand; the only action that frees the hand is the placing
that needs all this. Moving "the way is cleared" before "the cube is held" in the placing's sequence
pushes first and grasps after, and the plan goes on. A move is never repeated, so this ends.
"""

from __future__ import annotations

from dataclasses import dataclass

from bt_learner_ros.learning.plan_tree import ModelRun, Slot, Trail


@dataclass(frozen=True)
class Reorder:
    """Move ``moved`` to the place of ``before`` in ``siblings`` (``before`` and what follows shift right).

    Attributes:
        siblings: the goal slots or a PPA's slots, holding both.
        moved: the slot whose subtree needs the condition (it ran later).
        before: the slot whose subtree undid it (it ran earlier).
    """

    siblings: list[Slot]
    moved: Slot
    before: Slot

    @property
    def key(self) -> tuple[int, int, int]:
        """Identifies the move (to never repeat it)."""
        return id(self.siblings), id(self.moved), id(self.before)

    def apply(self) -> None:
        """Reorder ``siblings`` in place."""
        self.siblings.remove(self.moved)
        self.siblings.insert(self.siblings.index(self.before), self.moved)


def undoing_sibling(run: ModelRun) -> Reorder | None:
    """The move that resolves ``run.failed`` when an earlier sibling subtree undid it (module doc).

    The trails of the failed condition and of the last action that set its feature share the goal
    and the PPAs down to the first sequence where they part; there the setter's entry comes first. The
    move puts the failed condition's entry in front of it.

    Returns:
        The move, or None when no action in the model run set the condition's feature (it never held,
        or the initial state already had it wrong), or the setter does not lie in an earlier sibling.
    """
    if run.failed is None:
        return None
    setter = run.set_at.get(run.failed.condition.feature)
    if setter is None:
        return None
    return _first_divergence(run.failed_trail, setter)


def _first_divergence(failed: Trail, setter: Trail) -> Reorder | None:
    for (f_siblings, f_slot), (s_siblings, s_slot) in zip(failed, setter):
        if f_slot is s_slot:
            continue
        if f_siblings is not s_siblings:  # two achievers of one condition: not a sequence to reorder
            return None
        if f_siblings.index(s_slot) > f_siblings.index(f_slot):  # pragma: no cover - a setter runs before
            return None
        return Reorder(f_siblings, f_slot, s_slot)
    return None
