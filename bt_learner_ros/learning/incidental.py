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
   not interact with ``o`` (``o`` is none of its contacts' objects), or held from the demonstration's
   start -- the hand came there while doing something else, or started there (in some demonstrations;
   held from the start in all of them, it is the scene-condition rule's, :mod:`.backchain`); and
2. ``a`` itself moves the feature out of that range: the feature's values at the end of ``a`` in the
   demonstrations (each instance's post-condition phase, median) all lie outside the pre-condition --
   the condition only says where ``a``'s own motion starts from, not a state ``a`` relies on while it
   runs. The demonstrated end values, not ``a``'s post-condition range: widened for robot/human
   differences, the post-condition can overlap what the action left behind. The tidy-up's carry of the
   paper starts with the hand low over the table because the reach put it there to pick the paper up,
   and ends it 8-61 cm higher by its post-condition, which overlaps "low" (-18 to 4 cm), though every
   demonstration ends 25 cm or more higher; kept, "hand low over the table" failed the first time the
   carry was interrupted half-way (the paper's marker briefly hidden), and its achiever, the reach,
   cannot run with the hand full (tidy descend, seed 0, p02: a livelock).

Measured with both readings (end values; a start held in some demonstrations), the default learner in new
scenes, 3 tasks x 2 styles x seeds 0 and 21 (``bt-learn simulate --task T --style S --seed K``, then
``bt-learn evaluate DATASET --selector vad --seed K``, ``default`` column): tidy descend seed 0 exec+p
0.95 -> 0.98 and its livelock gone; leaving one out, tidy lift seed 21 agreement 0.88 -> 0.92 (skipped
segments 17 -> 9), tidy descend seed 21 skipped 8 -> 2; all skipped segments 60 -> 46 and livelocks 10
-> 10 over the 12 rows; the costs: stacking descend seed 21 0.99/0.94 -> 0.98/0.95 (one more livelock
undisturbed and perturbed), trash lift seed 0 agreement 0.91 -> 0.89; every other row within 0.01.

3. (or, on its own) the condition is a scene relation relayed through another object the action's
   pre-conditions relate the actor to (:func:`~.action_models.relayed_through`): at every start of ``a``
   the actor is at that object ``c`` (within the pre-selection's contact radius, nearer than to ``o``),
   and ``c``'s relation to ``o`` is what it was at the demonstration's start. "The hand 4-16 cm from the
   table's marker" before the grasp of the cup is the hand at the cup, with the cup wherever the scene had
   put it from that marker. Rule 1 alone would leave it out (the reach touches the cup only), but rule 2
   keeps it: the lift leaves the hand 12-14 cm from the marker, inside the range. On a demonstration left
   out whose cup lay 17 cm from the marker, the tree stopped at root FAILURE before the grasp (tidy, lift
   style, seed 0, p06 and p07). An object the actor holds and carries moves relative to the others, so the
   carry's "hand higher than cube1" of a lift-style stacking is not relayed: cube2's relation to cube1
   changed with the grasp's lift (compared by their distance alone it had not, by more than the margin,
   and that tree ran the carry with an empty hand: stacking, lift style, seed 21, exec 1.00 -> 0.90).

Both rules 1 and 2 are needed. The grasp of a descending style needs the hand above the object (the reach that put it
there does interact with the object: rule 1 keeps it). The carry after a lift-style grasp needs the hand
higher than the cube it carries to (made true by the grasp, which does not touch that cube), but the
carry keeps the hand above it: rule 2 keeps it (without rule 2 the lift-style stacking trees ran the
carry with an empty hand, 91 of 200 runs failed, seed 21). An action without any contact, or a feature
that is not a pair's, says nothing and is kept.
"""

from __future__ import annotations

import numpy as np

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.learning.action_models import made_true_by, relayed_through
from bt_learner_ros.learning.config import DEFAULT_MARGIN, DEFAULT_N_P
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase
from bt_learner_ros.learning.ranges import ActionConditions
from bt_learner_ros.learning.relevance import TaskRelevancePreselector


def _end_values(recorded: AlignedDemonstrations, action: str, feature: str, n_p: int) -> tuple[float, float]:
    """The range of ``feature``'s values at the end of ``action`` over its instances (each the median of its
    post-condition phase), metres."""
    block = recorded.aligned[action].values
    column = recorded.feature_names.index(feature)
    ends = np.median(block[:, postcondition_phase(block.shape[1], n_p), column], axis=1)
    return float(np.min(ends)), float(np.max(ends))


def _incidental(recorded: AlignedDemonstrations, action: str, condition: Condition,
                ends: tuple[float, float], relevance: TaskRelevancePreselector, other: str) -> bool:
    """Rules 1 and 2 of the module doc for one pre-condition of ``action`` on the actor's relation to ``other``;
    ``ends``: the range of the feature's demonstrated values at the end of ``action``."""
    if ends[1] >= condition.min and ends[0] <= condition.max:
        return False  # rule 2: the action does not move the feature out of its starting range
    makers = {made_true_by(recorded, d, segment.start, condition) for d, segment in recorded.aligned[action].instances}
    makers.discard(None)
    if not makers or makers == {""}:
        return False  # held from the start everywhere: the scene-condition rule judges it
    for maker in makers - {""}:  # held from the start in some demonstrations: the hand started there
        objects = relevance.action_objects(maker)
        if not objects or other in objects:
            return False  # rule 1: the action that brought the hand there interacts with the object (or: unknown)
    return True


def _relayed(recorded: AlignedDemonstrations, action: str, other: str, learned: ActionConditions, actor: str,
             n_p: int, margin: float, contact_radius: float) -> bool:
    """Rule 3 of the module doc for one pre-condition of ``action`` on the actor's relation to ``other``."""
    related = {o for f in learned.pre for o in (feature_objects(f) or ()) if actor in (feature_objects(f) or ())}
    starts = [(d, segment.start) for d, segment in recorded.aligned[action].instances]
    return any(relayed_through(recorded, actor, other, c, starts, n_p, margin, contact_radius)
               for c in related - {actor, other})


def drop_incidental_preconditions(recorded: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                                  relevance: TaskRelevancePreselector, actor: str,
                                  n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN) -> dict[str, list[str]]:
    """Remove the incidental pre-conditions (module doc) from ``conditions``, in place.

    Args:
        recorded: the recorded demonstrations on the per-action stretched axis.
        conditions: action -> its learned conditions (ranges in metres).
        relevance: the fitted ``task`` pre-selection (its per-action contacts).
        actor: the object that acts (the hand); ``""`` removes nothing.
        n_p: the phase length, samples (for the end values of rule 2, the starts of rule 3).
        margin: the noise margin of rule 3, metres.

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
            ends = _end_values(recorded, action, feature, n_p)
            if (_incidental(recorded, action, Condition(feature, low, high), ends, relevance, other)
                    or _relayed(recorded, action, other, learned, actor, n_p, margin, relevance.contact_radius)):
                del learned.pre[feature]
                removed.setdefault(action, []).append(feature)
    return removed


__all__ = ["drop_incidental_preconditions"]
