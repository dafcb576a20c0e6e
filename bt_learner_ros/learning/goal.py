"""The goal backchaining starts from, from the demonstrations' end states.

- :func:`goal_conditions` -- the goal: the post-conditions of the demonstrations' last actions that hold
  at the end of every demonstration (one last action's, when all end alike), ordered by when they
  became true for good;
- :func:`where_it_rests` -- the goal without an object's relations to what it does not rest at;
- :func:`goal_at_rest` -- the goal's heights and distances between two objects narrowed to what the end
  states support, and clipped where the pair is not yet at rest (:func:`exclude_not_yet_at_rest`);
- :func:`goal_centred` -- the goal's horizontal offsets between two objects, widened to reach the centre
  of what the object rests in or on.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Sequence

import numpy as np

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.data.features import feature_kind, feature_objects
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.action_models import in_range_since, made_true_by, order_dependent, relayed_through
from bt_learner_ros.learning.backchain import GoalCondition
from bt_learner_ros.learning.config import (DEFAULT_ACTOR, DEFAULT_CENTRED_GOAL, DEFAULT_CONTACT_RADIUS,
                                           DEFAULT_MARGIN, DEFAULT_N_P, DEFAULT_REST_GOAL,
                                           DEFAULT_TOLERANCE_INTERVAL)
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, where
from bt_learner_ros.learning.ranges import (ActionConditions, earlier_starts, end_samples, end_state_ranges,
                                          exclude_counter_examples, segment_start, tolerance_factor)


def _last_action_goal(aligned: AlignedDemonstrations, action: str, learned: ActionConditions,
                      actor: str) -> list[Condition]:
    """The goal one last action contributes: its post-conditions, with the rules for the actor's
    relations of :func:`goal_conditions`."""
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    names = list(learned.post)
    open_ended: set[str] = set()
    if actor:
        world = [n for n in names if actor not in (feature_objects(n) or ())]
        if world:
            block = aligned.aligned[action]
            start = block.values[:, 0, [index[f] for f in world]].mean(axis=0)
            changes = any(not learned.post[f][0] <= v <= learned.post[f][1] for f, v in zip(world, start))
            if not changes:
                open_ended = {n for n in names if n not in world and feature_kind(n) == "d"}
            names = [n for n in names if n in world or n in open_ended]
    return [Condition(f, float(learned.post[f][0]), math.inf if f in open_ended else float(learned.post[f][1]))
            for f in names]



def goal_conditions(aligned: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                    actor: str = DEFAULT_ACTOR, at_rest: bool = DEFAULT_REST_GOAL, n_p: int = DEFAULT_N_P,
                    margin: float = DEFAULT_MARGIN,
                    tolerance_interval: bool = DEFAULT_TOLERANCE_INTERVAL,
                    centred: bool = DEFAULT_CENTRED_GOAL,
                    contact_radius: float = DEFAULT_CONTACT_RADIUS) -> list[GoalCondition]:
    """The goal: the post-conditions of the demonstrations' last actions that hold at the end of every
    demonstration, ordered by when they became true for good.

    Each demonstration's last action contributes its post-conditions. When all demonstrations end with
    the same action that is the paper's goal; when they end with different ones (the actions shown in
    different orders: the last object put away is either one), a contribution is kept where it holds
    at the last labelled sample of every demonstration -- the conditions common to the end of every
    demonstration -- and not :func:`order_dependent` (a relation between the two objects' heights is made
    true by whichever is put away last: an artefact of the order, which the tree would try to restore
    with the wrong action). An effect of a last action (a contribution that did not hold when it started)
    that does not hold at the end of some demonstration means the demonstrations do not end in a common
    state: an error naming both.

    With an ``actor`` (the hand), the goal is the state of the world the task leaves behind: the
    post-conditions on the actor's relations are left out -- where exactly the demonstrator's hand went
    afterwards is not part of the task, and a robot's hand retreats elsewhere. Unless the last action
    changes nothing else (every other post-condition already held when it started: it only lets go and
    withdraws the hand): then its effect is kept as the actor's distances ``d_<actor>_<x>`` as "at least"
    conditions (``[min, inf]``: the hand has let go and is away), or backchaining would leave the last
    action out. Not in the paper, whose goal is every post-condition of the last action. The default ``actor`` is
    :class:`~bt_learner_ros.learning.config.LearnConfig`'s; ``""`` gives the paper's goal.

    With ``at_rest``, an object's relations to what it does not rest at are left out (:func:`where_it_rests`),
    and the relations between two objects then get the range the demonstrations' end states support
    (:func:`goal_at_rest`) (``n_p``, ``margin``, ``tolerance_interval``: as there) before the
    goal is ordered, so that the order is when each became true for good in its final range. With
    ``centred`` (:func:`goal_centred`), the horizontal offsets between two objects also reach offset 0
    (the centre of what the object rests in or on), as far as the goal still fails before the last actions.

    Raises:
        LearningError: a demonstration does not end in the state another one's last action leaves.
    """
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    demos = aligned.demos
    finals = [d.values[d.segments[-1].stop - 1] for d in demos]
    lasts = list(dict.fromkeys(d.sequence[-1] for d in demos if d.segments))
    kept: list[Condition] = []
    for action in lasts:
        proposed = _last_action_goal(aligned, action, conditions[action], actor)
        if len(lasts) == 1:
            kept.extend(proposed)
            continue
        common = [c for c in proposed if all(c.holds(float(v[index[c.feature]])) for v in finals)]
        block = aligned.aligned[action].values
        effects = [c for c in proposed if not c.holds(float(block[:, 0, index[c.feature]].mean()))]
        missing = [c for c in effects if c not in common]
        if missing:
            c = missing[0]
            d = next(k for k, v in enumerate(finals) if not c.holds(float(v[index[c.feature]])))
            owner = next(x for x in demos if x.sequence[-1] == action)
            raise LearningError(
                f"{where(demos[d].demo)}: the demonstrations do not end in a common goal: "
                f"{demos[d].demo.label} ends with {demos[d].sequence[-1]}, without the effect of {action} "
                f"(the last action of {owner.demo.label}): {c.feature} in [{c.min:.4g}, {c.max:.4g}] "
                f"is {float(finals[d][index[c.feature]]):.4g} at its end"
            )
        ends = [(k, d.segments[-1].stop - 1) for k, d in enumerate(demos)]
        kept.extend(c for c in common if c not in kept and not order_dependent(aligned, c, ends))
    if not kept:
        return []
    if at_rest:
        kept = where_it_rests(aligned, kept, actor, n_p, margin, contact_radius)
        kept = [g.condition for g in goal_at_rest(aligned, [GoalCondition(c) for c in kept], actor, n_p, margin,
                                                  tolerance_interval)]
    if centred:
        kept = [g.condition for g in goal_centred(aligned, [GoalCondition(c) for c in kept], lasts, actor, n_p,
                                                  margin)]
    columns = [index[c.feature] for c in kept]
    low = np.array([c.min for c in kept])
    high = np.array([c.max for c in kept])
    since = np.mean([in_range_since(d.values[:, columns], d.segments[-1].stop - 1, low, high) / d.values.shape[0]
                     for d in demos], axis=0)
    if not aligned.orders_differ:
        return [GoalCondition(c, float(order)) for c, order in zip(kept, since)]
    # several orders: the mean time mixes them; order by the action that makes each condition true for good
    # (in the order of ``aligned.actions``), so that what one action achieves is checked together
    position = {a: i for i, a in enumerate(aligned.actions)}
    ends = [(k, d.segments[-1].stop - 1) for k, d in enumerate(demos)]
    ranked = []
    for c, order in zip(kept, since):
        makers = sorted({made_true_by(aligned, d, i, c) or "" for d, i in ends}, key=lambda a: position.get(a, -1))
        ranked.append((position.get(makers[-1], -1), float(order), c))
    return [GoalCondition(c, float(rank) + order) for rank, order, c in sorted(ranked, key=lambda r: r[:2])]


def where_it_rests(aligned: AlignedDemonstrations, goal: list[Condition], actor: str = DEFAULT_ACTOR,
                   n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN,
                   contact_radius: float = DEFAULT_CONTACT_RADIUS) -> list[Condition]:
    """The goal without an object's relations to what it does not rest at: the conditions on a pair
    ``(a, b)`` (neither the ``actor``) are left out where the goal also relates ``a`` to a ``c`` and, at
    the end of every demonstration, ``a``'s relation to ``b`` is its relation to ``c`` composed with where
    the scene put ``c`` (:func:`~.action_models.relayed_through`: ``a`` at ``c``, within ``contact_radius``,
    ``c``'s relation to ``b`` as at the start).

    Why. The cup in the bin: its relation to the table's marker is then where the demonstrated scenes had
    the bin stand from that marker, which a new scene changes; it says nothing of the task. Three
    demonstrations whose bins all stood 0.21-0.47 m from the table's marker put ``d_table_cup in [0.211,
    0.475]`` in the goal (tidy, lift style, seed 21, p09 leaving demo4 out); on the demonstration left
    out, whose cup lay 0.15 m from the marker, the tree returned FAILURE before the grasp (learned from all
    four, the goal had no such condition). Not in the paper, whose goal is every post-condition of the
    last action. A pair whose third object moved relative to it (cube1's relation to cube3, through
    cube2, which was carried onto cube1) is kept.
    """
    pairs = list(dict.fromkeys(tuple(feature_objects(c.feature) or ()) for c in goal))
    pairs = [p for p in pairs if len(p) == 2 and actor not in p]
    ends = [(k, max(0, d.segments[-1].stop - max(1, n_p))) for k, d in enumerate(aligned.demos) if d.segments]
    dropped = set()
    for pair in pairs:
        for a, b in (pair, pair[::-1]):
            others = {q for other in pairs if a in other and other != pair for q in other if q != a}
            if any(relayed_through(aligned, a, b, c, ends, n_p, margin, contact_radius) for c in others):
                dropped.add(pair)
    return [c for c in goal if tuple(feature_objects(c.feature) or ()) not in dropped]


def goal_at_rest(aligned: AlignedDemonstrations, goal: list[GoalCondition], actor: str = DEFAULT_ACTOR,
                 n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN,
                 tolerance_interval: bool = DEFAULT_TOLERANCE_INTERVAL, pooled: bool = True) -> list[GoalCondition]:
    """The goal with each bounded height (``dz``) and distance (``d``, its maximum only) between two objects
    (neither the ``actor``) narrowed to the range the demonstrations' end states support
    (:func:`~bt_learner_ros.learning.ranges.end_state_ranges`).

    In the end state nothing is held or moves: an object's height over another resting object is set by
    contact (the cube on the cube under it, the trash on the bottom of its can), not by where a skill
    stopped. Its horizontal offsets (``dx``, ``dy``) and distances (``d``) are not: they are where the
    object was released, and a robot releases elsewhere than the person (the relative margin's case).
    Measured on ``bt-learn simulate --seed 21``, both styles: narrowing every relation between objects
    also left the lift-style trash beside the person's one-sided drops (``dy`` all below 0, the robot's
    at 0) and cost it 3 livelocks; narrowing the heights only keeps trash and tidy as they were.

    A distance (``d``) between the two is narrowed from above only: its maximum becomes the end states'.
    Released elsewhere, an object may rest nearer the other's marker than the person's did (a container's
    marker sits at the centre of its bottom, a support face is convex: the argument of
    :func:`goal_centred`), never farther than they show. Widened by the relative margin, "cube2 on cube1"
    (``d_cube1_cube2`` 0.05 m at rest) reached 0.080 m, the distance at which the carry holds cube2 over
    cube1 before the place: the tree took the carry as achieving the goal's distance, and where a carry
    ended 0.095 m above, the goal failed at the place's start, halted it and redid the pick (seed 21,
    stacking: 9 of the 10 actions the tree skipped on demonstrations it had not seen, leaving one out).
    The new range is the intersection with the learned one: never wider (but for a distance's far side
    with ``pooled``, below), and the end values stay inside it (the goal holds at every demonstration's
    end). The actor's conditions and the open-ended "hand away" conditions are kept as they are.

    With ``pooled``, the far side of a distance also reaches the mean of its end values plus the release
    scatter of the goal's horizontal offsets between objects (``k s + margin``, :func:`goal_centred`): at
    rest a distance varies with where the object was let go of (its height is contact's), by no more than
    the offsets do. Without it, three cups resting 0.031-0.035 m from the bin's marker bounded the goal at
    0.054 m; the cup left out rested at 0.055, over 0.059 at times (tidy, lift style, seed 21, p02 leaving demo4 out),
    and the tree replayed on it redid the cup during the person's paper (replay agreement 0.73; 1.00
    with). Then :func:`exclude_not_yet_at_rest` clips it, as every narrowed condition."""
    narrowed = [g for g in goal if _between_objects(g.condition, actor, ("dz", "d"))
                and g.condition.feature in aligned.feature_names]
    ends = end_state_ranges(aligned, [g.condition.feature for g in narrowed], n_p, margin, tolerance_interval)
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    offsets = [index[g.condition.feature] for g in goal if _between_objects(g.condition, actor, ("dx", "dy"))
               and g.condition.feature in index]
    released = _release_spread(end_samples(aligned, offsets, n_p), margin) if pooled and offsets else None
    spread = released[1] if released is not None else None
    result = []
    for g in goal:
        if g.condition.feature in ends:
            low, high = ends[g.condition.feature]
            c = g.condition
            high = min(c.max, high)
            if feature_kind(c.feature) == "d":  # nearer than at rest is in (above): only the far side
                low = c.min
                if spread is not None:  # released elsewhere within the person's scatter (goal_centred)
                    rest = np.nanmean([np.nanmean(e) for e in end_samples(aligned, [index[c.feature]], n_p)])
                    high = max(high, float(rest) + spread)
            g = replace(g, condition=replace(c, min=max(c.min, low), max=high))
        result.append(g)
    return exclude_not_yet_at_rest(aligned, result, [g.condition.feature for g in narrowed], n_p, margin)


def exclude_not_yet_at_rest(aligned: AlignedDemonstrations, goal: list[GoalCondition], features: list[str],
                            n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN) -> list[GoalCondition]:
    """The goal with the conditions on ``features`` (:func:`goal_at_rest`'s narrowed heights and distances)
    clipped so that each pair's conditions fail where the demonstrations show that pair not yet at rest.

    Discrimination (:func:`~.ranges.exclude_counter_examples`, applied to the goal at rest). The counter-example
    of a pair in a demonstration is the state at the start of its last segment at which the pair lies outside
    its end states' hull (:func:`~.ranges.end_samples`) by more than ``margin`` on one of these features: the
    pair just before it came to rest -- cube2 held over cube1 as the place begins. Where the pair's
    conditions, as a set, accept that state, each of them that can (the state lies more than ``margin``
    beyond its hull) is clipped half-way to it, never closer than ``margin`` to the hull: backchaining expands
    each goal condition on its own, so a set that discriminates only as a whole still lets an achiever of one
    condition stand for the last action. A distance keeps its lower end (nearer than at rest is in).

    Why. The noise allowance of the goal at rest (4 sigma of the resting noise, :func:`~.ranges.end_state_ranges`)
    grows with a noisy recording: one participant's "cube2 on cube1" (stacking, descending style, seed 0,
    p10) rested at 4.4-5.8 cm and allowed up to 8.6 cm in both height and distance, while its places began
    6.8-9.4 cm over cube1, where the carries had left cube2. The carry then achieved the goal in the model, and
    the tree, replayed on the
    demonstration left out, ran the carry again during the person's place (4 of the 21 skipped segments
    of seeds 0 and 21, leaving one out). Only the last not-at-rest state counts: earlier ones (the trash on
    the table before it was picked up, at whatever distance from the table's marker) are where an object
    lay, not how it comes to rest, and a pair whose last not-at-rest state the set already excludes (the
    trash held high over its can before the drop, by its height) is left as it is.
    """
    if not features or not aligned.demos:
        return goal
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    pairs: dict[tuple[str, ...], list[str]] = {}
    for feature in dict.fromkeys(features):
        pairs.setdefault(tuple(sorted(feature_objects(feature) or ())), []).append(feature)
    result = list(goal)
    for names in pairs.values():
        columns = [index[f] for f in names]
        conditions = [next(g.condition for g in result if g.condition.feature == f) for f in names]
        low, high = np.array([c.min for c in conditions]), np.array([c.max for c in conditions])
        shown = np.concatenate(end_samples(aligned, columns, n_p), axis=0)
        is_distance = np.array([feature_kind(f) == "d" for f in names])
        shown_low, shown_high = np.where(is_distance, low, np.nanmin(shown, axis=0)), np.nanmax(shown, axis=0)
        states = []
        for prepared in aligned.demos:
            for segment in reversed(prepared.segments):
                state = segment_start(prepared.values[:, columns], segment.start, segment.stop, n_p)
                if np.any((state > shown_high + margin) | (state < shown_low - margin)):
                    states.append(state)
                    break
        counter = np.array(states, dtype=float).reshape(len(states), len(columns))
        accepted = counter[np.all((counter >= low) & (counter <= high), axis=1)]
        if not accepted.size:
            continue
        bounds = {}  # each feature on its own (a state within the margin of its hull there is left to the others)
        for j, feature in enumerate(names):
            (lo,), (hi,) = exclude_counter_examples(low[j:j + 1], high[j:j + 1], shown_low[j:j + 1],
                                                    shown_high[j:j + 1], accepted[:, j:j + 1], margin)
            if lo > low[j] or hi < high[j]:
                bounds[feature] = (float(lo) if lo > low[j] else -math.inf, float(hi) if hi < high[j] else math.inf)
        result = [replace(g, condition=replace(g.condition, min=max(g.condition.min, bounds[g.condition.feature][0]),
                                               max=min(g.condition.max, bounds[g.condition.feature][1])))
                  if g.condition.feature in bounds else g for g in result]
    return result

def _between_objects(condition: Condition, actor: str, kinds: tuple[str, ...]) -> bool:
    """Whether ``condition`` is a bounded one of ``kinds`` between two objects, neither the ``actor``."""
    return (feature_kind(condition.feature) in kinds and actor not in (feature_objects(condition.feature) or ())
            and math.isfinite(condition.min) and math.isfinite(condition.max))


def _release_spread(per_demo: list[np.ndarray], margin: float) -> tuple[np.ndarray, float] | None:
    """Each offset's mean of the demonstrations' end means, and ``k s + margin`` of :func:`goal_centred`'s
    release scatter, ``s`` pooled over the offsets whose end samples ``per_demo`` holds (each
    demonstration's, (<= n_p, m)); None below one degree of freedom."""
    if len(per_demo) < 2:
        return None
    means = np.array([np.nanmean(e, axis=0) for e in per_demo])
    centre = np.nanmean(means, axis=0)
    deviations = means - centre
    dof = int(np.isfinite(deviations).sum()) - means.shape[1]
    if dof < 1:
        return None
    return centre, tolerance_factor(len(per_demo), dof=dof) * float(np.sqrt(np.nansum(deviations ** 2) / dof)) + margin


def goal_centred(aligned: AlignedDemonstrations, goal: list[GoalCondition], lasts: Sequence[str],
                 actor: str = DEFAULT_ACTOR, n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN,
                 pooled: bool = True) -> list[GoalCondition]:
    """The goal with each horizontal offset (``dx``, ``dy``) between two objects (neither the ``actor``)
    widened to the person's release scatter (with ``pooled``) and to reach the centre of the object it
    rests in or on (offset 0) with the tolerance it has, as far as the goal, as a set, still fails at the
    start of every segment before the last actions (``lasts``). ``n_p``: samples of each demonstration's
    end and of each segment's start. Metres.

    The release scatter. Where an object comes to rest in or on another horizontally is where the person
    let go of it: one person's scatter, the same whichever object they put away and along either axis.
    Each offset's own tolerance interval rests on the spread of a few end values (3 leaving one out of 4),
    which can happen to be tight: one participant's three other cups rested at ``dy_cup_bin`` -0.007 to
    -0.009 (tidy, lift style, seed 0, p02 leaving demo2 out), the goal allowed [-0.028, 0.014], and the cup
    of the demonstration left out rested at 0.010-0.012 -- in the bin (20 cm across), where marker noise
    took it out of the goal during the person's paper, and the tree replayed on it redid the cup (4
    segments skipped). So the offsets share one spread: ``s`` pooled over every widened offset, from its
    deviations from each offset's mean of the demonstrations' end means (``nu = m (n - 1)`` degrees of
    freedom for ``m`` offsets and ``n`` demonstrations), and each range reaches at least its mean
    ``+- k s + margin`` (:func:`~.ranges.tolerance_factor` with ``nu``: 3.13 for 3 demonstrations and 3
    offsets, 2.88 for 4, against 5.85 for one offset's own). There, with the paper's ``dx`` and the cup's
    ``dx`` pooled in, ``dy_cup_bin`` became [-0.047, 0.032].

    Derivation. In the goal an object rests in or on another (the trash in the trashcan, a cube on the
    cube below): a container's marker sits at the centre of its bottom, an object's at its centre, and a
    container or a support face is convex. So if the demonstrations show the object resting at offset
    ``v`` (the values over the last ``n_p`` labelled samples of every demonstration), every offset between
    0 and ``v`` also lies in or on it: what the demonstrations show as "in" is the hull of their end values
    and 0, not only the end values. Where the end values all lie on one side of 0, the range is made to
    reach beyond 0 by the tolerance it has beyond the end values on its far side (the relative margin,
    at least ``margin``): the hull widened alike at both ends. Three drops of one participant all landed
    on one side of the trashcan's centre (``dy_trash_trashcan`` ended in [-0.039, -0.024]), the goal ended
    at -0.002, the robot drops at the centre, marker noise flipped the goal and the tree redid the pick
    from the can. Only the side towards 0 can grow: the far side, and a range that already reaches that
    far beyond 0, stay as learned. The goal's distances and heights are not touched: the offset alone
    reaching 0 accepts no state farther from the centre than the demonstrations' own.

    Discrimination (:func:`~.ranges.exclude_counter_examples`): the counter-examples are the states at
    the start of every segment before a last action (:func:`~.ranges.earlier_starts`: the object not yet
    in place) that the goal's other conditions accept; a widened range is clipped half-way to the
    nearest of them, never below the range it had.
    """
    widened = [k for k, g in enumerate(goal) if _between_objects(g.condition, actor, ("dx", "dy"))]
    if not widened or not aligned.demos:
        return goal
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    columns = [index[goal[k].condition.feature] for k in widened]
    per_demo = end_samples(aligned, columns, n_p)
    ends = np.concatenate(per_demo, axis=0)
    shown_low, shown_high = np.nanmin(ends, axis=0), np.nanmax(ends, axis=0)
    learned_low = np.array([goal[k].condition.min for k in widened])
    learned_high = np.array([goal[k].condition.max for k in widened])
    low, high = learned_low, learned_high
    released = _release_spread(per_demo, margin) if pooled else None
    if released is not None:  # each offset reaches at least its mean +- the scatter
        centre, spread = released
        low, high = np.minimum(low, centre - spread), np.maximum(high, centre + spread)
    below = np.maximum(margin, shown_low - low)  # the tolerance the range has on each side
    above = np.maximum(margin, high - shown_high)
    # end values all on one side of 0: the hull reaches 0, widened there by the far side's tolerance
    new_low = np.where(shown_low > 0, np.minimum(low, -above), low)
    new_high = np.where(shown_high < 0, np.maximum(high, below), high)
    others = [g.condition for k, g in enumerate(goal) if k not in widened]
    other_columns = [index[c.feature] for c in others]
    counter = []
    for action in lasts:
        states = earlier_starts(aligned, action, columns + other_columns, n_p)
        counter.extend(row[:len(columns)] for row in states
                       if all(c.holds(float(v)) for c, v in zip(others, row[len(columns):])))
    if counter:
        new_low, new_high = exclude_counter_examples(new_low, new_high, learned_low, learned_high, np.array(counter),
                                                     margin)
    result = list(goal)
    for j, k in enumerate(widened):
        result[k] = replace(goal[k], condition=replace(goal[k].condition, min=float(new_low[j]),
                                                       max=float(new_high[j])))
    return result


__all__ = ["exclude_not_yet_at_rest", "goal_at_rest", "goal_centred", "goal_conditions", "where_it_rests"]
