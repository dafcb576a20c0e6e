"""How to learn: :class:`LearnConfig`, the selector and pre-selector registries and their defaults.

Every front end (the ``bt-learn`` command, the learner node, the evaluation) builds its
:class:`LearnConfig` here. Default thresholds are for features in metres (distances and coordinate
differences). The paper's thresholds (VAD 0.025 / 0.2, SSD 2.0 / 15, VCA -0.005 / -0.075) belong to its
own feature scales. Ours: ``M_VAD = 1e-3 m^2`` (a feature whose spread across demonstrations stays
below ~3 cm standard deviation in the phase), ``M_SSD = 1e-4 m^2`` (SSD(1) is the variance, but more
clusters lower it: for a feature spread evenly over its range SSD(2) is an eighth of the variance, so
1e-4 matches the VAD default at the K_max = 2 of six demonstrations), ``M_VCA = -1e-3 m^2`` (VAD may
exceed the within-demonstration variance by at most 1e-3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bt_learner_ros.errors import LearningError

SELECTORS = ("vad", "ssd", "vca", "baseline")
PRESELECTORS = ("none", "dt", "corr")

DEFAULT_N_P = 5
"""Phase length N_p, stretched samples (at 30 Hz about 0.17 s at each end of an action)."""
DEFAULT_WINDOW = 10
"""VCA rolling window omega, stretched samples: VWD(t) uses samples t-5 .. t+5."""
DEFAULT_MARGIN = 0.005
"""Margin added on both sides of every learned range, metres (tolerates sensor noise at run time)."""

DEFAULT_THRESHOLDS: dict[str, float] = {"vad": 1e-3, "ssd": 1e-4, "vca": -1e-3}
"""The selectors' default thresholds M (m^2), see the module doc."""

MIN_DEMONSTRATIONS = 2
"""VAD, SSD and VCA compare demonstrations: each action needs at least this many instances."""
DEFAULT_JITTER_SIGMA = 0.005
"""Jittering noise, metres (standard deviation)."""


@dataclass
class LearnConfig:
    """How to learn.

    Attributes:
        selector: ``vad`` | ``ssd`` | ``vca`` | ``baseline``.
        threshold: the selector's M; ``None`` = its default (VAD 1e-3 m^2, SSD 1e-4 m^2, VCA -1e-3 m^2,
            see :mod:`bt_learner_ros.learning.config`). Ignored by the baseline.
        preselect: ``none`` | ``dt`` | ``corr``. Ignored by the baseline (its list is fixed).
        n_p: phase length N_p, stretched samples (default 5).
        window: VCA rolling window omega, stretched samples (default 10).
        baseline_features: the baseline's feature list.
        jitter_copies: jittering augmentation, extra noisy copies per demonstration.
        jitter_sigma: jittering noise standard deviation, metres (default 0.005).
        seed: seed of the jittering noise and of the decision tree.
        margin: metres added on both sides of every learned range (default 0.005).
        dt_max_depth: depth limit of the decision-tree pre-selection (``None`` = grow until pure).
        split_transient: check pre-conditions that the action itself invalidates only once before it
            starts (default); ``False`` re-checks all every tick (naive layout, for comparison).
        reactive_fallback: expand conditions into ReactiveFallback (achievers halted the moment their
            condition holds) instead of Fallback (achievers run to completion); see
            :mod:`bt_learner_ros.learning.backchain`.
        check_scene_conditions: also check, in the tree, the learned conditions that no action achieves
            and that hold in the initial state (default: left out and reported, see
            :mod:`bt_learner_ros.learning.backchain`).
    """

    selector: str = "vad"
    threshold: float | None = None
    preselect: str = "none"
    n_p: int = DEFAULT_N_P
    window: int = DEFAULT_WINDOW
    baseline_features: list[str] | None = None
    jitter_copies: int = 0
    jitter_sigma: float = DEFAULT_JITTER_SIGMA
    seed: int = 0
    margin: float = DEFAULT_MARGIN
    dt_max_depth: int | None = None
    split_transient: bool = True
    reactive_fallback: bool = False
    check_scene_conditions: bool = False

    def effective_threshold(self) -> float | None:
        """The threshold actually used (the default filled in); ``None`` for the baseline."""
        if self.selector == "baseline":
            return None
        return DEFAULT_THRESHOLDS[self.selector] if self.threshold is None else float(self.threshold)

    def validate(self) -> None:
        """Raise :class:`LearningError` on an unknown selector / pre-selection or a bad number."""
        if self.selector not in SELECTORS:
            raise LearningError(f"unknown selector {self.selector!r}; expected one of {', '.join(SELECTORS)}")
        if self.preselect not in PRESELECTORS:
            raise LearningError(f"unknown pre-selection {self.preselect!r}; expected one of {', '.join(PRESELECTORS)}")
        if self.n_p < 1:
            raise LearningError(f"n_p must be >= 1 sample, got {self.n_p}")
        if self.window < 1:
            raise LearningError(f"window must be >= 1 sample, got {self.window}")
        if self.threshold is not None and not np.isfinite(self.threshold):
            raise LearningError(f"threshold must be a finite number, got {self.threshold}")
