"""The ranges of the learned conditions (paper, eq. 1): ``[min, max]`` of each selected feature over its phase.

:class:`ActionConditions` holds one action's learned pre- and post-conditions; :func:`condition_ranges`
computes them from the features the selector chose, widened by a margin (metres) that tolerates sensor
noise at run time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bt_learner_ros.data.features import parse_feature
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.config import (
    DEFAULT_MARGIN,
    DEFAULT_N_P,
    DEFAULT_RELATIVE_MARGIN,
    DEFAULT_TOLERANCE_INTERVAL,
)
from bt_learner_ros.learning.preprocessing import AlignedDemonstrations, postcondition_phase, precondition_phase


@dataclass
class ActionConditions:
    """The learned conditions of one action (eq. 1): ``feature -> (min, max)``, metres."""

    action: str
    pre: dict[str, tuple[float, float]] = field(default_factory=dict)
    post: dict[str, tuple[float, float]] = field(default_factory=dict)


TOLERANCE_COVERAGE = 0.9
"""Share of a person's (or robot's) outcomes a tolerance interval is to cover (see :func:`tolerance_factor`)."""
TOLERANCE_CONFIDENCE = 0.9
"""Confidence with which it covers them."""


def tolerance_factor(n: int, coverage: float = TOLERANCE_COVERAGE, confidence: float = TOLERANCE_CONFIDENCE) -> float:
    """k of the two-sided normal tolerance interval ``mean +- k s`` from ``n`` samples (Howe 1969):
    ``k = sqrt((n - 1) (1 + 1/n) z^2 / chi2_{1-confidence}(n - 1))``, z the ``(1 + coverage) / 2``
    normal quantile. 5.85 for 3 samples, 3.13 for 6, 2.1 for 20 (90 % / 90 %); 0 below 2 samples."""
    from scipy.special import chdtri, ndtri  # the quantiles without importing all of scipy.stats

    if n < 2:
        return 0.0
    z = ndtri(0.5 * (1.0 + coverage))
    lower = chdtri(n - 1, confidence)  # the chi-square quantile with 1 - confidence below it
    return float(np.sqrt((n - 1) * (1.0 + 1.0 / n) * z * z / lower))


def condition_ranges(aligned: AlignedDemonstrations, pre: dict[str, list[str]], post: dict[str, list[str]],
                     n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN,
                     relative_margin: float = DEFAULT_RELATIVE_MARGIN,
                     tolerance_interval: bool = DEFAULT_TOLERANCE_INTERVAL) -> dict[str, ActionConditions]:
    """The ranges of eq. (1): ``[min - m, max + m]`` of each selected feature over its phase.

    The defaults are :class:`~bt_learner_ros.learning.config.LearnConfig`'s (as :func:`~.pipeline.learn`
    calls it); the paper's ranges are ``relative_margin=0, tolerance_interval=False``
    (:data:`~bt_learner_ros.learning.config.PAPER_STEPS`).

    ``m = max(margin, relative_margin * s)``: with ``relative_margin = 0`` (the paper's ranges) a fixed
    margin for sensor noise; above, a tolerance that grows with the scale ``s`` of the relation -- the
    mean distance between the feature's two objects over the phase (``d_<a>_<b>``; ``|value|`` for a
    feature without one). Not in the paper: a person's and a robot's motions differ by more than a
    person's own repetitions do, and by more the farther apart the two objects are (the hand 8 cm over the
    trash is placed to a centimetre, a carried object 30 cm over a container to several), so ranges as
    tight as one person's spread stop a robot whose skill ends a little elsewhere.

    Args:
        aligned: the demonstrations on the per-action stretched axis.
        pre, post: action -> selected feature names.
        n_p: phase length N_p, stretched samples.
        margin: metres added on both sides (>= 0).
        relative_margin: the tolerance's share of the relation's distance (>= 0).
        tolerance_interval: also widen each range to the tolerance interval ``mean +- k s`` of the
            instances' phase means (:func:`tolerance_factor` of the number of instances): the range a
            few demonstrations support for the outcomes of the action *in general* (the paper's min/max
            of three demonstrations covers those three). Not in the paper.

    Returns:
        action -> its conditions, in demonstrated order.
    """
    if margin < 0:
        raise LearningError(f"range margin must be >= 0 metres, got {margin}")
    if relative_margin < 0:
        raise LearningError(f"relative range margin must be >= 0, got {relative_margin}")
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
            tolerance = np.full(len(names), float(margin))
            if relative_margin > 0:
                scale = np.abs(window).mean(axis=(0, 1))
                for k, name in enumerate(names):
                    parsed = parse_feature(name)
                    distance = parsed.distance if parsed is not None else ""
                    if distance in index:
                        scale[k] = float(block.values[:, phase, index[distance]].mean())
                tolerance = np.maximum(tolerance, relative_margin * scale)
            lows = window.min(axis=(0, 1)) - tolerance
            highs = window.max(axis=(0, 1)) + tolerance
            if tolerance_interval and window.shape[0] > 1:
                means = window.mean(axis=1)  # (n_instances, m)
                centre = means.mean(axis=0)
                spread = tolerance_factor(window.shape[0]) * means.std(axis=0, ddof=1)
                lows = np.minimum(lows, centre - spread - margin)
                highs = np.maximum(highs, centre + spread + margin)
            for name, low, high in zip(names, lows, highs):
                target[name] = (float(low), float(high))
        result[action] = conditions
    return result
