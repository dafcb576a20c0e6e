"""The ranges of the learned conditions (paper, eq. 1): ``[min, max]`` of each selected feature over its phase.

:class:`ActionConditions` holds one action's learned pre- and post-conditions; :func:`condition_ranges`
computes them from the features the selector chose, widened by a margin (metres) that tolerates sensor
noise at run time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.config import DEFAULT_MARGIN, DEFAULT_N_P
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase, precondition_phase


@dataclass
class ActionConditions:
    """The learned conditions of one action (eq. 1): ``feature -> (min, max)``, metres."""

    action: str
    pre: dict[str, tuple[float, float]] = field(default_factory=dict)
    post: dict[str, tuple[float, float]] = field(default_factory=dict)


def condition_ranges(aligned: AlignedDemonstrations, pre: dict[str, list[str]], post: dict[str, list[str]],
                     n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN) -> dict[str, ActionConditions]:
    """The ranges of eq. (1): ``[min - margin, max + margin]`` of each selected feature over its phase.

    Args:
        aligned: the demonstrations on the per-action stretched axis.
        pre, post: action -> selected feature names.
        n_p: phase length N_p, stretched samples.
        margin: metres added on both sides (>= 0).

    Returns:
        action -> its conditions, in demonstrated order.
    """
    if margin < 0:
        raise LearningError(f"range margin must be >= 0 metres, got {margin}")
    result: dict[str, ActionConditions] = {}
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    for action in aligned.actions:
        block = aligned.aligned[action]
        conditions = ActionConditions(action)
        for names, phase, target in ((pre.get(action, []), precondition_phase(block.length, n_p), conditions.pre),
                                     (post.get(action, []), postcondition_phase(block.length, n_p), conditions.post)):
            if not names:
                continue
            columns = [index[n] for n in names]
            window = block.values[:, phase][:, :, columns]
            lows = window.min(axis=(0, 1)) - margin
            highs = window.max(axis=(0, 1)) + margin
            for name, low, high in zip(names, lows, highs):
                target[name] = (float(low), float(high))
        result[action] = conditions
    return result
