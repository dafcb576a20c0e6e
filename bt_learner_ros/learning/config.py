"""How to learn: :class:`LearnConfig`, the one registry of selectors and pre-selectors, and the defaults.

Every front end -- the ``bt-learn`` command, the learner node, the evaluation -- builds its
:class:`LearnConfig` with :meth:`LearnConfig.from_options`, where ``None`` means "not set": the
default below, or the dataset's ``task.yaml`` for the baseline's feature list.

:data:`SELECTOR_REGISTRY` names each condition selector once: its table label and its default
threshold. Default thresholds are for features in metres (distances and coordinate differences). The
paper's thresholds (VAD 0.025 / 0.2, SSD 2.0 / 15, VCA -0.005 / -0.075) belong to its own feature
scales. Ours: ``M_VAD = 1e-3 m^2`` (a feature whose spread across demonstrations stays below ~3 cm
standard deviation in the phase), ``M_SSD = 1e-4 m^2`` (SSD(1) is the variance, but more clusters
lower it: for a feature spread evenly over its range SSD(2) is an eighth of the variance, so 1e-4
matches the VAD default at the K_max = 2 of six demonstrations), ``M_VCA = -1e-3 m^2`` (VAD may exceed
the within-demonstration variance by at most 1e-3).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from bt_learner_ros.errors import LearningError

if TYPE_CHECKING:  # pragma: no cover
    from bt_learner_ros.data.task import TaskSpec


@dataclass(frozen=True)
class SelectorInfo:
    """One condition selector of the registry.

    Attributes:
        name: the name used on the command line, in parameters and in ``report.json`` (``vad``).
        label: the column name of the paper's tables (``VAD``; the baseline is ``ILBERT``).
        default_threshold: M when none is given, m^2; ``None`` for the baseline (it has no threshold).
        description: one line for help texts.
    """

    name: str
    label: str
    default_threshold: float | None
    description: str


SELECTOR_REGISTRY: dict[str, SelectorInfo] = {info.name: info for info in (
    SelectorInfo("vad", "VAD", 1e-3, "variance across demonstrations, eqs. 2-4"),
    SelectorInfo("ssd", "SSD", 1e-4, "average squared intra-cluster distance after 1-D K-means, eq. 5"),
    SelectorInfo("vca", "VCA", -1e-3, "variance component analysis, eqs. 6-8"),
    SelectorInfo("baseline", "ILBERT", None, "a pre-defined feature list (task.yaml's baseline_features)"),
)}
"""The condition selectors, in the order of the paper's tables."""
SELECTORS: tuple[str, ...] = tuple(SELECTOR_REGISTRY)
DEFAULT_THRESHOLDS: dict[str, float] = {
    name: info.default_threshold for name, info in SELECTOR_REGISTRY.items() if info.default_threshold is not None
}
"""The selectors' default thresholds M (m^2), see the module doc."""

PRESELECT_LABELS: dict[str, str] = {"none": "", "dt": "+DT", "corr": "+C", "task": "+T"}
"""The feature pre-selections and their suffix in the table columns (``VAD+DT``); ``task`` (``+T``) is ours
(:mod:`bt_learner_ros.learning.relevance`), not the paper's."""
PRESELECTORS: tuple[str, ...] = tuple(PRESELECT_LABELS)

DEFAULT_N_P = 5
"""Phase length N_p, stretched samples (at 30 Hz about 0.17 s at each end of an action)."""
DEFAULT_WINDOW = 10
"""VCA rolling window omega, stretched samples: VWD(t) uses samples t-5 .. t+5."""
DEFAULT_MARGIN = 0.005
"""Margin added on both sides of every learned range, metres (tolerates sensor noise at run time).

5 mm lies above the perception's 95th-percentile pair-distance error on real photos (3.02 mm,
docs/perception.md, ``benchmarks/bench_perception.py``): a state on a range's edge stays in it under
the camera's noise. It stays on in the paper's columns (min/max plus this margin): the paper takes its
ranges' computation from its reference [14] without giving a margin, and a range that ends exactly at the
demonstrations' extremes would fail on the noise of a single frame."""
DEFAULT_JITTER_SIGMA = 0.005
"""Jittering noise, metres (standard deviation)."""
DEFAULT_RELATIVE_MARGIN = 0.5
"""The default range tolerance's share of a relation's distance (see :func:`~.ranges.condition_ranges`).

Measured, with the discriminating clip (:mod:`.ranges`) on: ``bt-learn simulate --seed 21`` of each task
and style, the ``default`` column of ``bt-learn evaluate`` (exec / exec+p, 10 new scenes per
participant, random disturbances). 0.25 -> 0.5: trash 0.95/0.93 -> 1.00/0.99, stacking 0.81/0.69 ->
0.87/0.77, tidy 0.87/0.90 -> 0.99/0.99; lift style trash 0.92/0.91 -> 0.94/0.94, stacking 0.79/0.70 ->
0.85/0.86, tidy 0.94/0.93 -> 0.99/0.98. A person's hand ends a few centimetres from where a robot's
skill does (an approach from one side, a lower carry); once the clip keeps every range off the states
before its action, a wider tolerance only takes those differences in."""
DEFAULT_TOLERANCE_INTERVAL = True
"""Widen each range to the tolerance interval of the demonstrations (see :func:`~.ranges.condition_ranges`)."""
DEFAULT_DISCRIMINATE = True
"""Keep every widened condition set off the states before the action that achieves it (see :mod:`.ranges`)."""
DEFAULT_REST_GOAL = True
"""The goal's heights between objects take the range of the demonstrations' end states, without the
relative margin (:func:`~bt_learner_ros.learning.goal.goal_at_rest`). Not in the paper."""
DEFAULT_CENTRED_GOAL = True
"""The goal's horizontal offsets between objects reach the centre of what the object rests in or on, as
far as the goal still fails before the last action (:func:`~bt_learner_ros.learning.goal.goal_centred`).
Not in the paper. Measured (``bt-learn simulate`` seeds 0 and 21, both styles, the ``default`` column, 10 new
scenes per participant): seed 0 trash exec / exec+p 0.94/0.94 -> 0.99/0.99 and livelocks 0,8 -> 0,0, lift style
0.94/0.94 -> 1.00/0.99 and 0,7 -> 0,0; stacking and tidy unchanged; seed 21 unchanged but lift-style trash
0.96/0.97 -> 0.97/0.98."""
DEFAULT_CHECK_EFFECTS = True
"""Give an action whose post-conditions held at its start the effect it shows (see :mod:`.effects`)."""
DEFAULT_ACTOR = "hand"
"""The demonstrator's (and robot's) hand: the goal leaves out its relations (see
:func:`~.goal.goal_conditions`)."""
DEFAULT_INVARIANT_SHARE = 0.25
"""A pre-condition is re-checked while its action runs only if the feature moves by at most this share of
the range during the action (see :func:`~.action_models.action_models`).

Measured as :data:`DEFAULT_RELATIVE_MARGIN` (relative margin 0.25, seed 21): 0.25 -> 0.5 gives trash
0.95/0.93 -> 0.95/0.94, tidy 0.87/0.90 -> 0.75/0.78, lift style trash 0.92/0.91 -> 0.86/0.86, tidy
0.94/0.93 -> 0.82/0.80 (a larger share re-checks features the person's motion merely kept in range,
and halts the robot's differently shaped motion half-way)."""
DEFAULT_RECOVERY_BUDGET = 0.5
"""Recovery expansions add at most this share of the plan's nodes: half as many again recovers as well as
doubling the tree does, with trees a fifth to a third smaller. Measured as :data:`DEFAULT_RELATIVE_MARGIN`
(seed 21, 10 new scenes per participant, random disturbances), budget 1.0 -> 0.5, exec / exec+p and
N_nbt: trash 1.00/0.99 either way (66 -> 53 nodes), stacking 0.87/0.77 either way (420 -> 322), tidy
1.00/0.99 -> 0.99/0.99 (159 -> 122); lift style trash 0.94/0.94 either way (78 -> 58), stacking
0.85/0.86 either way (416 -> 325), tidy 1.00/0.98 -> 0.99/0.98 (185 -> 145)."""
DEFAULT_CONTACT_RADIUS = 0.10
"""Metres between two markers that count as contact, for the ``task`` pre-selection (:mod:`.relevance`).

Measured on ``bt-learn simulate --seed 21`` of the three tasks in both skill styles (every participant):
the pairs that interact come as close as 0.049-0.100 m in every demonstration (the largest: a cube
placed on the cube under it, 0.10 m marker to marker; a descending grasp's pre-grasp pose, 0.085-0.095 m),
the pairs with an object that takes part in nothing never closer than 0.124 m (the hand passing a
distractor). 0.10 m lies in that gap, at its lower end: contact, not a near pass."""
MIN_DEMONSTRATIONS = 2
"""VAD, SSD and VCA compare demonstrations: each action needs at least this many instances."""


PAPER_STEPS: dict[str, object] = {"relative_margin": 0.0, "tolerance_interval": False, "discriminate": False,
                                  "check_effects": False, "rest_goal": False, "centred_goal": False, "actor": "",
                                  "invariant_share": None, "recovery_budget": 1.0,
                                  "scope_conditions": False, "check_undone_preconditions": False,
                                  "drop_incidental_preconditions": False, "model_side_effects": False,
                                  "guard_goal_conditions": False, "model_margin": False, "retry_enablers": False}
"""The :class:`LearnConfig` values that turn our additions off, for the paper's methods."""


def thresholds_help() -> str:
    """``vad 0.001, ssd 0.0001, vca -0.001``: the default thresholds, for help texts."""
    return ", ".join(f"{name} {value:g}" for name, value in DEFAULT_THRESHOLDS.items())


@dataclass
class LearnConfig:
    """How to learn.

    Attributes:
        selector: ``vad`` | ``ssd`` | ``vca`` | ``baseline``.
        threshold: the selector's M; ``None`` = chosen from the data
            (:func:`bt_learner_ros.learning.selection.auto_threshold`; when the data do not split, the
            fixed default VAD 1e-3 m^2, SSD 1e-4 m^2, VCA -1e-3 m^2). Ignored by the baseline.
        preselect: ``task`` (default: the objects the demonstrations interact with,
            :mod:`bt_learner_ros.learning.relevance`) | ``none`` | ``dt`` | ``corr`` (the paper's).
            Ignored by the baseline (its list is fixed).
        n_p: phase length N_p, stretched samples (default 5).
        window: VCA rolling window omega, stretched samples (default 10).
        baseline_features: the baseline's feature list.
        jitter_copies: jittering augmentation, extra noisy copies per demonstration.
        jitter_sigma: jittering noise standard deviation, metres (default 0.005).
        seed: seed of the jittering noise and of the decision tree.
        margin: metres added on both sides of every learned range at least (default 0.005).
        relative_margin: the range tolerance's share of the relation's distance (default 0.5; 0 = the
            paper's ranges, min/max plus ``margin``), see :func:`bt_learner_ros.learning.ranges.condition_ranges`.
        tolerance_interval: widen ranges to the tolerance interval of the demonstrations (default; see
            :func:`bt_learner_ros.learning.ranges.condition_ranges`).
        discriminate: widen a range only as far as it still excludes the feature's values before the action
            that achieves it started (default; the maximum-margin boundary half-way to the nearest of them),
            see :mod:`bt_learner_ros.learning.ranges`.
        check_effects: every action's post-conditions, as a set, fail at its start in every demonstration
            (where selection left only conditions that already held, the feature the action changes most
            consistently is added), the goal fails at the start of every demonstration (otherwise a
            :class:`LearningError`), and an action's pre-conditions, as a set, fail where the action always
            before it starts (else its effect is added: ``ensure_needs``) (default), see
            :mod:`bt_learner_ros.learning.effects`.
        rest_goal: the goal's heights (``dz``) and distances (``d``, far side) between two objects (not
            the actor) get the range the demonstrations' end states support, without the relative margin,
            and an object's relations to what it does not rest at are left out (default), see
            :func:`bt_learner_ros.learning.goal.goal_at_rest` and :func:`~bt_learner_ros.learning.goal.where_it_rests`.
        centred_goal: the goal's horizontal offsets (``dx``, ``dy``) between two objects (not the actor)
            share one release scatter and reach offset 0, the centre of what the object rests in or on, by
            the tolerance they have, as far as the goal still fails before the last action (default), see
            :func:`bt_learner_ros.learning.goal.goal_centred`.
        invariant_share: re-check a pre-condition while its action runs only when the feature stays put
            (moves by at most this share of its range; default 0.25; None = the paper's layout: in range
            is enough), see :func:`bt_learner_ros.learning.action_models.action_models`.
        actor: the object that acts (the hand): the goal leaves out the last action's post-conditions on
            its relations -- where a person's hand retreats to is not part of the task (``""`` keeps them).
        contact_radius: metres of contact for the ``task`` pre-selection.
        scope_conditions: with the ``task`` pre-selection, keep each action's conditions to the objects it
            interacts with (post-conditions: also those of the actions that follow it), and the goal to the
            pairs that touch during the task (default; the paper's columns: off).
        dt_max_depth: depth limit of the decision-tree pre-selection (``None`` = grow until pure).
        split_transient: check pre-conditions that the action itself invalidates only once before it
            starts (default); ``False`` re-checks all every tick (naive layout, for comparison).
        reactive_fallback: expand conditions into ReactiveFallback (achievers halted the moment their
            condition holds) instead of Fallback (achievers run to completion); see
            :mod:`bt_learner_ros.learning.backchain`.
        recovery_budget: the recovery expansions add at most this many times the plan's nodes (default 0.5;
            0 = none; the paper's columns keep the earlier 1), see :mod:`bt_learner_ros.learning.backchain`.
        check_scene_conditions: also check, in the tree, the learned conditions that no action achieves
            and that hold in the initial state (default: left out and reported, see
            :mod:`bt_learner_ros.learning.backchain`).
        check_undone_preconditions: a pre-condition on the ``actor``'s relations that holds in the initial
            state stays in the tree when another action undoes it in the demonstrations and an earlier one
            restores it (off by default and in the paper's columns: on, stacking descend exec/exec+p fell
            0.93/0.90 -> 0.83/0.76, seed 0; docs/method.md), see
            :mod:`bt_learner_ros.learning.backchain`, "Undone pre-conditions".
        drop_incidental_preconditions: with the ``task`` pre-selection, leave out a pre-condition on the
            ``actor``'s relation to an object that an action not touching that object brought about and that
            the action itself moves out of range -- where the hand happened to start from -- or that is
            the hand's relation to the object it is at, composed with where the scene put that object
            (default; the paper's columns: off), see :mod:`bt_learner_ros.learning.incidental`.
        model_side_effects: in backchaining's model, an action also sets the features outside its
            post-conditions that it brings to one place from wherever they were (default; the paper's
            columns: off, the STRIPS frame rule), see :func:`bt_learner_ros.learning.action_models.side_effects`.
        guard_goal_conditions: a goal condition that checks one horizontal offset of its pair also checks the
            other one where a later goal condition's achiever needs it (default; the paper's columns: off),
            see :mod:`bt_learner_ros.learning.goal_guards`.
        model_margin: in backchaining's model, a value an action set holds a bare condition only when it lies
            inside the range by the noise ``margin``, and an achiever whose effect lies closer to the edge
            does not really achieve it (default; the paper's columns: off, anywhere in the range), see
            :func:`bt_learner_ros.learning.plan_tree.holds_in_model`.
        retry_enablers: a leaf of an action that transports an object its enabler took hold of without
            moving it retries once through that enabler when its skill fails (default; the paper's columns:
            off), see :mod:`bt_learner_ros.learning.retries`.
    """

    selector: str = "vad"
    threshold: float | None = None
    preselect: str = "task"
    n_p: int = DEFAULT_N_P
    window: int = DEFAULT_WINDOW
    baseline_features: list[str] | None = None
    jitter_copies: int = 0
    jitter_sigma: float = DEFAULT_JITTER_SIGMA
    seed: int = 0
    margin: float = DEFAULT_MARGIN
    relative_margin: float = DEFAULT_RELATIVE_MARGIN
    tolerance_interval: bool = DEFAULT_TOLERANCE_INTERVAL
    discriminate: bool = DEFAULT_DISCRIMINATE
    check_effects: bool = DEFAULT_CHECK_EFFECTS
    rest_goal: bool = DEFAULT_REST_GOAL
    centred_goal: bool = DEFAULT_CENTRED_GOAL
    invariant_share: float | None = DEFAULT_INVARIANT_SHARE
    actor: str = DEFAULT_ACTOR
    contact_radius: float = DEFAULT_CONTACT_RADIUS
    scope_conditions: bool = True
    dt_max_depth: int | None = None
    split_transient: bool = True
    reactive_fallback: bool = False
    check_scene_conditions: bool = False
    recovery_budget: float = DEFAULT_RECOVERY_BUDGET
    check_undone_preconditions: bool = False
    drop_incidental_preconditions: bool = True
    model_side_effects: bool = True
    guard_goal_conditions: bool = True
    model_margin: bool = True
    retry_enablers: bool = True

    @classmethod
    def from_options(cls, *, task: TaskSpec | None = None, **options: object) -> LearnConfig:
        """The configuration of a front end: each option that is ``None`` (not set) keeps its default.

        Args:
            task: the dataset's ``task.yaml``; when ``baseline_features`` is not set, its
                ``baseline_features`` list is used (validated: a list of feature names).
            options: any :class:`LearnConfig` field by name; ``None`` = not set. An empty
                ``baseline_features`` list is not set too.

        Raises:
            LearningError: an option that is not a field of :class:`LearnConfig`.
            ConfigError: ``task.yaml``'s ``baseline_features`` is not a list of feature names.
        """
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - names)
        if unknown:
            raise LearningError(f"unknown learning option(s) {', '.join(unknown)}; expected {', '.join(sorted(names))}")
        given = {k: v for k, v in options.items() if v is not None}
        if "baseline_features" in given:
            given["baseline_features"] = [str(f) for f in given["baseline_features"]] or None  # type: ignore[union-attr]
        if given.get("baseline_features") is None and task is not None:
            given["baseline_features"] = task.baseline_features()
        return cls(**given)  # type: ignore[arg-type]

    def as_in_paper(self) -> LearnConfig:
        """This configuration with the steps that go beyond the paper switched off (:data:`PAPER_STEPS`):
        ranges are min/max plus ``margin``, the goal is every post-condition of the last action, a
        pre-condition in range throughout its action is re-checked. Pre-selection and threshold stay as
        configured (the paper's are ``none``, ``dt``, ``corr`` and a given M)."""
        return replace(self, **PAPER_STEPS)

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
        if not (np.isfinite(self.margin) and self.margin >= 0):
            raise LearningError(f"range margin must be a finite number >= 0 metres, got {self.margin}")
