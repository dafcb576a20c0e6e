"""What backchaining knows of each action, from the demonstrations: the action models and the goal.

- :func:`action_models` -- per action, its pre-conditions (stable or transient: does the feature stay
  in range while the action runs?, and in which order they became true), its post-conditions and
  effects, and the mean feature values at its start and end (:class:`~bt_learner_ros.learning.backchain.ActionModel`);
- :func:`goal_conditions` -- the goal: the last action's post-conditions (they hold at the end of every
  demonstration), ordered by when they became true for good;
- :func:`in_range_since` -- the first sample of the run of in-range samples that ends at a given sample.
"""

from __future__ import annotations

import math

import numpy as np

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.learning.backchain import ActionModel, GoalCondition, PreCondition
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase
from bt_learner_ros.learning.ranges import ActionConditions
from bt_learner_ros.learning.relevance import feature_objects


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
                  n_p: int, invariant_share: float | None = None) -> list[ActionModel]:
    """Backchaining's view of each action: ordered, stable/transient pre-conditions, effects, starts.

    A pre-condition is *stable* (re-checked every tick while the action runs) when its feature stays in
    the range throughout the action in every demonstration; otherwise it is transient (checked once
    before the action starts, see :mod:`~bt_learner_ros.learning.backchain`). With ``invariant_share``,
    stable also requires the feature to stay put during the action: it moves by at most that share of the
    range's width from its value at the action's start -- an invariant of the action (the carried object
    stays in the hand), not a feature the person's motion happened to keep in range (the hand's height
    over the table during a carry, which a robot's higher arc leaves; re-checking it halts the carry
    half-way, every time). Not in the paper.

    Args:
        aligned: the demonstrations on the per-action stretched axis.
        conditions: action -> its learned conditions (:func:`~bt_learner_ros.learning.ranges.condition_ranges`).
        n_p: phase length N_p, stretched samples.
        invariant_share: see above; None = in range is enough.

    Returns:
        One model per action, in demonstrated order.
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
        phase = postcondition_phase(block.length, n_p)
        effects = {f: float(block.values[:, phase, index[f]].mean()) for f in learned.post}
        start = {f: float(block.values[:, 0, index[f]].mean()) for f in used}
        end = {f: float(block.values[:, phase, index[f]].mean()) for f in used}
        models.append(ActionModel(action, pres, dict(learned.post), effects, start, end))
    return models


def goal_conditions(aligned: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                    actor: str = "") -> list[GoalCondition]:
    """The last action's post-conditions, ordered by when they became true for good.

    With an ``actor`` (the hand), the goal is the state of the world the task leaves behind: the
    post-conditions on the actor's relations are left out -- where exactly the demonstrator's hand went
    afterwards is not part of the task, and a robot's hand retreats elsewhere. Unless the last action
    changes nothing else (every other post-condition already held when it started: it only lets go and
    withdraws the hand): then its effect is kept as the actor's distances ``d_<actor>_<x>`` as "at least"
    conditions (``[min, inf]``: the hand has let go and is away), or backchaining would leave the last
    action out. Not in the paper, whose goal is every post-condition of the last action.
    """
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    last = conditions[aligned.actions[-1]] if aligned.actions else ActionConditions("")
    goal = []
    names = list(last.post)
    open_ended: set[str] = set()
    if actor:
        world = [n for n in names if actor not in (feature_objects(n) or ())]
        if world:
            block = aligned.aligned[aligned.actions[-1]]
            start = block.values[:, 0, [index[f] for f in world]].mean(axis=0)
            changes = any(not last.post[f][0] <= v <= last.post[f][1] for f, v in zip(world, start))
            if not changes:
                open_ended = {n for n in names if n not in world and n.startswith("d_")}
            names = [n for n in names if n in world or n in open_ended]
    if not names:
        return []
    columns = [index[f] for f in names]
    low = np.array([last.post[f][0] for f in names])
    high = np.array([math.inf if f in open_ended else last.post[f][1] for f in names])
    since = np.mean([in_range_since(d.values[:, columns], d.segments[-1].stop - 1, low, high) / d.values.shape[0]
                     for d in aligned.demos], axis=0)
    for feature, lo, hi, order in zip(names, low, high, since):
        goal.append(GoalCondition(Condition(feature, float(lo), float(hi)), float(order)))
    return goal
