"""What backchaining knows of each action, from the demonstrations: the action models and the goal.

- :func:`action_models` -- per action, its pre-conditions (stable or transient: does the feature stay
  in range while the action runs?, and in which order they became true), its post-conditions and
  effects, and the mean feature values at its start and end (:class:`~bt_learner_ros.learning.backchain.ActionModel`);
- :func:`goal_conditions` -- the goal: the last action's post-conditions (they hold at the end of every
  demonstration), ordered by when they became true for good;
- :func:`in_range_since` -- the first sample of the run of in-range samples that ends at a given sample.
"""

from __future__ import annotations

import numpy as np

from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.learning.backchain import ActionModel, GoalCondition, PreCondition
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase
from bt_learner_ros.learning.ranges import ActionConditions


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
                  n_p: int) -> list[ActionModel]:
    """Backchaining's view of each action: ordered, stable/transient pre-conditions, effects, starts.

    Args:
        aligned: the demonstrations on the per-action stretched axis.
        conditions: action -> its learned conditions (:func:`~bt_learner_ros.learning.ranges.condition_ranges`).
        n_p: phase length N_p, stretched samples.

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


def goal_conditions(aligned: AlignedDemonstrations, conditions: dict[str, ActionConditions]) -> list[GoalCondition]:
    """The last action's post-conditions, ordered by when they became true for good."""
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    last = conditions[aligned.actions[-1]] if aligned.actions else ActionConditions("")
    goal = []
    names = list(last.post)
    if not names:
        return []
    columns = [index[f] for f in names]
    low = np.array([last.post[f][0] for f in names])
    high = np.array([last.post[f][1] for f in names])
    since = np.mean([in_range_since(d.values[:, columns], d.segments[-1].stop - 1, low, high) / d.values.shape[0]
                     for d in aligned.demos], axis=0)
    for feature, lo, hi, order in zip(names, low, high, since):
        goal.append(GoalCondition(Condition(feature, float(lo), float(hi)), float(order)))
    return goal
