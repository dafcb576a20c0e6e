"""Distance features from object positions: the feature-name contract.

For every unordered pair of tracked objects ``a``, ``b`` (in configuration order, ``a`` before ``b``):

- ``d_<a>_<b>``: Euclidean distance between the two, metres;
- ``dx_<a>_<b>``, ``dy_<a>_<b>``, ``dz_<a>_<b>``: the components of ``b``'s position minus ``a``'s, in
  the reference frame (a configured reference marker, else the camera frame), metres.

The perception node and the task simulation both compute features through :class:`FeatureLayout`,
so simulated demonstrations and live frames have the same columns. A layout may be restricted to a
subset of these names (``selected``), e.g. to leave out pairs that a task never tracks.

This module is the one parser of the contract: :func:`parse_feature` (and :func:`feature_objects`,
:func:`mentions`) read a name, :func:`feature_name` and :func:`distance_name` write one; every other
module uses them. The rule for splitting ``<a>_<b>``:

- with the object list known (``objects``), the name is split against it: the one split whose two
  parts are both objects (``d_cube_1_cube_2`` with objects ``cube_1``, ``cube_2``); no such split: not
  a feature of these objects (None); two or more: an object list that makes names ambiguous
  (:class:`~bt_learner_ros.errors.DatasetError`);
- without it, object names are taken to contain no ``_`` -- as the perception's markers file and
  :class:`FeatureLayout` require -- so the name is ``<kind>_<a>_<b>`` with exactly two ``_``; a name
  with more is ambiguous without the object list, and is not read as a pair feature (None).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Iterable, NamedTuple, Sequence

import numpy as np

from bt_learner_ros.errors import ConfigError, DatasetError

COMPONENTS: tuple[str, ...] = ("d", "dx", "dy", "dz")
"""The kinds of pair feature: the distance, then the three components of ``b - a``."""


class FeatureName(NamedTuple):
    """A contract feature name, parsed: ``kind`` (one of :data:`COMPONENTS`) of objects ``a`` and ``b``.

    A tuple, so ``kind, a, b = parse_feature(name)`` unpacks it; ``str()`` gives the name back.
    """

    kind: str
    a: str
    b: str

    def __str__(self) -> str:
        return feature_name(self.kind, self.a, self.b)

    @property
    def objects(self) -> tuple[str, str]:
        """``(a, b)``."""
        return self.a, self.b

    @property
    def distance(self) -> str:
        """The name of the pair's distance, ``d_<a>_<b>``."""
        return distance_name(self.a, self.b)


def feature_name(kind: str, a: str, b: str) -> str:
    """``<kind>_<a>_<b>``, e.g. ``dz_hand_trash`` (``kind`` one of :data:`COMPONENTS`)."""
    return f"{kind}_{a}_{b}"


def distance_name(a: str, b: str) -> str:
    """``d_<a>_<b>``: the name of the distance between ``a`` and ``b``, metres."""
    return feature_name("d", a, b)


def parse_feature(name: str, objects: Iterable[str] | None = None) -> FeatureName | None:
    """The kind and the two objects of a contract feature name, or None for a name that is not one.

    Args:
        name: e.g. ``dz_hand_trash``, ``d_cube_1_cube_2``.
        objects: the object names, to split names whose objects contain ``_`` (see the module doc);
            None: object names contain no ``_``.

    Returns:
        ``FeatureName("dz", "hand", "trash")``; None when ``name`` does not start with a kind and
        ``_``, or its rest does not split into two different objects by the rule of the module doc.

    Raises:
        DatasetError: with ``objects``, the name splits into two objects in more than one way.
    """
    kind, separator, rest = name.partition("_")
    if not separator or kind not in COMPONENTS:
        return None
    if objects is None:
        a, separator, b = rest.partition("_")
        if not (separator and a and b) or "_" in b or a == b:
            return None
        return FeatureName(kind, a, b)
    known = set(objects)
    splits = [(rest[:i], rest[i + 1:]) for i, char in enumerate(rest)
              if char == "_" and rest[:i] in known and rest[i + 1:] in known and rest[:i] != rest[i + 1:]]
    if len(splits) > 1:
        shown = " or ".join(f"({a}, {b})" for a, b in splits)
        raise DatasetError(f"feature {name!r}: expected one way to split it into two of the objects "
                           f"{sorted(known)}, got {len(splits)}: {shown}")
    return FeatureName(kind, *splits[0]) if splits else None


def feature_objects(name: str, objects: Iterable[str] | None = None) -> tuple[str, str] | None:
    """The two objects of a contract feature name (``dz_hand_trash`` -> ``("hand", "trash")``), else None
    (:func:`parse_feature`)."""
    parsed = parse_feature(name, objects)
    return parsed.objects if parsed is not None else None


def feature_kind(name: str, objects: Iterable[str] | None = None) -> str | None:
    """The kind of a contract feature name (``d`` for ``d_hand_trash``, ``dz``, ...), else None
    (:func:`parse_feature`)."""
    parsed = parse_feature(name, objects)
    return parsed.kind if parsed is not None else None


def mentions(name: str, obj: str) -> bool:
    """Whether ``name`` is a contract feature of object ``obj`` (``<kind>_<obj>_<x>`` or
    ``<kind>_<x>_<obj>``, ``x`` another object's name): the name split against ``obj`` and its other
    part, so ``obj`` may contain ``_``."""
    kind, separator, rest = name.partition("_")
    if not separator or kind not in COMPONENTS or not obj:
        return False
    other_after = rest[len(obj) + 1:] if rest.startswith(obj + "_") else ""
    other_before = rest[:-len(obj) - 1] if rest.endswith("_" + obj) else ""
    return any(other and other != obj for other in (other_after, other_before))


def pair_feature_names(objects: Sequence[str]) -> list[str]:
    """All contract feature names for ``objects``: per pair ``d``, ``dx``, ``dy``, ``dz``."""
    return [feature_name(c, a, b) for a, b in combinations(objects, 2) for c in COMPONENTS]


@dataclass(frozen=True)
class FeatureLayout:
    """Which features are computed from which objects' positions, in which column order.

    Attributes:
        objects: tracked object names, in configuration order (e.g. ``("hand", "trash", "trashcan")``).
        selected: optional subset of :func:`pair_feature_names` to keep (in that function's order);
            ``None`` keeps them all.
    """

    objects: tuple[str, ...]
    selected: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if len(set(self.objects)) != len(self.objects):
            raise ConfigError(f"object names must be unique, got {list(self.objects)}")
        for name in self.objects:
            if not name or "_" in name:
                raise ConfigError(f"object name {name!r} must be non-empty and contain no '_' "
                                  "(feature names are d_<a>_<b>)")
        if self.selected is not None:
            unknown = sorted(set(self.selected) - set(pair_feature_names(self.objects)))
            if unknown:
                raise ConfigError(f"selected features {unknown} are not features of objects {list(self.objects)}")

    @property
    def names(self) -> list[str]:
        """Feature names in column order."""
        every = pair_feature_names(self.objects)
        if self.selected is None:
            return every
        keep = set(self.selected)
        return [n for n in every if n in keep]

    def _column_plan(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each output column: index of a, index of b, component (0 = d, 1..3 = x, y, z); computed once."""
        plan = self.__dict__.get("_plan")
        if plan is None:
            plan = self._make_column_plan()
            object.__setattr__(self, "_plan", plan)  # the layout is frozen: a cache, not state
        return plan

    def _make_column_plan(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        index = {name: i for i, name in enumerate(self.objects)}
        a_idx, b_idx, comp = [], [], []
        for name in self.names:
            component, a, b = parse_feature(name, self.objects)  # type: ignore[misc]  # names of these objects
            a_idx.append(index[a])
            b_idx.append(index[b])
            comp.append(COMPONENTS.index(component))
        return np.asarray(a_idx, dtype=int), np.asarray(b_idx, dtype=int), np.asarray(comp, dtype=int)

    def compute(self, positions: np.ndarray) -> np.ndarray:
        """Features from positions.

        Args:
            positions: shape (..., n_objects, 3), metres, in the reference frame; NaN = not seen.

        Returns:
            shape (..., n_features), metres; a feature is NaN when either of its objects is unseen.
        """
        positions = np.asarray(positions, dtype=float)
        if positions.shape[-2:] != (len(self.objects), 3):
            raise DatasetError(
                f"positions: expected shape (..., {len(self.objects)}, 3), got {positions.shape}"
            )
        # an object with any unknown coordinate is unseen as a whole
        positions = np.where(np.isnan(positions).any(axis=-1, keepdims=True), np.nan, positions)
        a_idx, b_idx, comp = self._column_plan()
        delta = positions[..., b_idx, :] - positions[..., a_idx, :]  # (..., n_features, 3)
        distance = np.linalg.norm(delta, axis=-1)
        component = delta[..., np.arange(len(comp)), np.clip(comp - 1, 0, 2)]
        return np.where(comp == 0, distance, component)
