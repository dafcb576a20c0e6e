"""Effects that are checked: every action changes something its post-conditions see, and the goal is not
already true at the start.

Not in the paper (whose post-conditions are whatever the selector kept). DESIGN.md's contract
"conditions discriminate": an action's post-conditions, as a set, fail at that action's start in the
demonstrations -- otherwise backchaining takes the action as done before it ran, and the tree skips it
(the grasp whose only post-conditions are the hand's offset to the object, which the reach already
brought about). And the goal fails at every demonstration's start -- otherwise the tree "succeeds"
doing nothing.

- :func:`ensure_effects`: where selection left an action only post-conditions that already held at its
  start in some demonstration, the feature the action changes most consistently (:func:`effect_scores`)
  is added with a discriminating range (:mod:`~bt_learner_ros.learning.ranges`), one at a time, until
  every start fails the set. An action that changes no feature consistently has no observable effect: a
  :class:`~bt_learner_ros.errors.LearningError` naming the demonstration and the action.
- :func:`ensure_needs`: the mirror image for pre-conditions. Where an action always comes right after
  the same action in the demonstrations (its *enabler*: the grasp before the carry), its pre-conditions,
  as a set, must fail at the enabler's start -- otherwise backchaining runs the action without the
  enabler, and the tree skips it. The lift-style reach ends at the grasp pose, so the carry's
  pre-conditions on the hand's offset to the object already hold when the grasp starts; what the carry
  needs and the reach does not give is the grasp's effect, the object off the table. Where the set holds
  at an enabler's start, the enabler's most consistent effects (:func:`effect_scores`; those on relations
  between objects before the hand's: where the enabler left the hand is the incidental kind of
  pre-condition, :mod:`.incidental`) are added to the action's pre-conditions with the discriminating
  ranges of its own pre-condition phase, one at a time, until every such start fails the set (at most
  :data:`MAX_ADDED_EFFECTS`). An action whose predecessor
  varies (the tidy-up's reach for the paper, after the cup or first) has no enabler: the order is free.
- :func:`check_goal`: a goal that holds at the start of a demonstration is a
  :class:`~bt_learner_ros.errors.LearningError` naming the demonstration and the last action.

"Most consistently": the change from the action's start to its end (pre- to post-condition phase,
instance by instance) ``delta_i``, scored ``|mean delta| / max(std delta, margin)`` -- a change large
against its own spread across the demonstrations, with the noise margin as the least spread (two or
three demonstrations can agree by chance). A feature only counts when every instance changes it the
same way by more than the noise margin (metres): a lift of a few centimetres of the object over the
table it lay on scores high (every instance, the same few centimetres); the hand's distance to the
object during a reach from wherever the hand rested scores low.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase, where
from bt_learner_ros.learning.ranges import ActionConditions, action_starts, condition_ranges, segment_start

MAX_ADDED_EFFECTS = 3
"""At most this many features are added to one action's post-conditions. Measured on ``bt-learn simulate
--seed 21`` of the three tasks in both skill styles: no action needed one (with the supports kept,
selection already separates every start but one, which lies within the noise of where the grasps end);
the hand-made cases need one. The bound keeps a noisy recording from growing a list of near-duplicates
that each separate one more start."""


def effect_scores(aligned: AlignedDemonstrations, action: str, features: Sequence[str], n_p: int,
                  margin: float) -> dict[str, float]:
    """How consistently ``action`` changes each feature (module doc): feature -> score, only the features that
    every instance changes the same way by more than ``margin`` metres, best first.

    Args:
        aligned: the demonstrations on the per-action stretched axis.
        features: the candidates.
        n_p: phase length N_p, stretched samples.
        margin: the noise margin, metres.
    """
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    columns = [index[f] for f in features]
    if not columns:
        return {}
    block = aligned.aligned[action].values
    start = action_starts(aligned, action, columns, n_p)
    end = block[:, postcondition_phase(block.shape[1], n_p)][:, :, columns].mean(axis=1)
    delta = end - start  # (n_instances, m)
    mean = delta.mean(axis=0)
    spread = delta.std(axis=0, ddof=1) if delta.shape[0] > 1 else np.zeros(len(columns))
    consistent = np.all(np.sign(delta) == np.sign(mean), axis=0) & np.all(np.abs(delta) > margin, axis=0)
    score = np.abs(mean) / np.maximum(spread, margin)
    found = {f: float(s) for f, s, ok in zip(features, score, consistent) if ok}
    return dict(sorted(found.items(), key=lambda item: -item[1]))


def starts_accepted(aligned: AlignedDemonstrations, action: str, post: dict[str, tuple[float, float]],
                    n_p: int) -> np.ndarray:
    """Per instance of ``action``: whether its post-conditions ``post`` all hold at its start, shape (n,)
    (an empty set holds everywhere)."""
    return _all_hold(aligned, action, post, n_p, action_starts)


def _all_hold(aligned: AlignedDemonstrations, action: str, ranges: dict[str, tuple[float, float]], n_p: int,
              states: Callable[[AlignedDemonstrations, str, list[int], int], np.ndarray]) -> np.ndarray:
    """Per instance of ``action``: whether ``ranges`` all hold in the state ``states`` gives for it (its start,
    or its enabler's), shape (n,); an empty set holds everywhere."""
    if not ranges:
        return np.ones(len(aligned.aligned[action].instances), dtype=bool)
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    names = list(ranges)
    state = states(aligned, action, [index[f] for f in names], n_p)
    low, high = np.array([ranges[f][0] for f in names]), np.array([ranges[f][1] for f in names])
    return np.all((state >= low) & (state <= high), axis=1)


def ensure_effects(aligned: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                   candidates: Sequence[str], n_p: int, margin: float, relative_margin: float,
                   tolerance_interval: bool, discriminate: bool = True
                   ) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """Make every action's post-conditions, as a set, fail at its start in every demonstration (module doc).

    ``conditions`` is changed in place: the added features get the post-condition range
    :func:`~bt_learner_ros.learning.ranges.condition_ranges` gives them with the same widening
    (``margin``, ``relative_margin``, ``tolerance_interval``, ``discriminate``). An action that changes
    features consistently, but whose start in some demonstration lies within the noise margin of where
    its other demonstrations end (a grasp that started 9 mm above the object, where another ended), keeps
    what it has: that start is reported, not an error.

    Args:
        aligned: the recorded demonstrations on the per-action stretched axis.
        conditions: action -> its learned conditions (ranges in metres).
        candidates: the features an effect is taken from first (F-hat); where none of them separates the
            starts, the other features (a pre-selection may have removed the one that shows the effect).
        n_p: phase length N_p, stretched samples.

    Returns:
        ``(added, unseparated)``: action -> the features added to its post-conditions (only actions that
        got one); action -> the demonstrations (``participant/demo``) at whose start its post-conditions
        still hold.

    Raises:
        LearningError: an action whose post-conditions hold at its start in a demonstration and that
            changes no candidate the same way in every demonstration by more than ``margin`` metres.
    """
    added: dict[str, list[str]] = {}
    unseparated: dict[str, list[str]] = {}
    for action in aligned.actions:
        learned = conditions[action]
        accepted = starts_accepted(aligned, action, learned.post, n_p)
        if not accepted.any():
            continue
        preselected = effect_scores(aligned, action, list(dict.fromkeys([*learned.post, *candidates])), n_p, margin)
        others = effect_scores(aligned, action, [f for f in aligned.feature_names if f not in preselected
                                                 and f not in learned.post], n_p, margin)
        scores = {**preselected, **others}  # F-hat's first: a pre-selection may have removed the one that shows it
        if not scores:
            d, _ = aligned.aligned[action].instances[int(np.argmax(accepted))]
            demo = aligned.demos[d].demo
            held = ", ".join(learned.post) or "none"
            raise LearningError(
                f"{where(demo)}: {action} has no consistent observable effect: its post-conditions ({held}) "
                f"already hold at its start in {demo.label}, and no feature changes the same way in every "
                f"demonstration of it by more than {margin:g} m -- is the label right?")
        for feature in [f for f in scores if f not in learned.post]:
            if len(added.get(action, [])) >= MAX_ADDED_EFFECTS:
                break
            ranges = condition_ranges(aligned, {}, {action: [feature]}, n_p, margin, relative_margin,
                                      tolerance_interval, discriminate)
            trial = {**learned.post, feature: ranges[action].post[feature]}
            now = starts_accepted(aligned, action, trial, n_p)
            if now.sum() == accepted.sum():
                continue  # it does not separate one more start: not worth checking
            learned.post[feature] = trial[feature]
            added.setdefault(action, []).append(feature)
            accepted = now
            if not accepted.any():
                break
        for feature in list(added.get(action, [])):  # drop an addition a later one made unnecessary
            rest = {f: r for f, r in learned.post.items() if f != feature}
            if starts_accepted(aligned, action, rest, n_p).sum() <= accepted.sum():
                del learned.post[feature]
                added[action].remove(feature)
        if action in added and not added[action]:
            del added[action]
        if accepted.any():
            unseparated[action] = [aligned.demos[d].demo.label
                                   for (d, _), still in zip(aligned.aligned[action].instances, accepted) if still]
    return added, unseparated


def consistent_enablers(aligned: AlignedDemonstrations) -> dict[str, str]:
    """Action -> the action right before every one of its instances in the demonstrations (module doc,
    :func:`ensure_needs`); an action that comes first somewhere, or after different actions, has none."""
    before: dict[str, set[str | None]] = {}
    for demo in aligned.demos:
        for k, segment in enumerate(demo.segments):
            before.setdefault(segment.action, set()).add(demo.segments[k - 1].action if k else None)
    return {a: next(iter(b)) for a, b in before.items()
            if len(b) == 1 and None not in b and next(iter(b)) != a and a in aligned.aligned}


def enabler_starts(aligned: AlignedDemonstrations, action: str, columns: list[int], n_p: int) -> np.ndarray:
    """Per instance of ``action``: the state at the start of the segment right before it (the median of its
    first ``n_p`` samples), shape (n, m), metres."""
    rows = []
    for d, segment in aligned.aligned[action].instances:
        segments = aligned.demos[d].segments
        k = next(i for i, s in enumerate(segments) if s.start == segment.start)
        previous = segments[k - 1]
        rows.append(segment_start(aligned.demos[d].values[:, columns], previous.start, previous.stop, n_p))
    return np.array(rows, dtype=float).reshape(len(rows), len(columns))


def ensure_needs(aligned: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                 candidates: Sequence[str], n_p: int, margin: float, relative_margin: float,
                 tolerance_interval: bool, discriminate: bool = True, actor: str = "") -> dict[str, list[str]]:
    """Make every action's pre-conditions, as a set, fail at its enabler's start in every demonstration
    (module doc). ``conditions`` is changed in place; the added features get the pre-condition range
    :func:`~bt_learner_ros.learning.ranges.condition_ranges` gives them (the same widening).

    Args:
        aligned: the recorded demonstrations on the per-action stretched axis.
        conditions: action -> its learned conditions (ranges in metres).
        candidates: features to take an enabler's effect from after its post-conditions' (F-hat).
        n_p: phase length N_p, stretched samples.
        actor: the object that acts (the hand): the enabler's effects on relations without it are tried
            first, best first, then those on its relations.

    Returns:
        Action -> the features added to its pre-conditions (only actions that got one).
    """
    added: dict[str, list[str]] = {}
    for action, enabler in consistent_enablers(aligned).items():
        learned = conditions[action]
        accepted = _all_hold(aligned, action, learned.pre, n_p, enabler_starts)
        if not accepted.any():
            continue
        features = [f for f in dict.fromkeys([*conditions[enabler].post, *candidates]) if f not in learned.pre]
        scores = effect_scores(aligned, enabler, features, n_p, margin)
        # what the enabler did to the objects first (the object off the table, the cube down on its support):
        # where it left the hand is the incidental kind of pre-condition (:mod:`.incidental`)
        for feature in sorted(scores, key=lambda f: actor in (feature_objects(f) or ())):
            if len(added.get(action, [])) >= MAX_ADDED_EFFECTS:
                break
            ranges = condition_ranges(aligned, {action: [feature]}, {}, n_p, margin, relative_margin,
                                      tolerance_interval, discriminate)
            trial = {**learned.pre, feature: ranges[action].pre[feature]}
            now = _all_hold(aligned, action, trial, n_p, enabler_starts)
            if now.sum() == accepted.sum():
                continue  # it does not separate one more start
            learned.pre[feature] = trial[feature]
            added.setdefault(action, []).append(feature)
            accepted = now
            if not accepted.any():
                break
    return added


def check_goal(aligned: AlignedDemonstrations, goal: Sequence[Condition]) -> None:
    """Raise :class:`LearningError` when the goal holds at the first labelled sample of a demonstration
    (module doc), naming the demonstration and its last action."""
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    if not goal:
        return
    for prepared in aligned.demos:
        first = prepared.values[prepared.segments[0].start]
        if all(c.holds(float(first[index[c.feature]])) for c in goal):
            described = ", ".join(f"{c.feature} in [{c.min:.4g}, {c.max:.4g}]" for c in goal)
            raise LearningError(
                f"{where(prepared.demo)}: the goal already holds at the start of {prepared.demo.label} "
                f"({described}): its last action {prepared.sequence[-1]} changes nothing the goal checks "
                f"-- is the label right?")


def demonstration_starts(aligned: AlignedDemonstrations, columns: list[int]) -> np.ndarray:
    """Each demonstration's state at its first labelled sample (what :func:`check_goal` tests), (n, m)."""
    return np.array([d.values[d.segments[0].start, columns] for d in aligned.demos if d.segments],
                    dtype=float).reshape(-1, len(columns))


def ensure_goal_effect(aligned: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                       candidates: Sequence[str], n_p: int, margin: float, relative_margin: float,
                       tolerance_interval: bool, discriminate: bool = True, actor: str = "") -> dict[str, list[str]]:
    """Make the goal's part of each last action's post-conditions fail at every demonstration's start.

    The goal is the last action's post-conditions without the ``actor``'s relations
    (:func:`~bt_learner_ros.learning.goal.goal_conditions`). :func:`ensure_effects` makes the
    whole set fail at the last action's start, but there it is the hand that separates them; without
    the hand the rest may also hold where the task began (two demonstrations kept only the trash's
    height and sideways offset to the trashcan, and both already held with the trash on the table
    beside it): :func:`check_goal` would reject the demonstrations. So, where the rest holds at some
    demonstration's start, the feature between objects that the last action changes most consistently
    (:func:`effect_scores`) and that separates more starts is added, as in :func:`ensure_effects` (at
    most :data:`MAX_ADDED_EFFECTS`; ``conditions`` is changed in place). Where none does, nothing is
    added and :func:`check_goal` names the demonstration.

    Returns:
        Action -> the features added to its post-conditions (only actions that got one).
    """
    index = {n: i for i, n in enumerate(aligned.feature_names)}

    def world(name: str) -> bool:
        objects = feature_objects(name)
        return not actor or objects is None or actor not in objects

    def held(post: dict[str, tuple[float, float]]) -> np.ndarray:
        names = [f for f in post if world(f)]
        start = demonstration_starts(aligned, [index[f] for f in names])
        low = np.array([post[f][0] for f in names])
        high = np.array([post[f][1] for f in names])
        return np.all((start >= low) & (start <= high), axis=1)

    added: dict[str, list[str]] = {}
    for action in dict.fromkeys(d.sequence[-1] for d in aligned.demos if d.segments):
        learned = conditions[action]
        if not any(world(f) for f in learned.post):
            continue  # the goal is "the hand is away" (goal_conditions): nothing to separate here
        accepted = held(learned.post)
        if not accepted.any():
            continue
        pool = [f for f in dict.fromkeys([*candidates, *aligned.feature_names]) if world(f) and f not in learned.post]
        for feature in effect_scores(aligned, action, pool, n_p, margin):
            if len(added.get(action, [])) >= MAX_ADDED_EFFECTS or not accepted.any():
                break
            ranges = condition_ranges(aligned, {}, {action: [feature]}, n_p, margin, relative_margin,
                                      tolerance_interval, discriminate)
            trial = {**learned.post, feature: ranges[action].post[feature]}
            now = held(trial)
            if now.sum() < accepted.sum():
                learned.post[feature] = trial[feature]
                added.setdefault(action, []).append(feature)
                accepted = now
    return added
