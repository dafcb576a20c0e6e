"""Distance features from object positions: the feature-name contract.

For every unordered pair of tracked objects ``a``, ``b`` (in configuration order, ``a`` before ``b``):

- ``d_<a>_<b>``: Euclidean distance between the two, metres;
- ``dx_<a>_<b>``, ``dy_<a>_<b>``, ``dz_<a>_<b>``: the components of ``b``'s position minus ``a``'s, in
  the reference frame (a configured reference marker, else the camera frame), metres.

The perception node and the task simulation both compute features through :class:`FeatureLayout`,
so simulated demonstrations and live frames have the same columns. A layout may be restricted to a
subset of these names (``selected``), e.g. to leave out pairs that a task never tracks.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Sequence

import numpy as np

from bt_learner_ros.errors import ConfigError, DatasetError

COMPONENTS: tuple[str, ...] = ("d", "dx", "dy", "dz")


def pair_feature_names(objects: Sequence[str]) -> list[str]:
    """All contract feature names for ``objects``: per pair ``d``, ``dx``, ``dy``, ``dz``."""
    return [f"{c}_{a}_{b}" for a, b in combinations(objects, 2) for c in COMPONENTS]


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
            component, a, b = name.split("_")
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
