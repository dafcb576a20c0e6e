"""What backchaining knows of each action, from the demonstrations: the action models.

- :func:`action_models` -- per action, its pre-conditions (stable or transient: does the feature stay
  in range while the action runs?, and in which order they became true), its post-conditions and
  effects, and the mean feature values at its start and end (:class:`~bt_learner_ros.learning.backchain.ActionModel`);
- :func:`made_true_by` -- which action made a condition true before a given sample;
- :func:`relayed_through` -- is one object's relation to another, in the demonstrations, its relation to a
  third composed with where the scene put that third (a scene relation, not the task's)?
- :func:`order_dependent` -- with demonstrations in different orders: is a condition made true by different
  actions in different demonstrations (an artefact of the order)?
- :func:`in_range_since` -- the first sample of the run of in-range samples that ends at a given sample.

The goal is :mod:`.goal`'s.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.learning.backchain import ActionModel, PreCondition
from bt_learner_ros.learning.config import (DEFAULT_ACTOR, DEFAULT_CONTACT_RADIUS, DEFAULT_INVARIANT_SHARE,
                                           DEFAULT_MARGIN, DEFAULT_N_P)
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase
from bt_learner_ros.learning.ranges import ActionConditions, segment_start


def in_range_since(series: np.ndarray, index: int, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Per column, the first sample of the run of in-range samples that ends at ``index`` (inclusive).

    Args:
        series: shape (T, m); low, high: shape (m,).

    Returns:
        Shape (m,), sample indices.
    """
    head = series[: index + 1]
    outside = ((head < low) | (head > high))[::-1]  # newest first
    found = outside.any(axis=0)
    newest_outside = index - np.argmax(outside, axis=0)
    return np.where(found, newest_outside + 1, 0)


def action_models(aligned: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                  n_p: int = DEFAULT_N_P, invariant_share: float | None = DEFAULT_INVARIANT_SHARE,
                  actor: str = DEFAULT_ACTOR, model_side_effects: bool = False,
                  margin: float = DEFAULT_MARGIN) -> list[ActionModel]:
    """Backchaining's view of each action: ordered, stable/transient pre-conditions, effects, starts.

    A pre-condition is *stable* (re-checked every tick while the action runs) when its feature stays in
    the range throughout the action in every demonstration; otherwise it is transient (checked once
    before the action starts, see :mod:`~bt_learner_ros.learning.backchain`). With ``invariant_share``,
    stable also requires the feature to stay put during the action: it moves by at most that share of the
    range's width from its value at the action's start -- an invariant of the action (the carried object
    stays in the hand), not a feature the person's motion happened to keep in range (the hand's height
    over the table during a carry, which a robot's higher arc leaves; re-checking it halts the carry
    half-way, every time). Not in the paper. When the demonstrations show the actions in different orders,
    a pre-condition between two objects (not the ``actor``'s: how far the hand is from the cup also says
    it is empty) that different actions make true in different demonstrations (:func:`order_dependent`)
    is left out of the model (``ActionModel.order_dependent``): the orders show the action does not need it.

    Args:
        aligned: the demonstrations on the per-action stretched axis.
        conditions: action -> its learned conditions (:func:`~bt_learner_ros.learning.ranges.condition_ranges`).
        n_p: phase length N_p, stretched samples.
        invariant_share: see above; None = in range is enough (the paper's layout). Default:
            :class:`~bt_learner_ros.learning.config.LearnConfig`'s.
        actor: the hand (its relations are never judged order-dependent); "" = judge every relation.
            Default: :class:`~bt_learner_ros.learning.config.LearnConfig`'s.
        model_side_effects: also give each model the features it brings to one place without selecting
            them (:func:`side_effects`, ``ActionModel.side_effects``); default off, as the paper's model.
        margin: the noise margin of :func:`side_effects`, metres.

    Returns:
        One model per action, in :attr:`~.preprocessing.AlignedDemonstrations.actions` order.
    """
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    used = sorted({f for c in conditions.values() for f in (*c.pre, *c.post)}, key=index.__getitem__)
    models = []
    for action in aligned.actions:
        block = aligned.aligned[action]
        learned = conditions[action]
        names = list(learned.pre)
        pres = []
        if names:
            columns = [index[f] for f in names]
            low = np.array([learned.pre[f][0] for f in names])
            high = np.array([learned.pre[f][1] for f in names])
            during = block.values[:, :, columns]
            stable = np.all((during >= low) & (during <= high), axis=(0, 1))
            if invariant_share is not None:
                # an invariant of the action, not just a feature its motion happened to keep in range
                excursion = np.abs(during - during[:, :1]).max(axis=(0, 1))
                stable &= excursion <= invariant_share * (high - low)
            since = np.mean([
                in_range_since(aligned.demos[d].values[:, columns], seg.start, low, high)
                / aligned.demos[d].values.shape[0]
                for d, seg in block.instances
            ], axis=0)
            pres = [PreCondition(Condition(f, float(lo), float(hi)), bool(st), float(o))
                    for f, lo, hi, st, o in zip(names, low, high, stable, since)]
            starts = [(d, seg.start) for d, seg in block.instances]
            dependent = [p.condition for p in pres if actor not in (feature_objects(p.condition.feature) or ())
                         and order_dependent(aligned, p.condition, starts)]
            pres = [p for p in pres if p.condition not in dependent]
        phase = postcondition_phase(block.length, n_p)
        effects = {f: float(block.values[:, phase, index[f]].mean()) for f in learned.post}
        start = {f: float(block.values[:, 0, index[f]].mean()) for f in used}
        end = {f: float(block.values[:, phase, index[f]].mean()) for f in used}
        models.append(ActionModel(action, pres, dict(learned.post), effects, start, end,
                                  [c.feature for c in dependent] if names else [],
                                  side_effects(block.values, [f for f in used if f not in learned.post], index, n_p,
                                               margin) if model_side_effects else {}))
    return models


def side_effects(values: np.ndarray, features: Sequence[str], index: dict[str, int], n_p: int,
                 margin: float) -> dict[str, float]:
    """The features outside an action's post-conditions that it brings to one place: feature -> the mean
    value it leaves them at (``model_side_effects``; not in the paper, whose STRIPS model keeps every
    feature but the post-conditions as it was).

    Derivation. The model predicts where a feature is after the action; the frame rule (it keeps its value)
    is right for what the action does not move, and wrong for what it moves without selecting it: the
    lift-style reach for the third cube ends at its grasp pose on the table, lower than the second cube's
    marker on the stack, but its post-conditions are about the hand and cube3 only, so the model kept the
    hand where placing cube2 left it, high over cube2. The carry's "hand above cube2" then held in the
    model, stayed a bare leaf of the tree, and failed once the robot's reach had ended (lift-style
    stacking, seed 21, with the per-action contacts of :mod:`.relevance`: 32 of 100 undisturbed runs
    failed, every run of three participants' trees). A feature is such a side effect when the action
    brings it to one place from wherever it was: every instance changes it the same way by more than the
    noise ``margin`` (start: the median of the first ``n_p`` samples; end: the mean of the post-condition
    phase), and the end values of the instances spread less
    than the smallest of those changes and by at most twice the margin -- the end is better known than the
    start, and known to the resolution of the ranges it is checked against (the margin on either side of
    the mean), so the mean end value is a prediction (the hand's height to a cube on the stack after a
    reach to the table); a feature whose end depends on the scene (the hand's distance to the trashcan
    after the reach to the trash) is left to the frame rule. Without the bound on the spread, two
    demonstrations that happened to end alike made the model take the hand's distance to the trashcan as
    known after the reach, and the trees learned leaving one of three out failed at the grasp's start
    (lift-style trash, seed 21: 3 -> 6 skipped actions).

    Args:
        values: the action's instances on its stretched axis, shape (n_instances, L, F), metres.
        features: the candidates (the learned features that are not the action's post-conditions).
        index: feature name -> column.
        n_p: phase length N_p, stretched samples.
        margin: the noise margin, metres.
    """
    if not features or values.shape[0] < 2:
        return {}
    columns = [index[f] for f in features]
    start = np.median(values[:, :max(1, n_p)][:, :, columns], axis=1)
    end = values[:, postcondition_phase(values.shape[1], n_p)][:, :, columns].mean(axis=1)
    delta = end - start  # (n_instances, m)
    same_way = np.all(np.sign(delta) == np.sign(delta.mean(axis=0)), axis=0)
    smallest = np.abs(delta).min(axis=0)
    spread = end.max(axis=0) - end.min(axis=0)
    keep = same_way & (smallest > margin) & (spread < smallest) & (spread <= 2.0 * margin)
    return {f: float(end[:, k].mean()) for k, f in enumerate(features) if keep[k]}


def relayed_through(aligned: AlignedDemonstrations, x: str, b: str, c: str, at: Sequence[tuple[int, int]],
                    n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN,
                    contact_radius: float = DEFAULT_CONTACT_RADIUS) -> bool:
    """Whether ``x``'s relation to ``b`` is, in the demonstrations, its relation to ``c`` composed with where
    the scene put ``c`` from ``b``: at each ``(demonstration, sample)`` of ``at`` (the median of ``n_p``
    samples from there), ``x`` is at ``c`` (``d_x_c`` within ``contact_radius``, the ``task``
    pre-selection's contact, and less than ``d_x_b``), and every feature of
    ``c``'s relation to ``b`` is within twice ``margin`` of its value at the start of the demonstration's
    first segment: two readings of one unmoved relation, each within the noise margin of the truth (the
    camera's 95th-percentile pair error, :data:`~.config.DEFAULT_MARGIN`), differ by at most twice it; a
    lift-style grasp moves the object it lifts by a few centimetres. False where a distance is not among
    the features.

    Why it matters: what a condition on ``(x, b)`` states beyond ``x``'s relation to ``c`` is then where
    the demonstrated scenes had ``c`` stand from ``b`` -- the hand at the cup, the table's marker at
    whatever distance the cup lay from it; the cup in the bin, the bin wherever it stood on the table. A
    new scene puts them elsewhere. The goal (:func:`~.goal.where_it_rests`) and the pre-conditions
    (:mod:`.incidental`, rule 3) leave such conditions out.
    """
    names = list(aligned.feature_names)

    def distance(p: str, q: str) -> int | None:
        return next((names.index(f) for f in (f"d_{p}_{q}", f"d_{q}_{p}") if f in names), None)

    to_b, to_c = distance(x, b), distance(x, c)
    between = [i for i, f in enumerate(names) if set(feature_objects(f) or ()) == {b, c}]
    if to_b is None or to_c is None or not between or not at:
        return False
    for demo, sample in at:
        prepared = aligned.demos[demo]
        if not prepared.segments:
            return False
        state = np.median(prepared.values[sample:sample + max(1, n_p)], axis=0)
        if not (state[to_c] <= contact_radius and state[to_c] < state[to_b]):
            return False
        first = prepared.segments[0]
        start = segment_start(prepared.values[:, between], first.start, first.stop, n_p)
        if not np.all(np.abs(state[between] - start) <= 2.0 * margin):
            return False
    return True


def made_true_by(aligned: AlignedDemonstrations, demo: int, index: int, condition: Condition) -> str | None:
    """Which action made ``condition`` true before sample ``index`` of demonstration ``demo``: the action
    of the last segment that starts before the run of in-range samples ending at ``index`` does.

    Returns ``""`` when it held from the demonstration's first labelled sample on and the demonstration
    shows every action (the scene gave it), ``None`` when it held from the start of a demonstration of a
    subset (a step may have been done before: it says nothing).
    """
    prepared = aligned.demos[demo]
    column = aligned.feature_names.index(condition.feature)
    since = int(in_range_since(prepared.values[:, [column]], index, np.array([condition.min]),
                               np.array([condition.max]))[0])
    if since <= prepared.segments[0].start:
        return "" if set(prepared.sequence) >= set(aligned.actions) else None
    return [s.action for s in prepared.segments if s.start < since][-1]


def order_dependent(aligned: AlignedDemonstrations, condition: Condition,
                    where_needed: Sequence[tuple[int, int]]) -> bool:
    """Whether different actions make ``condition`` true in different demonstrations (:func:`made_true_by`
    at each ``(demonstration, sample)`` of ``where_needed``): when the demonstrations show the actions in
    different orders, such a condition is an artefact of the order -- the hand happens to be as far from
    the cup after dropping the paper as at its rest pose -- not something an action needs or the task
    leaves behind. Only judged when the demonstrated orders differ (False otherwise)."""
    if not aligned.orders_differ:
        return False
    makers = {made_true_by(aligned, d, i, condition) for d, i in where_needed} - {None}
    return len(makers) > 1


