"""The ranges of the learned conditions (paper, eq. 1): ``[min, max]`` of each selected feature over its phase.

:class:`ActionConditions` holds one action's learned pre- and post-conditions; :func:`condition_ranges`
computes them from the features the selector chose, widened by a margin (metres) that tolerates sensor
noise at run time.

**Ranges that discriminate** (``discriminate=True``, the default of :class:`~.config.LearnConfig`; not in
the paper). A condition exists to tell two states apart. The demonstrations show the state it must
*not* accept for free: every start of the action that achieves it is an example of "not yet done".

- For a post-condition of action ``a`` the counter-examples are the feature's values at the start of
  ``a`` (its pre-condition phase, the median of each instance).
- For a pre-condition of ``a`` they are the values at the start of the action that brought the feature
  into the demonstrated range before ``a`` (:func:`achiever_starts`: the latest earlier segment of the
  same demonstration that starts outside that range), in every instance of ``a``.

The widening for robot/human differences (``relative_margin``, ``tolerance_interval``) may then reach
at most half-way from the demonstrated extreme to the nearest counter-example on that side: the
maximum-margin boundary between the demonstrated values and the nearest "not yet" (the boundary a
linear support-vector machine puts between the two sets in one dimension; either side is equally far
from what was shown, so neither the person's outcome nor the state before the action is favoured). It
applies to every feature kind (``d``, ``dx``, ``dy``, ``dz``) and to pre- and post-conditions alike.
Counter-examples inside the demonstrated ``[min, max]`` (a feature the action leaves where it was)
say nothing and are ignored; the noise ``margin`` stays (the range is never narrower than the paper's
``[min - margin, max + margin]``). Where the widening rules and discrimination disagree, discrimination
wins: three grasps 7 mm apart widen "held" (the hand 4 cm from the trash) to +-4 cm by the tolerance
interval of three instances, which also accepts the hand still 8.5 cm above the trash at the grasp's
start -- clipped half-way, "held" ends at 6.6 cm and the tree no longer skips the grasp.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bt_learner_ros.data.features import parse_feature
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.config import (
    DEFAULT_DISCRIMINATE,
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
"""Share of a person's (or robot's) outcomes a tolerance interval is to cover (see :func:`tolerance_factor`).

Derivation: a condition checks where an action leaves a feature; the robot's outcome is one more draw
from a spread like the person's (but for an offset, which the relative margin takes). Nine in ten such
outcomes accepted means a run that needs the four checks of a pick-and-place to pass at once passes
them with 0.9^4 = 0.66 at the least -- and the interval is only a lower bound of the tolerance: the
relative margin (0.5 of the distance) is the wider of the two for every relation farther than a few
centimetres, and the discriminating clip bounds both wherever they would reach a state before the
action. 0.9 / 0.9 is the usual engineering choice (Howe 1969's tables), not a tuned value."""
TOLERANCE_CONFIDENCE = 0.9
"""Confidence with which it covers them (see :data:`TOLERANCE_COVERAGE`)."""


def tolerance_factor(n: int, coverage: float = TOLERANCE_COVERAGE, confidence: float = TOLERANCE_CONFIDENCE,
                     dof: int | None = None) -> float:
    """k of the two-sided normal tolerance interval ``mean +- k s`` from ``n`` samples (Howe 1969):
    ``k = sqrt(nu (1 + 1/n) z^2 / chi2_{1-confidence}(nu))``, z the ``(1 + coverage) / 2`` normal quantile
    and ``nu`` the degrees of freedom of ``s``: ``n - 1`` (the default), more where ``s`` is pooled over
    several features with one spread. 5.85 for 3 samples, 3.13 for 6, 2.1 for 20 (90 % / 90 %); 3 samples
    with ``s`` pooled over 4 features (``nu = 8``): 2.88. 0 below 2 samples."""
    from scipy.special import chdtri, ndtri  # the quantiles without importing all of scipy.stats

    nu = n - 1 if dof is None else dof
    if n < 2 or nu < 1:
        return 0.0
    z = ndtri(0.5 * (1.0 + coverage))
    lower = chdtri(nu, confidence)  # the chi-square quantile with 1 - confidence below it
    return float(np.sqrt(nu * (1.0 + 1.0 / n) * z * z / lower))


def segment_start(values: np.ndarray, start: int, stop: int, n_p: int) -> np.ndarray:
    """The value of each column at the start of a segment: the median of its first ``n_p`` samples, (m,)."""
    return np.median(values[start:start + max(1, min(n_p, stop - start))], axis=0)


def action_starts(aligned: AlignedDemonstrations, action: str, columns: list[int], n_p: int) -> np.ndarray:
    """The counter-examples of ``action``'s post-conditions: each instance's state at its start (the median of
    its pre-condition phase on the stretched axis), shape (n_instances, m), metres."""
    block = aligned.aligned[action].values
    return np.median(block[:, precondition_phase(block.shape[1], n_p)][:, :, columns], axis=1)


def earlier_starts(aligned: AlignedDemonstrations, action: str, columns: list[int], n_p: int) -> np.ndarray:
    """The counter-examples of ``action``'s pre-conditions: for every instance of ``action``, the state at the
    start of every earlier segment of the same demonstration (before the actions that brought the
    features to where ``action`` found them ran), shape (n, m), metres."""
    rows = []
    for d, segment in aligned.aligned[action].instances:
        prepared = aligned.demos[d]
        rows.extend(segment_start(prepared.values[:, columns], s.start, s.stop, n_p)
                    for s in prepared.segments if s.stop <= segment.start)
    return np.array(rows, dtype=float).reshape(len(rows), len(columns))


def _exclusion_ratios(state: np.ndarray, low: np.ndarray, high: np.ndarray, shown_low: np.ndarray,
                      shown_high: np.ndarray, margin: float) -> np.ndarray:
    """Per feature, how far ``state`` lies beyond the demonstrated range as a share of the widening on that
    side; -inf where it lies within ``margin`` of the demonstrated range (that feature cannot exclude it)."""
    above = state - shown_high
    below = shown_low - state
    ratio = np.full(state.shape, -np.inf)
    up, down = above > margin, below > margin
    ratio[up] = above[up] / np.maximum(high[up] - shown_high[up], 1e-12)
    ratio[down] = below[down] / np.maximum(shown_low[down] - low[down], 1e-12)
    return ratio


def exclude_counter_examples(low: np.ndarray, high: np.ndarray, shown_low: np.ndarray, shown_high: np.ndarray,
                             counter_examples: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Clip the widened ranges ``[low, high]`` (shape (m,)) of one condition set until no counter-example
    state (rows of shape (n, m)) lies inside all of them (module doc).

    A counter-example the set already excludes with the maximum margin is left alone: on some feature the
    range ends at most half-way from the demonstrated extreme to it (it lies at least twice the widening
    beyond the demonstrated range; a range that stops short of a counter-example but beyond half-way
    excludes it from the demonstrated values, not from a new demonstration's, whose "not yet" may lie
    nearer). Otherwise the feature on which it lies
    farthest beyond the demonstrated range ``[shown_low, shown_high]``, relative to the widening on that
    side, is clipped to half-way between the demonstrated extreme and the counter-example (the
    maximum-margin boundary; that choice gives up the smallest share of a widening), but never closer
    than ``margin`` to the demonstrated extreme. A counter-example within ``margin`` of the demonstrated
    range on every feature cannot be excluded and is left (the set does not discriminate it, see
    :mod:`~bt_learner_ros.learning.effects`). Metres; returns new arrays.
    """
    low, high = np.array(low, dtype=float), np.array(high, dtype=float)
    states = np.asarray(counter_examples, dtype=float).reshape(-1, low.size)
    # the hardest to exclude first (in one dimension: the nearest), so that each clip is half-way to it
    order = np.argsort([np.max(_exclusion_ratios(x, low, high, shown_low, shown_high, margin)) for x in states],
                       kind="stable")
    for state in states[order]:
        if np.isnan(state).any():
            continue  # a state not fully seen says nothing (NaN counts as excluded)
        ratio = _exclusion_ratios(state, low, high, shown_low, shown_high, margin)
        if not np.isfinite(ratio).any() or np.max(ratio) >= 2.0:
            continue  # excluded, by a range that ends at most half-way to it on some feature
        k = int(np.argmax(ratio))
        if state[k] > shown_high[k]:
            high[k] = max(0.5 * (shown_high[k] + state[k]), shown_high[k] + margin)
        else:
            low[k] = min(0.5 * (shown_low[k] + state[k]), shown_low[k] - margin)
    return low, high


def condition_ranges(aligned: AlignedDemonstrations, pre: dict[str, list[str]], post: dict[str, list[str]],
                     n_p: int = DEFAULT_N_P, margin: float = DEFAULT_MARGIN,
                     relative_margin: float = DEFAULT_RELATIVE_MARGIN,
                     tolerance_interval: bool = DEFAULT_TOLERANCE_INTERVAL,
                     discriminate: bool = DEFAULT_DISCRIMINATE) -> dict[str, ActionConditions]:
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
        discriminate: widen only as far as the range still excludes the counter-examples (module doc:
            the values before the achieving action started). Not in the paper.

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
            if discriminate:
                counter = (action_starts(aligned, action, columns, n_p) if target is conditions.post
                           else earlier_starts(aligned, action, columns, n_p))
                lows, highs = exclude_counter_examples(lows, highs, window.min(axis=(0, 1)),
                                                       window.max(axis=(0, 1)), counter, margin)
            for name, low, high in zip(names, lows, highs):
                target[name] = (float(low), float(high))
        result[action] = conditions
    return result


GOAL_NOISE_Z = 4.0
"""Standard deviations of the marker noise by which a goal range reaches beyond the end states shown.

Derivation: the goal is checked at every tick of a run (10 Hz, runs up to 60 s: 600 ticks), and one tick
with a condition out of range makes a reactive tree redo an achiever (the cup taken back out of the bin
it rests in). For a condition to stay in range through a whole run with 95 %, one tick may leave it with
at most 0.05 / 600 = 8e-5, the two-sided normal tail beyond 3.9 standard deviations: 4. The noise is the
recording's own (the samples' spread about each demonstration's end value, the objects at rest), but never
taken below ``margin / MARGIN_QUANTILE_Z`` (:data:`MARGIN_QUANTILE_Z`): the camera the robot runs with is
not the one that recorded the demonstrations (or not in the same light), and a recording quieter than the
camera the margin is designed for must not make the goal assume less noise than that.

Measured with that floor (``bt-learn simulate --task T --style S --seed K``, ``bt-learn evaluate DATASET
--seed K``, default column, 3 tasks x 2 styles x seeds 0, 21 and 7): the simulated recordings have 1-3 mm of
marker noise per participant and the runs 2 mm. Stacking descend, seed 7, p02 recorded with little noise:
"cube2 on cube1" ended at 0.0596 m, 9.6 mm over the stacked 0.050 m, and one tick that read 0.060 during
the reach for cube3 made the tree grasp cube2 on the stack again, then try the reach with the hand full 32
times (a livelock, undisturbed and perturbed). With the floor: livelocks 1+1 -> 0+0 there, exec/exec+p
0.97/0.98 -> 0.98/0.99; leaving one out, stacking lift seed 0 agreement 0.98 -> 1.00 and skipped 1 -> 0,
tidy descend seed 0 skipped 3 -> 2, seed 21 agreement 0.95 -> 0.97; every other exec, exec+p, livelock
and skipped figure unchanged; N_nbt -7 to +6."""
MARGIN_QUANTILE_Z = 1.959963984540054
"""The margin bounds the camera's 95th-percentile pair-distance error (:data:`~.config.DEFAULT_MARGIN`): for
normal errors a standard deviation of at most ``margin / 1.96`` (2.6 mm for the default 5 mm), the least
noise a goal range allows for (:data:`GOAL_NOISE_Z`)."""


def end_samples(aligned: AlignedDemonstrations, columns: list[int], n_p: int = DEFAULT_N_P) -> list[np.ndarray]:
    """Each demonstration's last ``n_p`` labelled samples of ``columns``: its end state, (<= n_p, m) each."""
    ends = []
    for prepared in aligned.demos:
        stop = prepared.segments[-1].stop if prepared.segments else prepared.values.shape[0]
        ends.append(prepared.values[max(0, stop - max(1, n_p)):stop][:, columns])
    return ends


def end_state_ranges(aligned: AlignedDemonstrations, features: list[str], n_p: int = DEFAULT_N_P,
                     margin: float = DEFAULT_MARGIN, tolerance_interval: bool = DEFAULT_TOLERANCE_INTERVAL
                     ) -> dict[str, tuple[float, float]]:
    """The ranges the demonstrations' end states support: ``feature -> (min, max)``, metres.

    **The goal at rest** (``rest_goal=True``, the default of :class:`~.config.LearnConfig`; not in the
    paper). The relative margin of :func:`condition_ranges` tolerates a robot whose skill *ends
    elsewhere* than the person's hand, by more the farther apart the two objects are. In the end state
    of the task nothing is held and nothing moves: how two objects rest against each other (a cube on
    the cube under it: 5 cm between the markers, whatever the hand did) is set by contact, not by where
    a skill stopped, and the demonstrations show it directly. Widened by 50 % of that 5 cm, "cube3 on
    cube2" (``dz_cube2_cube3`` 0.050 m) accepted 0.085 m -- the robot's cube held 3.5 cm over the stack
    at the end of its carry, before the place -- and the tree returned SUCCESS with the cube in the
    hand. So a goal height (``dz``) between two objects (not the actor; the selection is
    :func:`~.goal.goal_at_rest`'s) gets the range of its values over the
    last ``n_p`` labelled samples of every demonstration, ``[min - w, max + w]`` with ``w`` the larger of
    ``margin`` and :data:`GOAL_NOISE_Z` times the marker noise those samples show (at least ``margin / 1.96``,
    :data:`MARGIN_QUANTILE_Z`), widened (with
    ``tolerance_interval``) to the tolerance interval ``mean +- k s`` of the demonstrations' end means
    (:func:`tolerance_factor` of their number): the person's spread generalised, without the distance
    term. The caller intersects it with the learned post-condition range (it never widens that), then clips it
    where it would accept the pair's state just before it came to rest
    (:func:`~.goal.exclude_not_yet_at_rest`).

    Args:
        aligned: the recorded demonstrations.
        features: the goal's features between objects.
        n_p: samples of each demonstration's end, N_p.
        margin: the noise margin, metres.
        tolerance_interval: also widen to the tolerance interval of the end means.
    """
    index = {n: i for i, n in enumerate(aligned.feature_names)}
    ranges: dict[str, tuple[float, float]] = {}
    if not features or not aligned.demos:
        return ranges
    ends = end_samples(aligned, [index[f] for f in features], n_p)
    samples = np.concatenate(ends, axis=0)
    means = np.array([np.nanmean(e, axis=0) for e in ends])
    residuals = np.concatenate([e - m for e, m in zip(ends, means)], axis=0)
    dof = max(1, int(np.isfinite(residuals).sum(axis=0).min()) - len(ends))
    noise = np.sqrt(np.nansum(residuals ** 2, axis=0) / dof)  # the marker noise of each feature at rest
    noise = np.maximum(noise, margin / MARGIN_QUANTILE_Z)  # never less than the camera the margin allows for
    widening = np.maximum(margin, GOAL_NOISE_Z * noise)
    low = np.nanmin(samples, axis=0) - widening
    high = np.nanmax(samples, axis=0) + widening
    if tolerance_interval and len(ends) > 1:
        centre = means.mean(axis=0)
        spread = tolerance_factor(len(ends)) * means.std(axis=0, ddof=1)
        low = np.minimum(low, centre - spread - widening)
        high = np.maximum(high, centre + spread + widening)
    for name, lo, hi in zip(features, low, high):
        ranges[name] = (float(lo), float(hi))
    return ranges
