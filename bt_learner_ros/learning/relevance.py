"""Task-relevance pre-selection: keep the features of the objects the demonstrations interact with.

Not in the paper -- added beside its two pre-selections (Decision-Tree rules, correlation clustering) as
``preselect="task"``, the default of ``bt-learn learn``. Why it departs: variance-based selectors take
every feature that is *consistent* across demonstrations, and the relations of a moving object to a
static object the task never uses (a lamp, a mug) are as consistent as its relation to the trashcan it
is carried to -- from a few demonstrations in one room, nothing in the variances tells them apart. The
trees then check the trash's offset to the lamp, and fail when the lamp stands elsewhere. What does
tell them apart is *interaction*: the hand touches the trash, the trash lands in the trashcan, a cube
lands on a cube; nothing ever comes near the lamp.

The rule, on the feature names of the perception contract (``d_<a>_<b>``, ``dx_<a>_<b>``, ...; read by
:func:`bt_learner_ros.data.features.feature_objects`):

1. a pair of objects (a, b) **moves** when its distance changes by more than ``min_motion`` within
   every demonstration (its 5th to 95th percentile); two static objects never do;
2. it **interacts** when it moves and, during the same action in every demonstration, the distance
   comes within ``contact_radius`` (a hand-sized 10 cm between the markers: the hand at a grasp, an
   object in a container or on another);

   an action's **contacts** (:attr:`contacts_`, the objects it interacts with, which keep its conditions:
   ``scope_conditions``) are the moving pairs within the contact radius during it in every demonstration
   *of which one object moves during that action* (:meth:`_moving_objects`): a cube resting on the cube
   under it all through the reach for a third one is no contact of that reach, whose conditions then
   leave the stack's objects out (seed 21, stacking: the reach for cube3 kept "the hand near cube2",
   which failed once cube3 was knocked out of the hand mid-carry). An action during which no pair of its
   contacts moves by that rule (a grasp that closes the hand with little motion) keeps its contacts at
   rest, so that it is never left without objects;
3. the **task objects** are the objects of the interacting pairs; an object whose distance to some
   other object is tracked but that takes part in no interaction is **scenery**, and F-hat is every
   feature that involves no scenery (a feature whose name does not follow the contract, or whose
   objects' distances are not tracked, is kept: nothing can be said about it).

4. a **support** of a task object o is an object s it rests on before it is picked up: in every
   demonstration, while o lies (before any of its interacting pairs first comes within the contact
   radius) the height ``dz`` between s and o stays put (its 5th to 95th percentile within
   ``min_motion / 2``: half the change that counts as motion, above the marker noise's spread of about
   1.4 cm for 3 mm per axis), and over the demonstration it changes by more than ``min_motion`` (the
   hand carries o off). Supports that stand still relative to each other (their ``dz`` to o differs by
   a constant: the table and everything standing on it) show the same height; each such group is
   represented by one object -- a task object if the group has one (the trashcan the trash is carried
   to stands on the same table), else the first in configuration order. (Measured against the other
   choice, the object no action touches -- the table, which the lift-style necessary conditions name:
   lift-style N_cs in the tree 0.73-0.81 -> 0.82-0.88 and executions from exact features unchanged, but
   through the camera stacking descend p03's tree repeated the carry in all 4 new scenes, exec 1.00 ->
   0.75: "cube2 on cube1" became also a height over the table that the carry seemed to achieve, which a
   robot's carry, ending higher than the person's, never did. ``bt-learn evaluate --camera``, seed 0.)
   A support is never scenery for
   its object: its ``dz`` to o joins F-hat even when s is scenery otherwise (a lift that only closes the
   hand and raises the object a few centimetres shows in nothing else), see :attr:`supports_`.

When no pair interacts (a task with no contact, or features named otherwise) every feature is kept.
The distances come from ``d_<a>_<b>``, or from the three components when only those are tracked.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from bt_learner_ros.data.features import distance_name, feature_name, feature_objects
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.config import DEFAULT_CONTACT_RADIUS

DEFAULT_MIN_MOTION = 0.05
"""Metres a pair's distance must change within every demonstration for the pair to count as moving."""


@dataclass(frozen=True)
class Interaction:
    """A pair of objects that comes into contact during ``action`` in every demonstration."""

    a: str
    b: str
    action: str
    distance: float  # metres: the largest, over demonstrations, of the closest approach during the action


class TaskRelevancePreselector:
    """Keep the features of the objects the demonstrations interact with (see the module doc).

    Args:
        contact_radius: metres between markers that count as contact.
        min_motion: metres a pair's distance must change within a demonstration to count as moving.

    Attributes:
        selected_: F-hat, in column order.
        task_objects_: the objects of the interacting pairs, in order of first appearance in the names.
        scenery_: the objects judged not to take part in the task (tracked, no interaction).
        interactions_: the interacting pairs, with the action and the distance of their contact.
        contacts_: action -> the moving pairs in contact during it in every demonstration that shows it.
        moving_pairs_: the pairs whose distance changes in every demonstration.
        supports_: task object -> the objects it rests on before it is picked up (one per group that stands
            still together, module doc), in configuration order.
        support_features_: the ``dz`` features of each task object and its supports, in column order.
    """

    def __init__(self, contact_radius: float = DEFAULT_CONTACT_RADIUS, min_motion: float = DEFAULT_MIN_MOTION) -> None:
        self.contact_radius = contact_radius
        self.min_motion = min_motion

    def fit(self, demos: Sequence[tuple[np.ndarray, np.ndarray]], feature_names: Sequence[str]
            ) -> "TaskRelevancePreselector":
        """Find the task objects.

        Args:
            demos: per demonstration, ``(values, labels)``: feature values of shape (T, F) in metres (NaN
                allowed) and the action label of every sample, shape (T,) ("" = none).
            feature_names: the F names.

        Raises:
            LearningError: a bad parameter or shapes that disagree.
        """
        if not self.contact_radius > 0 or not self.min_motion >= 0:
            raise LearningError(f"task relevance needs contact_radius > 0 and min_motion >= 0 metres, got "
                                f"{self.contact_radius} and {self.min_motion}")
        names = list(feature_names)
        index = {n: i for i, n in enumerate(names)}
        pairs: dict[tuple[str, str], list[int]] = {}
        for name in names:
            objects = feature_objects(name)
            if objects is not None:
                pairs.setdefault(objects, []).append(index[name])
        self.interactions_: list[Interaction] = []
        self.contacts_: dict[str, list[tuple[str, str]]] = {}
        self.moving_pairs_: list[tuple[str, str]] = []
        judged: set[str] = set()
        series: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray]]] = {}
        for (a, b) in pairs:
            distances = []
            for values, labels in demos:
                values = np.asarray(values, dtype=float)
                if values.ndim != 2 or values.shape[1] != len(names) or len(labels) != values.shape[0]:
                    raise LearningError(f"task relevance: expected values of shape (T, {len(names)}) and T labels, "
                                        f"got {values.shape} and {len(labels)} labels")
                distances.append((self._distance(values, index, a, b), np.asarray(labels, dtype=object)))
            if not any(d is None for d, _ in distances):
                series[(a, b)] = distances
        moving = self._moving_objects(demos, index, list(series))
        still: dict[str, list[tuple[str, str]]] = {}
        for (a, b), distances in series.items():
            judged |= {a, b}
            if not all(self._moves(d) for d, _ in distances):
                continue
            self.moving_pairs_.append((a, b))
            for action in self._contacts(distances, moving, (a, b)):
                self.contacts_.setdefault(action, []).append((a, b))
            for action in self._contacts(distances, None, (a, b)):
                still.setdefault(action, []).append((a, b))
            contact = self._contact(distances)
            if contact is not None:
                self.interactions_.append(Interaction(a, b, *contact))
        for action, pairs_at_rest in still.items():  # an action with no moving contact: its contacts at rest
            self.contacts_.setdefault(action, pairs_at_rest)
        order = {}
        for name in names:
            for obj in feature_objects(name) or ():
                order.setdefault(obj, len(order))
        found = {o for i in self.interactions_ for o in (i.a, i.b)}
        self.task_objects_ = sorted(found, key=order.__getitem__)
        scenery = judged - found if found else set()
        self.scenery_ = sorted(scenery, key=order.__getitem__)
        self.supports_ = self._supports(demos, names, index, pairs, order)
        self.support_features_ = [n for n in names if n.startswith("dz_") and feature_objects(n) is not None
                                  and any(set(feature_objects(n)) == {o, s} for o, held in self.supports_.items()
                                          for s in held)]
        self.selected_ = [n for n in names if not set(feature_objects(n) or ()) & scenery
                          or n in self.support_features_]
        return self

    def _supports(self, demos: Sequence[tuple[np.ndarray, np.ndarray]], names: list[str], index: dict[str, int],
                  pairs: dict[tuple[str, str], list[int]], order: dict[str, int]) -> dict[str, list[str]]:
        """Task object -> its supports (module doc, rule 4)."""
        found: dict[str, list[str]] = {}
        partners: dict[str, set[str]] = {}
        for i in self.interactions_:
            partners.setdefault(i.a, set()).add(i.b)
            partners.setdefault(i.b, set()).add(i.a)
        still = 0.5 * self.min_motion
        for obj in self.task_objects_:
            heights: dict[str, list[np.ndarray]] = {}
            for other in sorted({o for pair in pairs for o in pair} - {obj}, key=order.__getitem__):
                column = (f"dz_{other}_{obj}", 1.0) if f"dz_{other}_{obj}" in index else (f"dz_{obj}_{other}", -1.0)
                if column[0] in index:
                    heights[other] = [column[1] * np.asarray(v, dtype=float)[:, index[column[0]]] for v, _ in demos]
            lying = [self._lying(np.asarray(values, dtype=float), index, obj, partners.get(obj, set()))
                     for values, _ in demos]
            candidates = []
            for other, series in heights.items():
                ok = True
                for until, dz in zip(lying, series):
                    before = dz[:until][np.isfinite(dz[:until])]
                    seen = dz[np.isfinite(dz)]
                    if before.size < 5 or seen.size < 2:
                        ok = False
                        break
                    low, high = np.percentile(before, [5, 95])
                    if high - low > still or np.percentile(seen, 95) - np.percentile(seen, 5) <= self.min_motion:
                        ok = False
                        break
                if ok:
                    candidates.append(other)
            groups: list[list[str]] = []
            for other in candidates:  # supports that stand still relative to each other show the same height
                for group in groups:
                    difference = [a - b for a, b in zip(heights[other], heights[group[0]])]
                    if all(np.ptp(np.percentile(d[np.isfinite(d)], [5, 95])) <= still for d in difference
                           if np.isfinite(d).sum() >= 2):
                        group.append(other)
                        break
                else:
                    groups.append([other])
            chosen = [next((o for o in group if o in self.task_objects_), group[0]) for group in groups]
            if chosen:
                found[obj] = sorted(chosen, key=order.__getitem__)
        return found

    def _lying(self, values: np.ndarray, index: dict[str, int], obj: str, partners: set[str]) -> int:
        """The number of samples before ``obj`` first comes within the contact radius of an interaction partner."""
        first = values.shape[0]
        for other in partners:
            distance = self._distance(values, index, obj, other)
            if distance is None:
                distance = self._distance(values, index, other, obj)
            if distance is None:
                continue
            near = np.flatnonzero(np.isfinite(distance) & (distance <= self.contact_radius))
            if near.size:
                first = min(first, int(near[0]))
        return first

    @staticmethod
    def _distance(values: np.ndarray, index: dict[str, int], a: str, b: str) -> np.ndarray | None:
        """The pair's distance series, metres, from ``d_a_b`` or the three components (None: neither)."""
        if distance_name(a, b) in index:
            return values[:, index[distance_name(a, b)]]
        parts = [feature_name(c, a, b) for c in ("dx", "dy", "dz")]
        if all(p in index for p in parts):
            return np.sqrt(sum(values[:, index[p]] ** 2 for p in parts))
        return None

    def _moves(self, distance: np.ndarray) -> bool:
        seen = distance[np.isfinite(distance)]
        if seen.size < 2:
            return False
        low, high = np.percentile(seen, [5, 95])
        return bool(high - low > self.min_motion)

    def _contacts(self, distances: list[tuple[np.ndarray, np.ndarray]], moving: list[dict[str, set[str]]] | None,
                  pair: tuple[str, str]) -> list[str]:
        """Every action during which the pair comes within the contact radius, and one of its objects moves
        (:meth:`_moving_objects`; ``moving`` None: whether or not one moves), in every demonstration that
        shows the action."""
        found = []
        actions = dict.fromkeys(label for _, labels in distances for label in labels.tolist() if label)
        for action in actions:
            shown = [(d, labels, set(pair) if moving is None else moving[k].get(action, set()))
                     for k, (d, labels) in enumerate(distances) if np.any((labels == action) & np.isfinite(d))]
            if shown and all(float(d[(labels == action) & np.isfinite(d)].min()) <= self.contact_radius
                             and set(pair) & moved for d, labels, moved in shown):
                found.append(action)
        return found

    def _moving_objects(self, demos: Sequence[tuple[np.ndarray, np.ndarray]], index: dict[str, int],
                        pairs: list[tuple[str, str]]) -> list[dict[str, set[str]]]:
        """Per demonstration, action -> the objects that move during it: relative to more than half of the
        objects it is tracked against, an offset (``dx``, ``dy``, ``dz``; the distance when no component is
        tracked) changes by more than ``min_motion / 2`` (5th to 95th percentile over the action's samples:
        the stillness of :meth:`_supports`). The hand moves in every action, and so does an object a grasp
        lifts a few centimetres (its heights to everything else change); a cube that rests on another
        while the hand reaches for a third does not (only its offsets to the hand change)."""
        still = 0.5 * self.min_motion
        found: list[dict[str, set[str]]] = []
        for values, labels in demos:
            values, labels = np.asarray(values, dtype=float), np.asarray(labels, dtype=object)
            actions = list(dict.fromkeys(label for label in labels.tolist() if label))
            spans = {action: _spans(values[labels == action]) for action in actions}  # every column at once
            changed: dict[str, dict[str, list[bool]]] = {}
            for a, b in pairs:
                columns = [index[n] for n in (feature_name(c, a, b) for c in ("dx", "dy", "dz")) if n in index]
                distance = None if columns else self._distance(values, index, a, b)
                for action in actions:
                    span = (spans[action][columns] if distance is None
                            else _spans(distance[labels == action][:, None]))
                    moved = bool(np.any(span > still))
                    for obj in (a, b):
                        changed.setdefault(action, {}).setdefault(obj, []).append(moved)
            found.append({action: {o for o, flags in objects.items() if 2 * sum(flags) > len(flags)}
                          for action, objects in changed.items()})
        return found

    def action_objects(self, action: str, following: str | None = None) -> set[str] | None:
        """The objects ``action`` interacts with (in contact during it), and those ``following`` does, if
        given; None when nothing is known about it (no interaction at all)."""
        if not self.task_objects_:
            return None
        pairs = self.contacts_.get(action, []) + (self.contacts_.get(following, []) if following else [])
        return {o for pair in pairs for o in pair}

    def _contact(self, distances: list[tuple[np.ndarray, np.ndarray]]) -> tuple[str, float] | None:
        """The first action (in the first demonstration's order) during which the pair comes within the
        contact radius in every demonstration, with the largest of those closest approaches."""
        first_labels = distances[0][1]
        actions = list(dict.fromkeys(label for label in first_labels.tolist() if label))
        for action in actions:
            closest = []
            for distance, labels in distances:
                during = distance[(labels == action) & np.isfinite(distance)]
                closest.append(float(during.min()) if during.size else np.inf)
            if max(closest) <= self.contact_radius:
                return action, max(closest)
        return None


def _spans(rows: np.ndarray) -> np.ndarray:
    """Per column of ``rows`` (samples x columns), the 5th-to-95th percentile span of its finite values (as
    ``np.percentile``'s linear interpolation gives it); 0 where fewer than two are finite (a column that says
    nothing about motion). One sort for every column: most columns have a sample or two unseen, and
    ``np.percentile`` column by column (or ``np.nanpercentile``) cost most of learning."""
    ordered = np.sort(np.where(np.isfinite(rows), rows, np.nan), axis=0)  # NaN last
    count = np.isfinite(ordered).sum(axis=0)
    columns = np.arange(rows.shape[1])

    def quantile(q: float) -> np.ndarray:
        position = q * np.maximum(count - 1, 0)
        below = np.floor(position).astype(int)
        above = np.minimum(below + 1, np.maximum(count - 1, 0))
        low, high = ordered[below, columns], ordered[above, columns]
        return low + (position - below) * (high - low)

    return np.where(count >= 2, quantile(0.95) - quantile(0.05), 0.0)
