"""The methods compared in the paper's tables: a condition selector, its threshold and a pre-selection.

:class:`Method` is one table column; :func:`paper_methods` the six columns of Table 1/2 (or of one
pre-selection of Tables 3/4), :func:`grid_methods` the whole grid of Tables 1-4 plus the baseline and
our default (:func:`default_method`: what ``bt-learn learn`` does with no options -- VAD on the
``task`` pre-selection with the automatic threshold and our range, goal and re-check steps; the paper's
columns run with those steps off, :meth:`~bt_learner_ros.learning.config.LearnConfig.as_in_paper`).
:data:`THRESHOLDS` holds our "restrictive" and "permissive" thresholds (found by
:func:`~bt_learner_ros.evaluation.runner.threshold_sweep` on the simulated data, see ``docs/results.md``);
the paper's own values fit its feature scales, not ours (:data:`PAPER_THRESHOLDS`).
"""

from __future__ import annotations

from dataclasses import dataclass

from bt_learner_ros.learning.config import PRESELECT_LABELS, SELECTOR_REGISTRY

# Our thresholds (metres^2: the selectors compare variances of features in metres): (restrictive,
# permissive) per selector -- fewer conditions, more conditions. Chosen from `bt-learn evaluate DATASET
# --sweep --no-execute` on the simulated trash and stacking datasets (`bt-learn simulate`, seed 0; see
# docs/results.md) by one rule: restrictive = the lowest threshold of the sweep where N_cs first reaches
# about 0.9 on both tasks while trees are built for most participants; permissive = ten times that.
# VAD/VCA: 1e-4 gives N_cs 0.93 / 0.94 (trash, all built) and 0.95 (stacking; built for 5-6 of 10,
# 3e-4 builds all). SSD: since K_max comes from the recorded demonstrations only (no jittered copies),
# its variances are larger than when it was chosen at 1e-5 -- now 1e-5 builds 2 of 19 trash trees
# (N_cs 0.00), 3e-5 gives N_cs 0.56, 5e-5 gives 0.85 (trash, 18/19 built) and 1.00 (stacking, 9/10).
THRESHOLDS: dict[str, tuple[float, float]] = {"vad": (1e-4, 1e-3), "ssd": (5e-5, 5e-4), "vca": (-1e-4, -1e-3)}
# The paper's (Tables 1-4), for its own feature scales.
PAPER_THRESHOLDS: dict[str, tuple[float, float]] = {"vad": (0.025, 0.2), "ssd": (2.0, 15.0), "vca": (-0.005, -0.075)}
SWEEP_THRESHOLDS: dict[str, tuple[float, ...]] = {
    "vad": (3e-6, 1e-5, 2e-5, 5e-5, 1e-4, 3e-4, 1e-3, 3e-3),
    "ssd": (1e-6, 3e-6, 1e-5, 2e-5, 3e-5, 5e-5, 1e-4, 3e-4, 5e-4, 1e-3, 3e-3),
    "vca": (-3e-6, -1e-5, -2e-5, -5e-5, -1e-4, -3e-4, -1e-3, -3e-3),
}


@dataclass(frozen=True)
class Method:
    """One column of the tables: a condition selector with its threshold and pre-selection.

    Attributes:
        selector: ``vad``, ``ssd``, ``vca`` or ``baseline`` (ILBERT's pre-defined features).
        threshold: the selector's M (metres^2), None for the baseline.
        preselect: ``none``, ``dt`` or ``corr``.
        role: ``restrictive`` or ``permissive`` (or ``""``) -- which of the paper's two columns it plays;
            ``default`` for our default.
        paper: learn with the paper's steps only (:meth:`LearnConfig.as_in_paper`); ``False`` = ours.
        sensing: what the learner and the tree get: ``exact`` (the dataset's features, the world's noisy
            ones) or ``camera`` (rendered by the simulated webcam and perceived,
            :mod:`bt_learner_ros.evaluation.camera`).
    """

    selector: str
    threshold: float | None = None
    preselect: str = "none"
    role: str = ""
    paper: bool = True
    sensing: str = "exact"

    @property
    def label(self) -> str:
        """The paper's column name: ``VAD``, ``VAD+DT``, ``SSD+C``, ``ILBERT``; ours ``default`` (through the
        camera ``default (camera)``)."""
        if self.role == "default":
            return "default" if self.sensing == "exact" else f"default ({self.sensing})"
        suffix = "" if self.selector == "baseline" else PRESELECT_LABELS[self.preselect]
        return SELECTOR_REGISTRY[self.selector].label + suffix

    @property
    def key(self) -> str:
        """A unique key, e.g. ``vad+dt@2e-05``; ``default`` for ours (``default@camera`` through the camera)."""
        if self.role == "default":
            return "default" if self.sensing == "exact" else f"default@{self.sensing}"
        pre = "" if self.preselect == "none" else f"+{self.preselect}"
        return f"{self.selector}{pre}" + ("" if self.threshold is None else f"@{self.threshold:g}")


def default_method() -> Method:
    """Our default: ``LearnConfig()`` as ``bt-learn learn`` runs it (VAD, ``task`` pre-selection, the
    automatic threshold, our steps)."""
    from bt_learner_ros.learning.config import LearnConfig

    config = LearnConfig()
    return Method(config.selector, config.threshold, config.preselect, "default", paper=False)


def paper_methods(preselect: str = "none", thresholds: dict[str, tuple[float, float]] | None = None) -> list[Method]:
    """The six columns of Table 1/2 (or of one pre-selection of Tables 3/4): 3 selectors x 2 thresholds."""
    thresholds = thresholds or THRESHOLDS
    return [Method(s, thresholds[s][i], preselect, role) for s in ("vad", "ssd", "vca")
            for i, role in enumerate(("restrictive", "permissive"))]


def grid_methods(thresholds: dict[str, tuple[float, float]] | None = None) -> list[Method]:
    """The whole grid of Tables 1-4: 3 selectors x 2 thresholds x {none, DT, correlation}, and the baseline."""
    methods = [m for pre in ("none", "dt", "corr") for m in paper_methods(pre, thresholds)]
    return [default_method()] + methods + [Method("baseline")]
