"""The STRIPS reading of the learned conditions that backchaining plans in (:mod:`.backchain`).

An action is known by its pre-conditions, its post-conditions and the values it leaves its
post-condition features at (:class:`ActionModel`); the goal is a list of :class:`GoalCondition`. A
state is a mapping feature -> value (metres); running an action sets each of its post-condition
features to its effect value (and each of its side effects, when the learner modelled them), every other
feature keeps its value, and the action completes in one
tick (Colledanchise & Oegren, "Behavior Trees in Robotics and AI", section 3.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from bt_learner_ros.bt.tree import Condition


@dataclass(frozen=True)
class PreCondition:
    """A pre-condition of an action, with what the tree layout needs.

    Attributes:
        condition: the feature range.
        stable: the action's own motion leaves the feature inside the range (re-checked every tick);
            ``False`` = transient, checked once before the action starts.
        order: when the condition became true before the action in the demonstrations (any scale,
            smaller = earlier); the tree checks earlier ones first.
    """

    condition: Condition
    stable: bool = True
    order: float = 0.0


@dataclass(frozen=True)
class GoalCondition:
    """A goal condition and when it became true for good in the demonstrations (smaller = earlier)."""

    condition: Condition
    order: float = 0.0


@dataclass
class ActionModel:
    """What backchaining knows about a demonstrated action.

    Attributes:
        action: the label.
        pre: its pre-conditions.
        post: its post-conditions, feature -> (min, max).
        effects: feature -> the value the action leaves it at (for post-condition features).
        start: feature -> the value the feature has when the action starts in the demonstrations (to
            tell an effect from a feature that stays put); a missing feature counts as changed.
        end: feature -> the value the feature has at the end of the action in the demonstrations (its
            post-condition phase), for every learned feature, post-condition or not.
        order_dependent: features of learned pre-conditions left out of ``pre``: different actions made
            them true in demonstrations of different orders (not needed by the action).
        side_effects: feature -> the value the action leaves it at, for features outside ``post`` that it
            brings to one place (:func:`~.action_models.side_effects`); running the action sets them too.
    """

    action: str
    pre: list[PreCondition] = field(default_factory=list)
    post: dict[str, tuple[float, float]] = field(default_factory=dict)
    effects: dict[str, float] = field(default_factory=dict)
    start: dict[str, float] = field(default_factory=dict)
    end: dict[str, float] = field(default_factory=dict)
    order_dependent: list[str] = field(default_factory=list)
    side_effects: dict[str, float] = field(default_factory=dict)


def holds(condition: Condition, state: Mapping[str, float]) -> bool:
    """Whether ``condition`` holds in ``state`` (feature -> value); a missing feature does not."""
    return condition.holds(state.get(condition.feature, math.nan))


def well_inside(condition: Condition, value: float, margin: float) -> bool:
    """Whether ``value`` lies in ``condition``'s range at least ``margin`` from either end -- with the noise
    margin, within the span of demonstrated values the range was widened from (metres)."""
    return min(value - condition.min, condition.max - value) >= margin - 1e-12


def describe(condition: Condition) -> str:
    """``"<feature> in [min, max]"``, for reasons and messages."""
    return f"{condition.feature} in [{condition.min:.4g}, {condition.max:.4g}]"
