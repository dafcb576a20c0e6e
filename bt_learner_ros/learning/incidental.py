"""Incidental pre-conditions: where the hand happened to be when an action started.

Not in the paper (``drop_incidental_preconditions``, on by default, off in the paper's columns). A
variance-based selector keeps a pre-condition that is consistent across demonstrations, and where the
hand is when an action starts is consistent whenever the demonstrations do the actions in one order:
the reach for the third cube always starts where the hand let go of the second, high above the stack, so
"the hand is 14-37 cm above cube3" is a learned pre-condition of ``Move-to-Cube3``. It is not something
the reach needs. Knocked out of the hand mid-carry, cube3 lies on the table beside the hand; the tree
goes back to the reach, finds its hand "too low" for it, has nothing that raises the hand over cube3 (the
action that did it in the demonstrations, ``Place-Cube2``, was placing another cube) and stops at root
FAILURE (``bt-learn simulate --seed 21``, stacking, descending style, with the per-action contacts of
:mod:`.relevance`: 4 of the 8 failed runs in new scenes, all after such a drop; with this rule 4 runs of the
200 failed).

The rule, on the task pre-selection's contacts (:mod:`.relevance`): a pre-condition of action ``a`` on
the ``actor``'s relation to an object ``o`` is incidental when

1. in every demonstration it was made true (:func:`~.action_models.made_true_by`) by an action that does
   not interact with ``o`` (``o`` is none of its contacts' objects) -- the hand came there while doing
   something else; and
2. ``a`` itself moves the feature out of that range: ``a``'s post-condition on the feature does not
   overlap the pre-condition -- the condition only says where ``a``'s own motion starts from, not a
   state ``a`` relies on while it runs.

Both are needed. The grasp of a descending style needs the hand above the object (the reach that put it
there does interact with the object: rule 1 keeps it). The carry after a lift-style grasp needs the hand
higher than the cube it carries to (made true by the grasp, which does not touch that cube), but the
carry keeps the hand above it: rule 2 keeps it (without rule 2 the lift-style stacking trees ran the
carry with an empty hand, 91 of 200 runs failed, seed 21). A pre-condition held from the start of a
demonstration is left to the scene-condition rule (:mod:`.backchain`); an action without any contact,
or a feature that is not a pair's, says nothing and is kept.
"""

from __future__ import annotations

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.learning.action_models import made_true_by
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations
from bt_learner_ros.learning.ranges import ActionConditions
from bt_learner_ros.learning.relevance import TaskRelevancePreselector


def _incidental(recorded: AlignedDemonstrations, action: str, condition: Condition,
                post: tuple[float, float] | None, relevance: TaskRelevancePreselector, other: str) -> bool:
    """Rules 1 and 2 of the module doc for one pre-condition of ``action`` on the actor's relation to ``other``."""
    if post is None or (post[1] >= condition.min and post[0] <= condition.max):
        return False  # rule 2: the action does not move the feature out of its starting range
    makers = {made_true_by(recorded, d, segment.start, condition) for d, segment in recorded.aligned[action].instances}
    makers.discard(None)
    if not makers or "" in makers:
        return False  # held from the start somewhere: the scene-condition rule judges it
    for maker in makers:
        objects = relevance.action_objects(maker)
        if not objects or other in objects:
            return False  # rule 1: the action that brought the hand there interacts with the object (or: unknown)
    return True


def drop_incidental_preconditions(recorded: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                                  relevance: TaskRelevancePreselector, actor: str) -> dict[str, list[str]]:
    """Remove the incidental pre-conditions (module doc) from ``conditions``, in place.

    Args:
        recorded: the recorded demonstrations on the per-action stretched axis.
        conditions: action -> its learned conditions (ranges in metres).
        relevance: the fitted ``task`` pre-selection (its per-action contacts).
        actor: the object that acts (the hand); ``""`` removes nothing.

    Returns:
        Action -> the features removed from its pre-conditions (only actions that lost one).
    """
    removed: dict[str, list[str]] = {}
    if not actor:
        return removed
    for action, learned in conditions.items():
        if action not in recorded.aligned:
            continue
        for feature, (low, high) in list(learned.pre.items()):
            objects = feature_objects(feature)
            if objects is None or actor not in objects or len(set(objects)) != 2:
                continue
            other = next(o for o in objects if o != actor)
            if _incidental(recorded, action, Condition(feature, low, high), learned.post.get(feature), relevance,
                           other):
                del learned.pre[feature]
                removed.setdefault(action, []).append(feature)
    return removed


__all__ = ["drop_incidental_preconditions"]
