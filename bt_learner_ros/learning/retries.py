"""Retries through the enabler: a transport that fails at once re-runs the action that took hold of the object.

Not in the paper. Marker features see where the hand is, never whether its fingers are closed. Where a
grasp only descends and closes (the ``descend`` skill style: the object does not move while it is taken),
"holding the cube" and "an open hand at the grasp pose over it" are the same state to every condition:
the grasp's whole observable effect is the hand's offset to the object. When the object slips out of
the hand early in the carry, it lands under the hand, that offset still reads "held", and the carry's
skill fails at once, tick after tick (nothing is in the hand) -- until the executor calls the tree
blocked. No range can tell the two states apart; the demonstrations show both at the same offset (the
instant before the fingers close). What does tell them apart is the skill's own failure.

The rule, from the demonstrations alone (:func:`enabler_retries`): an action ``a`` that *transports*
(it consistently changes a relation between two objects neither of which is the actor: the carried
cube's height over the table, :func:`~.effects.effect_scores`) and that always comes right after the same
action ``b`` (its enabler, :func:`~.effects.consistent_enablers`) that transports nothing (``b`` changes
only the actor's relations) gets one retry through ``b``: its leaf ``RunAction(a)`` becomes
``Fallback(RunAction(a), Sequence(RunAction(b), RunAction(a)))``. ``b`` is run directly, not through its
PPA: where ``a``'s pre-conditions hold, the hand is already where ``b`` starts from. Where ``b`` transports too (the
``lift`` style's grasp lifts the object off the table), its effect is observable and a slipped object
fails ``a``'s pre-conditions; there is nothing to retry. The same reading gives the ``lift`` style's grasp
a retry through its reach (the grasp moves the object; the reach moves only the hand): a grasp that
fails at once, the hand within the learned range but outside the skill's tolerance, reaches again.

A retry costs four nodes per wrapped leaf (:data:`RETRY_NODES`). The plan's leaves always get theirs: a
single drop disturbance needs them, and the recovery budget may trim rare recoveries, never that one. A
recovery expansion of such an action pays for its retries out of the budget (:mod:`.recovery`), like its
other nodes. Measured (``bt-learn simulate --task T --style S --seed K``, then ``bt-learn evaluate DIR --seed
K``, default column, 3 tasks x 2 styles x seeds 0 and 21, 3 120 runs): livelocks 4 -> 1, every one that was
this cycle gone (trash descend s21 p05: the trash knocked out at 8 % of the carry); exec+p trash descend s21
0.99 -> 1.00, stacking descend s0 0.98 -> 0.99, s21 0.97 -> 0.98, no row lower; N_nbt +4 (trash lift) to +25
(stacking descend s0: 238 -> 263 nodes, six carry leaves). Through the camera (``--camera``, seed 0) every
row stays 1.00 / 1.00. Tried and not kept: paying for the plan's retries out of the budget too (N_nbt within
+10, livelocks 4 -> 3): the trimmed recoveries cost tidy descend s21 an undisturbed run.
"""

from __future__ import annotations

from bt_learner_ros.bt.tree import Action, Control, Node
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.learning.config import DEFAULT_ACTOR, DEFAULT_MARGIN, DEFAULT_N_P
from bt_learner_ros.learning.effects import consistent_enablers, effect_scores
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations

RETRY_NODES = 4
"""Nodes a retry adds to one leaf: the Fallback, the Sequence, the enabler's leaf and the second leaf."""


def transports(aligned: AlignedDemonstrations, action: str, actor: str, n_p: int, margin: float) -> bool:
    """Whether ``action`` consistently changes a relation between two objects other than ``actor``."""
    world = [f for f in aligned.feature_names
             if (objects := feature_objects(f)) is not None and actor not in objects]
    return bool(effect_scores(aligned, action, world, n_p, margin))


def enabler_retries(aligned: AlignedDemonstrations, actor: str = DEFAULT_ACTOR, n_p: int = DEFAULT_N_P,
                    margin: float = DEFAULT_MARGIN) -> dict[str, str]:
    """Action -> the enabler its leaves retry through (module doc); empty without an ``actor``."""
    if not actor:
        return {}
    moves = {action: transports(aligned, action, actor, n_p, margin) for action in aligned.aligned}
    return {action: enabler for action, enabler in consistent_enablers(aligned).items()
            if moves[action] and not moves[enabler]}


def retry_leaf(action: Action, enabler: str) -> Node:
    """``Fallback(RunAction(a), Sequence(RunAction(b), RunAction(a)))`` (:mod:`.tree_layout` lays it out)."""
    return Control("Fallback", [action, Control("Sequence", [Action(enabler), Action(action.action)])])
