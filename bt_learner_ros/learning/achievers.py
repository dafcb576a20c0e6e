"""Which actions achieve a condition: the candidates backchaining expands a failing condition with.

Achieving: action ``a`` achieves ``c`` on feature ``f`` when ``f`` is one of ``a``'s post-conditions,
its post-condition range overlaps ``c``'s range, and ``f`` did not already lie in ``c``'s range when
``a`` started (the post-condition is an effect of ``a``, not a feature that merely stayed put). When
the mean value ``a`` leaves ``f`` at lies outside ``c`` (the ranges only overlap), the model takes
the closest value inside ``c``: an action chosen to achieve a condition is assumed to achieve it (and
the place is reported as a conflict, :mod:`.plan_tree`) -- unless a later kind below has an achiever
whose effect really lies in ``c``, which is then taken (:func:`find_achievers`). Candidates are
ordered by how closely they precede the action that needs ``c`` in the demonstrations.

Last resort: when a condition that fails in the model has no such achiever (or only ones already
being expanded on its branch: the action that needs it, an action it needs), the actions whose
post-condition holds it although it already held when they started are taken (the plain ILBERT rule:
the post-conditions say it holds after them). This happens when the earlier action that brought the
feature into range did not select it as a post-condition -- the hand's height over the table at the
end of a stacking, which the last placement leaves and restores -- and turns a build failure into a
tree. Second last resort: when no action's post-condition holds the condition at all, the actions
that brought its feature into the range in the demonstrations (outside when they started, inside at
their end, by the mean values) are taken. The post-condition phase of one action and the
pre-condition phase of the next are a few samples apart; a threshold often selects a feature in one
and not in the other (a hand-to-distractor distance as a pre-condition of the drop, not as a
post-condition of the carry before it), and without this rule that alone ends the build. Neither rule
is used to judge scene conditions or for recovery expansions, so trees that were built without them
do not change.
"""

from __future__ import annotations

from typing import Callable, Sequence

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.learning.config import DEFAULT_MARGIN
from bt_learner_ros.learning.strips import ActionModel, well_inside


def achievers(condition: Condition, actions: Sequence[ActionModel], needed_by: str | None,
              held_at_start: bool = False) -> list[ActionModel]:
    """The actions whose post-conditions achieve ``condition`` (see the module doc), best first.

    Args:
        condition: the condition to achieve.
        actions: the actions, in demonstrated order.
        needed_by: the action whose pre-condition it is (``None``: a goal condition, needed after the
            last action); candidates that precede it closely in the demonstrations come first.
        held_at_start: also count an action whose post-condition holds ``condition`` although the
            feature already lay in the range when it started (the plain ILBERT rule; the build's last
            resort, see the module doc).
    """
    found = []
    for model in actions:
        feature = condition.feature
        if feature not in model.post or feature not in model.effects:
            continue
        low, high = model.post[feature]
        if high < condition.min or low > condition.max:
            continue
        if not held_at_start and feature in model.start and condition.holds(model.start[feature]):
            continue  # the feature already lay in the range when the action started: not its effect
        found.append(model)
    return closest_first(found, actions, needed_by)


def implicit_achievers(condition: Condition, actions: Sequence[ActionModel],
                       needed_by: str | None) -> list[ActionModel]:
    """The actions that bring ``condition``'s feature into its range in the demonstrations without having
    it as a post-condition: by the mean values, it lies outside the range when they start and inside
    when they end (``ActionModel.start`` / ``end``). The build's second last resort (module doc)."""
    feature = condition.feature
    found = [m for m in actions if feature not in m.post and feature in m.end and feature in m.start
             and condition.holds(m.end[feature]) and not condition.holds(m.start[feature])]
    return closest_first(found, actions, needed_by)


def closest_first(found: list[ActionModel], actions: Sequence[ActionModel],
                  needed_by: str | None) -> list[ActionModel]:
    """``found`` ordered by how closely each precedes ``needed_by`` (None: the end) in the demonstrations."""
    position = {a.action: i for i, a in enumerate(actions)}
    consumer = position.get(needed_by, len(actions)) if needed_by is not None else len(actions)
    span = len(actions) + 1
    return sorted(found, key=lambda m: (consumer - position[m.action]) % span or span)


Finder = Callable[..., list[ActionModel]]

ACHIEVER_KINDS: tuple[tuple[Finder, dict[str, bool]], ...] = (
    (achievers, {}), (achievers, {"held_at_start": True}), (implicit_achievers, {}))
"""How backchaining looks for a failing condition's achievers, in order (the module doc)."""


def really_achieves(model: ActionModel, condition: Condition, margin: float = 0.0) -> bool:
    """Whether running ``model`` in the model sets ``condition``'s feature inside its range: the value
    it leaves the feature at (its effect) lies in the range, at least ``margin`` from its ends, not only
    its post-condition range overlaps (an effect on the edge is a prediction that falls either side of
    it at run time: :func:`~.plan_tree.holds_in_model`)."""
    value = model.effects.get(condition.feature)
    return value is not None and condition.holds(value) and well_inside(condition, value, margin)


def _held_well_inside(model: ActionModel, condition: Condition) -> bool:
    """Whether ``condition`` held at ``model``'s demonstrated start farther than the noise margin inside its
    range: then the action, whose post-condition holds it, *preserves* it -- another action brought it
    about before -- and is no remedy for an achiever that leaves the feature outside. (The grasp that
    starts the first sample after a reach that ended just outside, a hair inside the range, and closes the
    hand to the object is one: :func:`achiever_options`.) Stacking through the camera: Place-Cube3's
    post-condition holds "cube2 near cube1" (0.052 at its start, 0.051 at its end, in [0.021, 0.070]);
    taken as the remedy for the carry that leaves it at 0.072, it became the goal's achiever ahead of the
    placing of cube2, and its bare pre-condition "cube2 rests on cube1" failed the tree with cube2 in the
    hand (p03, 4 of 4 new scenes)."""
    value = model.start.get(condition.feature)
    if value is None or not condition.holds(value):
        return False
    return min(value - condition.min, condition.max - value) > DEFAULT_MARGIN


def find_achievers(condition: Condition, actions: Sequence[ActionModel], needed_by: str | None,
                   excluded: Sequence[str], margin: float = 0.0) -> tuple[list[ActionModel], list[ActionModel]]:
    """The achievers a failing condition is expanded with (module doc): the first of
    :func:`achiever_options`, and every candidate looked at."""
    options, seen = achiever_options(condition, actions, needed_by, excluded, margin)
    return (options[0] if options else []), seen


def achiever_options(condition: Condition, actions: Sequence[ActionModel], needed_by: str | None,
                     excluded: Sequence[str], margin: float = 0.0
                     ) -> tuple[list[list[ActionModel]], list[ActionModel]]:
    """The ways to expand a failing condition, best first (module doc).

    The first of :data:`ACHIEVER_KINDS` with a candidate not in ``excluded`` (the actions already being
    expanded on the condition's branch, and the action that needs it) gives the best -- unless none of
    those candidates really achieves the condition (:func:`really_achieves`: a conflict, the robot would
    repeat the action that leaves the feature just outside the range) while a later kind has some that
    do: then those come first -- the grasp that closes the hand to the object after the reach ended just
    outside the range the carry needs. The other kinds' candidates follow, in the order of the kinds: the
    planner turns to them when the best leads into a cycle (:mod:`.backchain`).

    ``margin``: how far inside the range an effect must lie to count as really achieving it (metres; 0 =
    anywhere in it, the paper's columns).

    Returns:
        ``(options, seen)``: the candidate lists to expand with, best first (empty when there is none),
        and every candidate looked at, usable or not (for the reason of a failed build).
    """
    seen: dict[str, ActionModel] = {}
    kinds: list[tuple[list[ActionModel], list[ActionModel]]] = []
    for find, options in ACHIEVER_KINDS:
        found = find(condition, actions, needed_by, **options)
        seen.update((m.action, m) for m in found)
        usable = [m for m in found if m.action not in excluded]
        if usable:
            real = [m for m in usable if really_achieves(m, condition, margin)
                    and not (options.get("held_at_start") and _held_well_inside(m, condition))]
            kinds.append((usable, real))
    best: list[ActionModel] = []
    if kinds:
        best = kinds[0][0] if kinds[0][1] else next((real for _, real in kinds[1:] if real), kinds[0][0])
    ordered = [best] + [usable for usable, _ in kinds if usable != best] if best else []
    unique: list[list[ActionModel]] = []
    for option in ordered:
        if [m.action for m in option] not in [[m.action for m in u] for u in unique]:
            unique.append(option)
    return unique, list(seen.values())
