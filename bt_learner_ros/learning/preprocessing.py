"""Preprocessing of demonstrations (paper, sections 2.1 and 2.2).

The steps every condition-selection method shares:

1. :func:`interpolate_missing` -- NaN cells (not observed) are filled by linear interpolation in time;
   before the first / after the last observation the nearest observed value is held. A feature that
   is never observed in a demonstration is an error.
2. :func:`segment` -- a demonstration is cut into its actions by label. A segment is a maximal run of
   samples carrying the same label; unlabelled samples (``""``) belong to no action, and a run of the
   same label interrupted only by unlabelled samples is one segment (a flicker of the labeller).
3. :func:`uniform_scale` / :func:`stretch_to_longest` -- uniform scaling of a series to a given
   length by linear interpolation on the sample index; :func:`stretch_to_longest` stretches whole
   demonstrations to the longest one (used by the correlation pre-selection, section 2.1).
4. :func:`align_actions` -- the time axis used by VAD, SSD and VCA. The paper stretches all
   demonstrations to the longest one; we stretch *per action*: every instance of action ``a`` (its
   segment in each demonstration) is scaled uniformly to the longest instance of ``a``. On this axis
   an action starts and ends at the same stretched time step in every demonstration, so
   ``t_a,start`` and ``t_a,end`` of section 2.2 are well defined and the variance across
   demonstrations at a time step (eq. 2) compares like with like. Stretching whole demonstrations
   would compare the end of a grasp in one demonstration with the middle of a move in another
   whenever participants spend different shares of the demonstration on each action. Because the
   axis is per action, demonstrations may show the actions in different orders, or only some of them
   (a step already done): each action is aligned over the instances it has (:func:`check_sequences`).
5. :func:`precondition_phase` / :func:`postcondition_phase` -- the first / last ``N_p`` stretched
   samples of an action (section 2.2), clipped to the action's length.

:func:`jitter` implements jittering augmentation (additive Gaussian noise on every feature), used by
the paper for the trash task's three demonstrations per participant.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.errors import DatasetError, LearningError


def where(demo: Demonstration) -> str:
    """How error messages name a demonstration: its file when it was read from one, else its label."""
    return demo.source or demo.label


@dataclass(frozen=True)
class Segment:
    """One action of a demonstration: samples ``[start, stop)`` carry label ``action``."""

    action: str
    start: int
    stop: int

    @property
    def length(self) -> int:
        return self.stop - self.start


def interpolate_missing(t: np.ndarray, values: np.ndarray, feature_names: Sequence[str], label: str) -> np.ndarray:
    """Fill NaN cells by linear interpolation in time (section 2.1).

    Args:
        t: sample times, seconds, shape (T,).
        values: feature values, shape (T, F), NaN = not observed.
        feature_names: the F names, for error messages.
        label: the demonstration's label (``participant/name``), for error messages.

    Returns:
        A new array of shape (T, F) without NaN. Before the first and after the last observation of a
        feature its nearest observed value is held.

    Raises:
        DatasetError: a feature is never observed in this demonstration.
    """
    values = np.array(values, dtype=float, copy=True)
    missing = np.isnan(values)
    if not missing.any():
        return values
    never = missing.all(axis=0)
    if never.any():
        names = [feature_names[i] for i in np.flatnonzero(never)]
        raise DatasetError(f"{label}: feature(s) {', '.join(names)} never observed (every cell empty or nan)")
    for column in np.flatnonzero(missing.any(axis=0)):
        observed = ~missing[:, column]
        values[missing[:, column], column] = np.interp(t[missing[:, column]], t[observed], values[observed, column])
    return values


def segment(actions: Sequence[str] | np.ndarray) -> list[Segment]:
    """Cut a label series into action segments, in demonstrated order.

    A segment is a maximal run of one non-empty label; unlabelled samples between two runs of the
    same label are absorbed into one segment, unlabelled samples elsewhere belong to no segment.

    Args:
        actions: the label per sample, shape (T,), ``""`` = none.

    Returns:
        The segments, ``start < stop``, non-overlapping, in order.
    """
    segments: list[Segment] = []
    current: str | None = None
    start = last = 0
    for index, label in enumerate(actions):
        label = str(label) if label is not None else ""
        if not label:
            continue
        if label != current:
            if current is not None:
                segments.append(Segment(current, start, last + 1))
            current, start = label, index
        last = index
    if current is not None:
        segments.append(Segment(current, start, last + 1))
    return segments


def uniform_scale(series: np.ndarray, length: int) -> np.ndarray:
    """Uniform scaling of a series to ``length`` samples by linear interpolation on the index.

    Args:
        series: shape (T, ...) with T >= 1.
        length: the target number of samples, >= 1.

    Returns:
        Shape (length, ...); the first and last samples are kept exactly.
    """
    series = np.asarray(series, dtype=float)
    n = series.shape[0]
    if n == length:
        return series.copy()
    if n == 1:
        return np.repeat(series, length, axis=0)
    position = np.linspace(0.0, n - 1.0, length)
    low = np.minimum(np.floor(position).astype(int), n - 2)
    weight = (position - low).reshape((length,) + (1,) * (series.ndim - 1))
    return series[low] * (1.0 - weight) + series[low + 1] * weight


def stretch_to_longest(series: Sequence[np.ndarray]) -> np.ndarray:
    """Stretch every demonstration's series to the longest one (section 2.1).

    Args:
        series: one array of shape (T_i, F) per demonstration (already without NaN).

    Returns:
        Shape (N_d, T_max, F).
    """
    longest = max(s.shape[0] for s in series)
    return np.stack([uniform_scale(s, longest) for s in series])


def precondition_phase(length: int, n_p: int) -> slice:
    """p_pre(a) = [t_a,start, t_a,start + N_p): the first ``n_p`` samples, clipped to ``length``."""
    return slice(0, max(1, min(n_p, length)))


def postcondition_phase(length: int, n_p: int) -> slice:
    """p_post(a) = [t_a,end - N_p, t_a,end): the last ``n_p`` samples, clipped to ``length``."""
    return slice(length - max(1, min(n_p, length)), length)


@dataclass
class PreparedDemonstration:
    """A demonstration after interpolation and segmentation.

    Attributes:
        demo: the demonstration as read.
        values: feature values without NaN, shape (T, F), metres.
        segments: its action segments in demonstrated order.
    """

    demo: Demonstration
    values: np.ndarray
    segments: list[Segment]

    @property
    def sequence(self) -> list[str]:
        return [s.action for s in self.segments]


@dataclass
class AlignedAction:
    """All instances of one action on the per-action stretched axis.

    Attributes:
        action: the label.
        instances: ``(demonstration index, segment)`` of every instance, in demonstration order.
        values: shape (n_instances, L, F): each instance scaled uniformly to L = the longest instance.
    """

    action: str
    instances: list[tuple[int, Segment]]
    values: np.ndarray

    @property
    def length(self) -> int:
        return int(self.values.shape[1])


def orders_differ(sequences: Sequence[Sequence[str]]) -> bool:
    """Whether two action sequences show their common actions in different orders (an action counts at
    its first instance; each distinct pair of sequences is compared once)."""
    firsts = list(dict.fromkeys(tuple(dict.fromkeys(s)) for s in sequences))
    for i, one in enumerate(firsts):
        for other in firsts[i + 1:]:
            common = set(one) & set(other)
            if [a for a in one if a in common] != [a for a in other if a in common]:
                return True
    return False


@dataclass
class AlignedDemonstrations:
    """The demonstrations prepared for condition selection.

    Attributes:
        feature_names: the F feature names, in column order.
        demos: the prepared demonstrations.
        actions: the action labels in :func:`demonstrated_order` (the demonstrations' common order where
            one exists, else the first demonstration's).
        aligned: per action, its instances on the per-action stretched axis.
    """

    feature_names: list[str]
    demos: list[PreparedDemonstration]
    actions: list[str]
    aligned: dict[str, AlignedAction] = field(default_factory=dict)

    @property
    def n_demonstrations(self) -> int:
        return len(self.demos)

    def initial_values(self) -> np.ndarray:
        """Mean feature values at the first labelled sample of the demonstrations that show every action,
        shape (F,) (of every demonstration when none does: a demonstration of a subset starts where a
        step is already done, not where the task starts)."""
        every = set(self.actions)
        complete = [d for d in self.demos if set(d.sequence) >= every] or self.demos
        return np.mean([d.values[d.segments[0].start] for d in complete], axis=0)

    @property
    def orders_differ(self) -> bool:
        """Whether two demonstrations show their common actions in different orders (computed once per
        distinct pair of sequences: 60 demonstrations of one order cost one comparison)."""
        return orders_differ([d.sequence for d in self.demos])

    def preceding(self) -> dict[str, set[str]]:
        """Action -> the actions that come before it in at least one demonstration."""
        found: dict[str, set[str]] = {a: set() for a in self.actions}
        for demo in self.demos:
            seen: set[str] = set()
            for label in demo.sequence:
                found.setdefault(label, set()).update(seen - {label})
                seen.add(label)
        return found

    def final_values(self) -> np.ndarray:
        """Feature values at the last labelled sample of every demonstration, shape (N_d, F)."""
        return np.stack([d.values[d.segments[-1].stop - 1] for d in self.demos])


def prepare(demos: Sequence[Demonstration], feature_names: Sequence[str] | None = None) -> list[PreparedDemonstration]:
    """Interpolate missing values and segment every demonstration.

    Args:
        demos: the demonstrations; all must have the same feature columns (any order).
        feature_names: the columns to use, in this order; default the first demonstration's.

    Raises:
        LearningError: no demonstrations, or a demonstration lacks one of the features.
        DatasetError: a demonstration without any action, or a feature never observed in one.
    """
    if not demos:
        raise LearningError("no demonstrations given")
    names = list(feature_names) if feature_names is not None else list(demos[0].feature_names)
    prepared: list[PreparedDemonstration] = []
    for demo in demos:
        missing = [n for n in names if n not in demo.feature_names]
        if missing:
            raise LearningError(
                f"{where(demo)}: lacks feature(s) {', '.join(missing)} that {demos[0].label} has; "
                "all demonstrations must have the same feature columns"
            )
        extra = sorted(set(demo.feature_names) - set(names))
        if extra and feature_names is None:
            raise LearningError(
                f"{where(demo)}: has feature(s) {', '.join(extra)} that {demos[0].label} lacks; "
                "all demonstrations must have the same feature columns"
            )
        columns = [demo.feature_names.index(n) for n in names]
        segments = segment(demo.actions)
        if not segments:
            raise DatasetError(f"{where(demo)}: no sample carries an action label")
        values = interpolate_missing(demo.t, demo.values[:, columns], names, where(demo))
        prepared.append(PreparedDemonstration(demo, values, segments))
    return prepared


def demonstrated_order(prepared: Sequence[PreparedDemonstration]) -> list[str]:
    """One order of every demonstrated action, consistent with all demonstrations where one exists.

    Each demonstration says that its actions come in its order (an action repeated within one
    demonstration counts at its first instance). When these precedences admit one order of all actions
    (the demonstrations agree, or some show only a subset), it is that order -- ties broken by first
    appearance, the first demonstration's first; else (the demonstrations show the actions in
    different orders) the first demonstration's order, followed by the actions it lacks in the order
    they first appear in the others. Backchaining does not follow this order; it only breaks ties with
    it (:mod:`~bt_learner_ros.learning.backchain`).
    """
    appearance: list[str] = []
    for demo in prepared:
        for label in demo.sequence:
            if label not in appearance:
                appearance.append(label)
    rank = {a: i for i, a in enumerate(appearance)}
    after: dict[str, set[str]] = {a: set() for a in appearance}
    for demo in prepared:
        firsts = list(dict.fromkeys(demo.sequence))
        for i, a in enumerate(firsts):
            after[a].update(firsts[i + 1:])
    indegree = {a: 0 for a in appearance}
    for a in appearance:
        for b in after[a]:
            indegree[b] += 1
    order: list[str] = []
    ready = sorted((a for a in appearance if indegree[a] == 0), key=rank.__getitem__)
    while ready:
        a = ready.pop(0)
        order.append(a)
        for b in after[a]:
            indegree[b] -= 1
            if indegree[b] == 0:
                ready.append(b)
        ready.sort(key=rank.__getitem__)
    if len(order) == len(appearance):
        return order
    return appearance  # the orders conflict: the first demonstration's, then the rest by appearance


def check_sequences(prepared: Sequence[PreparedDemonstration], min_instances: int = 1) -> list[str]:
    """The actions in :func:`demonstrated_order`, after checking each has enough instances.

    The demonstrations may show the actions in different orders, and some may show only a subset of
    them (a step already done); each action's conditions are learned from all its instances. Whether
    the demonstrations end in a common goal is checked with the learned conditions
    (:func:`~bt_learner_ros.learning.goal.goal_conditions`).

    Args:
        prepared: the demonstrations.
        min_instances: the fewest instances an action needs (VAD, SSD and VCA compare instances: 2).

    Raises:
        LearningError: an action with fewer instances, naming it and the demonstrations that show it.
    """
    order = demonstrated_order(prepared)
    for action in order:
        shown = [p for p in prepared if action in p.sequence]
        count = sum(p.sequence.count(action) for p in shown)
        if count < min_instances:
            raise LearningError(
                f"{where(shown[0].demo)}: action {action} has {count} instance(s) "
                f"(in {', '.join(p.demo.label for p in shown)}), and learning its conditions compares "
                f"instances: it needs at least {min_instances}; demonstrate it again or leave it out "
                f"({len(prepared)} demonstrations: "
                + "; ".join(f"{p.demo.label}: {' > '.join(p.sequence)}" for p in prepared) + ")"
            )
    return order


def align_actions(demos: Sequence[Demonstration], feature_names: Sequence[str] | None = None,
                  min_instances: int = 1) -> AlignedDemonstrations:
    """Interpolate, segment and stretch every action to its longest instance (see the module doc).

    Args:
        demos: the demonstrations (one participant's, typically), in any order of their actions,
            some possibly showing a subset of them.
        feature_names: the columns to use; default the first demonstration's.
        min_instances: the fewest instances every action needs (:func:`check_sequences`).

    Returns:
        The aligned demonstrations; ``aligned[a].values`` has shape (n_instances_a, L_a, F).

    Raises:
        DatasetError, LearningError: see :func:`prepare` and :func:`check_sequences`.
    """
    prepared = prepare(demos, feature_names)
    names = list(feature_names) if feature_names is not None else list(demos[0].feature_names)
    order = check_sequences(prepared, min_instances)
    result = AlignedDemonstrations(names, prepared, order)
    for action in order:
        instances = [(i, s) for i, p in enumerate(prepared) for s in p.segments if s.action == action]
        longest = max(s.length for _, s in instances)
        stacked = np.stack([uniform_scale(prepared[i].values[s.start:s.stop], longest) for i, s in instances])
        result.aligned[action] = AlignedAction(action, instances, stacked)
    return result


def jitter(demos: Sequence[Demonstration], copies: int, sigma: float, seed: int = 0) -> list[Demonstration]:
    """Jittering augmentation: the demonstrations plus ``copies`` noisy copies of each.

    Each copy adds independent Gaussian noise N(0, sigma^2) to every feature value (NaN stays NaN);
    times and labels are kept. Copies are named ``<name>~jitter<k>``.

    Args:
        demos: the demonstrations.
        copies: extra copies per demonstration, >= 0.
        sigma: noise standard deviation, metres, >= 0.
        seed: seed of the random generator (same seed, same copies).
    """
    if copies < 0:
        raise LearningError(f"jitter copies must be >= 0, got {copies}")
    if not sigma >= 0:
        raise LearningError(f"jitter sigma must be >= 0 metres, got {sigma}")
    rng = np.random.default_rng(seed)
    result = list(demos)
    for demo in demos:
        for k in range(1, copies + 1):
            noisy = demo.values + rng.normal(0.0, sigma, size=demo.values.shape)
            result.append(Demonstration(demo.participant, f"{demo.name}~jitter{k}", demo.t.copy(), demo.actions.copy(),
                                        list(demo.feature_names), noisy))
    return result
