"""The learning pipeline: demonstrations -> pre-selection -> condition selection -> ranges -> tree.

:func:`learn` runs the paper's method on one participant's demonstrations (figure 1):

1. optional jittering augmentation (:func:`bt_learner_ros.learning.preprocessing.jitter`);
2. interpolation of missing values, segmentation by label, per-action uniform scaling
   (:func:`bt_learner_ros.learning.preprocessing.align_actions`);
3. optional pre-selection of candidate features, F-hat (:mod:`bt_learner_ros.learning.preselection`): ``dt`` on
   all labelled samples, ``corr`` on the demonstrations stretched whole to the longest one;
4. condition selection with VAD, SSD or VCA, or the baseline's fixed feature list
   (:mod:`bt_learner_ros.learning.selection`), and the ranges ``[min, max]`` per selected feature
   (:mod:`bt_learner_ros.learning.ranges`);
5. the action models and the goal: the post-conditions of the last actions that hold at the end of
   every demonstration (:mod:`bt_learner_ros.learning.action_models`, :mod:`bt_learner_ros.learning.goal`);
6. backchaining (:mod:`bt_learner_ros.learning.backchain`);
7. the tree replayed on its own demonstrations (:mod:`bt_learner_ros.learning.replay`): which action it
   would run at each sample, against the person's labels.

:func:`select_conditions` runs steps 1-4 up to the ranges and returns the fitted selector
(:class:`Selection`): the plots of the criteria read it. Nothing is kept between calls; a caller that
learns from the same demonstrations many times passes a :class:`PreselectionCache`.
:func:`write_outputs` writes ``tree.xml`` (when built), ``conditions.json`` and ``report.json``.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections import OrderedDict
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from bt_learner_ros.bt.tree import Condition, Node, count_nodes, to_xml
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.data.files import atomic_write_text, ensure_folder
from bt_learner_ros.errors import LearningError
from bt_learner_ros.learning.action_models import action_models
from bt_learner_ros.learning.goal import goal_conditions
from bt_learner_ros.learning.backchain import BackchainResult, backchain
from bt_learner_ros.learning.config import MIN_DEMONSTRATIONS, LearnConfig
from bt_learner_ros.learning.effects import check_goal, ensure_effects, ensure_goal_effect, ensure_needs
from bt_learner_ros.learning.goal_guards import final_states
from bt_learner_ros.learning.incidental import drop_incidental_preconditions
from bt_learner_ros.learning.preprocessing import (
    AlignedDemonstrations,
    align_actions,
    jitter,
    stretch_to_longest,
    where,
)
from bt_learner_ros.learning.preselection import CorrelationPreselector, DecisionTreePreselector
from bt_learner_ros.learning.ranges import ActionConditions, condition_ranges
from bt_learner_ros.learning.relevance import TaskRelevancePreselector
from bt_learner_ros.learning.replay import Replay, replay as replay_tree
from bt_learner_ros.learning.retries import enabler_retries
from bt_learner_ros.learning.selection import BaselineSelector, SSDSelector, VADSelector, VCASelector, make_selector


@dataclass
class LearnResult:
    """What :func:`learn` found.

    Attributes:
        built: whether backchaining built a tree.
        reason: why not ("" when built).
        tree: the tree (``bt_learner_ros.bt.tree`` model), ``None`` when not built.
        conditions: action -> its learned conditions, in demonstrated order.
        goal: the goal conditions (the last actions' post-conditions common to every demonstration's end).
        actions: the actions in demonstrated order (the first demonstration's when the orders differ).
        features_selected: the features used by at least one condition, in column order.
        n_nodes: N_nbt, nodes of the tree (0 when not built).
        seconds: learning time, seconds.
        config: the configuration used.
        features_preselected: F-hat, the candidates after pre-selection (all features without one).
        n_features: features in the demonstrations.
        n_demonstrations: demonstrations used (after jittering).
        participants: the participants of the demonstrations.
        plan: the order the tree runs the actions in, from the initial state, in the learned model.
        transient: action -> its pre-condition features checked once before it starts (see
            :mod:`bt_learner_ros.learning.backchain`).
        scene_conditions: (action or "goal", feature) of the learned conditions left out of the tree:
            no action achieves them and they hold in the initial state (see :mod:`bt_learner_ros.learning.backchain`).
        threshold: the selector's threshold M as used (chosen from the data when ``threshold_automatic``);
            None for the baseline.
        threshold_automatic: whether M was chosen from the data.
        task_objects: the objects the ``task`` pre-selection kept (empty for the other pre-selections).
        in_tree: which learned conditions the tree checks (:attr:`~.backchain.BackchainResult.in_tree`).
        conflicts: ``(action, feature, min, max, value)``: achievers that, in the model, leave the feature
            they were chosen for outside its range (:attr:`~.backchain.BackchainResult.conflicts`).
        goal_guards: ``(feature, min, max)`` checked with a goal condition that one horizontal offset alone
            made (:mod:`.goal_guards`).
        sources: the files the demonstrations were read from (before augmentation; in-memory ones
            are left out), so that plots and rebuilds find the data again.
        order_dependent: action -> its pre-condition features left out of the tree because different
            actions made them true in demonstrations of different orders (:mod:`.action_models`).
        replay: the tree replayed on the demonstrations it was learned from (:mod:`.replay`); None when
            no tree was built or the replay was not asked for.
        leave_one_out: each demonstration replayed on the tree learned without it
            (:func:`.replay.leave_one_out`); None when not computed (it costs a learning per
            demonstration: ``bt-learn learn``, ``bt-learn check`` and the evaluation compute it, not
            :func:`learn`) or with fewer than three demonstrations.
        scores: the fitted selector's criterion values, ``(action, "pre" | "post") -> feature -> score``
            (m^2, :attr:`Selection.scores`); empty for the baseline and for a tree rebuilt from
            conditions.
        effects_added: action -> the features added to its post-conditions because the selected ones
            already held at its start (:func:`~bt_learner_ros.learning.effects.ensure_effects`).
        effects_unseparated: action -> the demonstrations at whose start its post-conditions still hold (its
            start there lies within the noise margin of where other demonstrations of it end).
        incidental: action -> its pre-condition features removed as incidental: where the hand happened to
            be when it started (:mod:`.incidental`).
        needs_added: action -> the features added to its pre-conditions because the learned ones already held
            where the action always before it starts (:func:`~bt_learner_ros.learning.effects.ensure_needs`).
    """

    built: bool
    reason: str
    tree: Node | None
    conditions: dict[str, ActionConditions]
    goal: list[Condition]
    actions: list[str]
    features_selected: list[str]
    n_nodes: int
    seconds: float
    config: LearnConfig
    features_preselected: list[str] = field(default_factory=list)
    n_features: int = 0
    n_demonstrations: int = 0
    participants: list[str] = field(default_factory=list)
    plan: list[str] = field(default_factory=list)
    transient: dict[str, list[str]] = field(default_factory=dict)
    scene_conditions: list[tuple[str, str]] = field(default_factory=list)
    threshold: float | None = None
    threshold_automatic: bool = False
    task_objects: list[str] = field(default_factory=list)
    in_tree: set[tuple[str, str, str]] = field(default_factory=set)
    conflicts: list[tuple[str, str, float, float, float]] = field(default_factory=list)
    goal_guards: list[tuple[str, float, float]] = field(default_factory=list)
    sources: list[str] = field(default_factory=list)
    order_dependent: dict[str, list[str]] = field(default_factory=dict)
    replay: Replay | None = None
    leave_one_out: Replay | None = None

    def replay_json(self) -> dict | None:
        """``report.json``'s ``replay``: per action agreement and skipped actions on the tree's own
        demonstrations, and the same under ``leave_one_out`` (None when not computed); None without a replay."""
        if self.replay is None:
            return None
        return {**self.replay.summary(),
                "leave_one_out": self.leave_one_out.summary() if self.leave_one_out is not None else None}
    scores: dict[tuple[str, str], dict[str, float]] = field(default_factory=dict)
    effects_added: dict[str, list[str]] = field(default_factory=dict)
    effects_unseparated: dict[str, list[str]] = field(default_factory=dict)
    incidental: dict[str, list[str]] = field(default_factory=dict)
    needs_added: dict[str, list[str]] = field(default_factory=dict)

    def conditions_json(self) -> dict:
        """``conditions.json``: ``{action: {"pre": {feature: [min, max]}, "post": {...}}}``."""
        return {
            action: {
                "pre": {f: [lo, hi] for f, (lo, hi) in c.pre.items()},
                "post": {f: [lo, hi] for f, (lo, hi) in c.post.items()},
            }
            for action, c in self.conditions.items()
        }

    def report(self) -> dict:
        """``report.json``: the contract's keys (built, n_nodes, selector, threshold, preselect,
        features_selected, actions, seconds) and more."""
        return {
            "built": self.built,
            "reason": self.reason,
            "n_nodes": self.n_nodes,
            "selector": self.config.selector,
            "threshold": self.threshold,
            "threshold_automatic": self.threshold_automatic,
            "task_objects": list(self.task_objects),
            "conditions_in_tree": [{"action": a, "kind": k, "feature": f} for a, k, f in sorted(self.in_tree)],
            "model_conflicts": [{"action": a, "feature": f, "min": lo, "max": hi, "value": v}
                                for a, f, lo, hi, v in self.conflicts],
            "goal_guards": [{"feature": f, "min": lo, "max": hi} for f, lo, hi in self.goal_guards],
            "preselect": self.config.preselect,
            "features_selected": list(self.features_selected),
            "actions": list(self.actions),
            "seconds": self.seconds,
            "features_preselected": list(self.features_preselected),
            "n_features": self.n_features,
            "n_demonstrations": self.n_demonstrations,
            "participants": list(self.participants),
            "n_conditions": {
                a: {"pre": len(c.pre), "post": len(c.post)} for a, c in self.conditions.items()
            },
            "goal": [{"feature": g.feature, "min": g.min, "max": g.max} for g in self.goal],
            "plan": list(self.plan),
            "transient_preconditions": {a: list(f) for a, f in self.transient.items()},
            "scene_conditions": [{"of": owner, "feature": f} for owner, f in self.scene_conditions],
            "order_dependent_preconditions": {a: list(f) for a, f in self.order_dependent.items() if f},
            "effects_added": {a: list(f) for a, f in self.effects_added.items()},
            "effects_unseparated": {a: list(d) for a, d in self.effects_unseparated.items()},
            "incidental_preconditions": {a: list(f) for a, f in self.incidental.items()},
            "preconditions_added": {a: list(f) for a, f in self.needs_added.items()},
            "config": asdict(self.config),
            "demonstrations": list(self.sources),
            "replay": self.replay_json(),
        }


def _labelled_samples(aligned: AlignedDemonstrations) -> tuple[np.ndarray, np.ndarray]:
    """All labelled samples of all demonstrations: X (n, F) and their labels (n,)."""
    xs, ys = [], []
    for demo in aligned.demos:
        for seg in demo.segments:
            xs.append(demo.values[seg.start:seg.stop])
            ys.append(np.full(seg.length, seg.action, dtype=object))
    return np.concatenate(xs), np.concatenate(ys)


PRESELECTION_CACHE_SIZE = 64
"""F-hat sets a :class:`PreselectionCache` keeps: a whole evaluation grid (up to 19 participants x the
``dt`` and ``corr`` pre-selections, 38 entries) fits, and an entry is a list of names."""


class PreselectionCache:
    """F-hat of the ``dt`` and ``corr`` pre-selections, keyed by a digest of their input data and parameters.

    Pre-selection depends only on the demonstrations and its own parameters, not on the selector or its
    threshold, so a caller that learns from the same demonstrations many times (an evaluation grid, a
    threshold sweep: :func:`bt_learner_ros.evaluation.runner.evaluate`) passes one cache to every
    :func:`learn` and fits each pre-selection once. :func:`learn` without a cache fits it every time:
    no state outlives a call.

    Args:
        size: entries kept (least recently used dropped first).

    Attributes:
        hits, misses: lookups that found / did not find their entry.
    """

    def __init__(self, size: int = PRESELECTION_CACHE_SIZE) -> None:
        self.size = size
        self._entries: OrderedDict[tuple, list[str]] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, key: tuple) -> list[str] | None:
        """The F-hat stored under ``key`` (a copy), or None."""
        if key not in self._entries:
            self.misses += 1
            return None
        self.hits += 1
        self._entries.move_to_end(key)
        return list(self._entries[key])

    def put(self, key: tuple, selected: Sequence[str]) -> None:
        """Store F-hat under ``key``."""
        self._entries[key] = list(selected)
        self._entries.move_to_end(key)
        while len(self._entries) > self.size:
            self._entries.popitem(last=False)


def _task_relevance(aligned: AlignedDemonstrations, config: LearnConfig) -> TaskRelevancePreselector:
    """The ``task`` pre-selection fitted on the recorded demonstrations."""
    return TaskRelevancePreselector(config.contact_radius).fit(
        [(d.demo.values, d.demo.actions) for d in aligned.demos], aligned.feature_names)


def scope_to_task(pre: Mapping[str, Sequence[str]], post: Mapping[str, Sequence[str]],
                  recorded: AlignedDemonstrations, relevance: TaskRelevancePreselector
                  ) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """The selected conditions kept to the objects each action interacts with (a pure function: the
    selector's ``pre_`` / ``post_`` go in unchanged, the scoped copies come out). Not in the paper.

    Each action's conditions keep the objects it interacts with -- for post-conditions also those the
    actions that follow it in some demonstration interact with (the carry brings the trash over the
    trashcan the drop puts it in). The post-conditions of an action that ends a demonstration are the
    goal: they keep the relations of the pairs that touch during the task (the paper in the trashcan,
    the cup in the bin; not the paper's offset to the bin). A feature whose objects' distances are not
    tracked stays. The height of an object the action touches over its supports (``dz`` to the objects it
    rested on, :attr:`~.relevance.TaskRelevancePreselector.supports_`) stays too: a grasp that closes the
    hand and lifts the object a few centimetres shows only there.

    Args:
        pre, post: action -> selected feature names (a selector's ``pre_`` / ``post_``).
        recorded: the recorded demonstrations on the per-action stretched axis.
        relevance: the ``task`` pre-selection fitted on ``recorded``.

    Returns:
        The scoped ``pre`` and ``post``: action -> feature names, in the order given.
    """
    followers: dict[str, set[str]] = {}
    last: set[str] = set()
    for demo in recorded.demos:
        sequence = [segment.action for segment in demo.segments]
        for current, following in zip(sequence, sequence[1:]):
            followers.setdefault(current, set()).add(following)
        last.add(sequence[-1])
    touching = {frozenset(pair) for pairs in relevance.contacts_.values() for pair in pairs}

    judged = set(relevance.task_objects_) | set(relevance.scenery_)
    scoped: dict[str, dict[str, list[str]]] = {"pre": {}, "post": {}}
    for kind, selected in (("pre", pre), ("post", post)):
        chosen = scoped[kind]
        for action, features in selected.items():
            chosen[action] = list(features)
            objects = relevance.action_objects(action)
            if objects is None:
                continue
            if kind == "post" and action in last:  # the goal: the end state, as the contacts the task made
                chosen[action] = [f for f in chosen[action] if feature_objects(f) is None
                                  or frozenset(feature_objects(f)) in touching
                                  or not set(feature_objects(f)) <= judged]
                continue
            if kind == "post":
                for following in followers.get(action, ()):
                    objects |= relevance.action_objects(following) or set()
            heights = {f for f in relevance.support_features_ if set(feature_objects(f) or ()) & objects}
            chosen[action] = [f for f in chosen[action] if f in heights
                              or all(o in objects or o not in judged for o in feature_objects(f) or ())]
    return scoped["pre"], scoped["post"]


def _preselect(aligned: AlignedDemonstrations, config: LearnConfig,
               relevance: TaskRelevancePreselector | None = None,
               cache: PreselectionCache | None = None) -> list[str]:
    """F-hat, from the demonstrations as recorded (``aligned`` holds no jittered copies: pre-selection
    separates actions or groups features, and noisy copies of the same samples only make a decision tree
    split on noise). ``relevance``: the ``task`` pre-selection already fitted on ``aligned``; ``cache``:
    where the ``dt`` / ``corr`` results of earlier calls are kept (see :class:`PreselectionCache`)."""
    names = aligned.feature_names
    if config.preselect == "none" or config.selector == "baseline":
        return list(names)
    if config.preselect == "task":
        return list((relevance or _task_relevance(aligned, config)).selected_)
    if config.preselect == "dt":
        X, y = _labelled_samples(aligned)
        data: tuple = (X, y.astype(str))
        params: tuple = ("dt", config.dt_max_depth, config.seed)
    else:
        stretched = stretch_to_longest([d.values for d in aligned.demos])
        data, params = (stretched,), ("corr",)
    key: tuple = ()
    if cache is not None:
        digest = hashlib.sha1()
        for array in data:
            digest.update(np.ascontiguousarray(array).tobytes() if array.dtype != object
                          else "\x1f".join(array).encode())
            digest.update(str(array.shape).encode())
        key = (*params, tuple(names), digest.hexdigest())
        found = cache.get(key)
        if found is not None:
            return found
    if config.preselect == "dt":
        selected = DecisionTreePreselector(max_depth=config.dt_max_depth, random_state=config.seed).fit(
            data[0], data[1], names).selected_
    else:
        selected = CorrelationPreselector().fit(data[0], names).selected_
    if cache is not None:
        cache.put(key, selected)
    return list(selected)


@dataclass
class Selection:
    """Steps 1-4 of :func:`learn` up to the ranges: what condition selection saw and chose.

    Attributes:
        recorded: the demonstrations as recorded, on the per-action stretched axis (ranges, models).
        aligned: what the selector saw: ``recorded`` plus the jittered copies (``recorded`` itself
            without jittering).
        candidates: F-hat, the pre-selection's candidates (all features without one).
        selector: the fitted selector; its ``pre_`` / ``post_`` / ``scores_`` / ``threshold_`` as fitted.
        relevance: the fitted ``task`` pre-selection (None for the other pre-selections).
        pre, post: action -> the features whose ranges are learned: the selector's, scoped to the
            task's objects (:func:`scope_to_task`) when the configuration says so.
    """

    recorded: AlignedDemonstrations
    aligned: AlignedDemonstrations
    candidates: list[str]
    selector: VADSelector | SSDSelector | VCASelector | BaselineSelector
    relevance: TaskRelevancePreselector | None
    pre: dict[str, list[str]]
    post: dict[str, list[str]]

    @property
    def scores(self) -> dict[tuple[str, str], dict[str, float]]:
        """The selector's criterion values, ``(action, "pre" | "post") -> feature -> score`` (m^2; see
        :meth:`~bt_learner_ros.learning.selection._PhaseSelector.fit`); empty for the baseline."""
        return dict(getattr(self.selector, "scores_", {}))


def select_conditions(demos: Sequence[Demonstration], config: LearnConfig,
                      preselection_cache: PreselectionCache | None = None) -> Selection:
    """Steps 1-4 of :func:`learn` (figure 1) without the ranges: jittering, alignment, pre-selection,
    condition selection, scoping. :func:`learn` calls it; so do the plots of the criteria
    (:mod:`bt_learner_ros.learning.plots`), so that they show what learning selected by construction.

    Args:
        demos: the demonstrations (see :func:`learn`).
        config: how (validated by the caller).
        preselection_cache: see :class:`PreselectionCache`; None = fit the pre-selection.

    Raises:
        DatasetError, LearningError: as :func:`learn`.
    """
    demos = list(demos)
    if not demos:
        raise LearningError("no demonstrations given")
    if config.selector != "baseline" and len(demos) < MIN_DEMONSTRATIONS:
        raise LearningError(
            f"selector {config.selector} compares demonstrations and needs at least {MIN_DEMONSTRATIONS}, "
            f"got {len(demos)} ({where(demos[0])})"
        )
    least = 1 if config.selector == "baseline" else MIN_DEMONSTRATIONS
    recorded = align_actions(demos, min_instances=least)
    if config.jitter_copies:
        aligned = align_actions(jitter(demos, config.jitter_copies, config.jitter_sigma, config.seed))
    else:
        aligned = recorded
    # the task pre-selection, fitted once: its candidates, its per-action contacts, its task objects
    relevance = (_task_relevance(recorded, config)
                 if config.preselect == "task" and config.selector != "baseline" else None)
    candidates = _preselect(recorded, config, relevance, preselection_cache)
    selector = make_selector(config.selector, config.threshold, config.n_p, config.window, config.baseline_features,
                             n_sources=len(demos))
    selector.fit(aligned, candidates)
    pre = {a: list(f) for a, f in selector.pre_.items()}
    post = {a: list(f) for a, f in selector.post_.items()}
    if relevance is not None and config.scope_conditions:
        pre, post = scope_to_task(pre, post, recorded, relevance)
    return Selection(recorded, aligned, list(candidates), selector, relevance, pre, post)


def learn(demos: Sequence[Demonstration], config: LearnConfig | None = None, *,
          preselection_cache: PreselectionCache | None = None, replay: bool = True) -> LearnResult:
    """Learn action conditions and a Behavior Tree from demonstrations (one participant's).

    Args:
        demos: the demonstrations; same feature columns; the actions in any order, some possibly
            showing only a subset; every action at least twice (but for the baseline); ending in a
            common goal.
        config: how; default :class:`LearnConfig()`.
        preselection_cache: keeps the ``dt`` / ``corr`` pre-selections across calls on the same
            demonstrations (:class:`PreselectionCache`); None = fit them in this call.
        replay: replay the tree built on the demonstrations (:attr:`LearnResult.replay`; its time is
            not in ``seconds``).

    Returns:
        The result; ``built=False`` with ``reason`` when backchaining could not build a tree.

    Raises:
        DatasetError, LearningError: bad input, with a one-line message (inconsistent action
            sequences, a feature never observed, too few demonstrations for the method, ...).
    """
    config = config if config is not None else LearnConfig()
    config.validate()
    started = time.perf_counter()
    demos = list(demos)
    selection = select_conditions(demos, config, preselection_cache)
    # ranges from the demonstrations as recorded: jittered copies only widen them by their own noise
    conditions = condition_ranges(selection.recorded, selection.pre, selection.post, config.n_p, config.margin,
                                  config.relative_margin, config.tolerance_interval, config.discriminate)
    # every action's post-conditions must fail at its start (else the tree skips it): add its effect where not
    # (not to the baseline's: its feature list is given)
    effects, unseparated = (ensure_effects(selection.recorded, conditions, selection.candidates, config.n_p,
                                           config.margin, config.relative_margin, config.tolerance_interval,
                                           config.discriminate)
                            if config.check_effects and config.selector != "baseline" else ({}, {}))
    if config.check_effects and config.selector != "baseline":  # the goal must fail where each demonstration starts
        for action, features in ensure_goal_effect(selection.recorded, conditions, selection.candidates, config.n_p,
                                                   config.margin, config.relative_margin, config.tolerance_interval,
                                                   config.discriminate, config.actor).items():
            effects.setdefault(action, []).extend(f for f in features if f not in effects.get(action, []))
    incidental = (drop_incidental_preconditions(selection.recorded, conditions, selection.relevance, config.actor,
                                                config.n_p, config.margin)
                  if selection.relevance is not None and config.drop_incidental_preconditions else {})
    # every action's pre-conditions must fail where the action always before it starts (else the tree skips that one)
    needs = (ensure_needs(selection.recorded, conditions, selection.candidates, config.n_p, config.margin,
                          config.relative_margin, config.tolerance_interval, config.discriminate, config.actor)
             if config.check_effects and config.selector != "baseline" else {})
    selector = selection.selector
    task_objects = list(selection.relevance.task_objects_) if selection.relevance is not None else []
    result = build_from_conditions(selection.recorded, conditions, config, candidates=selection.candidates,
                                   sources=[d.source for d in demos], started=started,
                                   n_demonstrations=len(demos) * (1 + config.jitter_copies),
                                   threshold=getattr(selector, "threshold_", None),
                                   threshold_automatic=bool(getattr(selector, "automatic_", False)),
                                   task_objects=task_objects, effects_added=effects,
                                   effects_unseparated=unseparated, replay=replay)
    result.scores = selection.scores
    result.incidental = incidental
    result.needs_added = needs
    return result


def build_from_conditions(aligned: AlignedDemonstrations, conditions: dict[str, ActionConditions],
                          config: LearnConfig, *, candidates: Sequence[str] | None = None,
                          sources: Sequence[str] = (), started: float | None = None,
                          n_demonstrations: int | None = None, threshold: float | None = None,
                          threshold_automatic: bool = False, task_objects: Sequence[str] = (),
                          effects_added: dict[str, list[str]] | None = None,
                          effects_unseparated: dict[str, list[str]] | None = None,
                          replay: bool = True) -> LearnResult:
    """The steps after condition selection: action models, goal, backchaining (figure 1, steps 5-6), and
    the tree replayed on ``aligned``'s demonstrations (step 7, not counted in ``seconds``).

    Shared by :func:`learn` and by rebuilding a tree from edited conditions
    (:mod:`bt_learner_ros.learning.corrections`).

    Args:
        aligned: the recorded demonstrations on the per-action stretched axis.
        conditions: action -> its conditions (ranges in metres), every action of ``aligned``.
        config: the configuration (``n_p``, layout flags, goal and re-check rules).
        candidates: F-hat, for the report; default all features.
        sources: the files of the demonstrations (before augmentation), for the report.
        started: ``time.perf_counter()`` when learning started (default: now), for ``seconds``.
        n_demonstrations: demonstrations used, jittered copies included (default: those of ``aligned``).
        threshold, threshold_automatic, task_objects, effects_added, effects_unseparated: what selection
            found, for the report.
        replay: replay the tree on the demonstrations (:attr:`LearnResult.replay`).

    Raises:
        LearningError: with ``config.check_effects``, a goal that already holds at the start of a
            demonstration (:func:`~bt_learner_ros.learning.effects.check_goal`).
    """
    started = time.perf_counter() if started is None else started
    models = action_models(aligned, conditions, config.n_p, config.invariant_share, config.actor,
                           config.model_side_effects, config.margin)
    goal = goal_conditions(aligned, conditions, config.actor, config.rest_goal, config.n_p, config.margin,
                           config.tolerance_interval, config.centred_goal, config.contact_radius)
    if config.check_effects:
        check_goal(aligned, [g.condition for g in goal])
    initial = dict(zip(aligned.feature_names, aligned.initial_values().tolist()))
    chained: BackchainResult = backchain(goal, models, initial, split_transient=config.split_transient,
                                         reactive_fallback=config.reactive_fallback,
                                         check_scene_conditions=config.check_scene_conditions,
                                         recovery_budget=config.recovery_budget,
                                         preceding=aligned.preceding(),
                                         check_undone_preconditions=config.check_undone_preconditions,
                                         actor=config.actor,
                                         final_states=(final_states(aligned, config.n_p)
                                                       if config.guard_goal_conditions else ()),
                                         model_margin=config.margin if config.model_margin else 0.0,
                                         retries=(enabler_retries(aligned, config.actor, config.n_p, config.margin)
                                                  if config.retry_enablers else None))
    used = {f for c in conditions.values() for f in (*c.pre, *c.post)}
    seconds = time.perf_counter() - started
    result = LearnResult(
        built=chained.built,
        reason=chained.reason,
        tree=chained.tree,
        conditions={a: conditions[a] for a in aligned.actions},
        goal=[g.condition for g in goal],
        actions=list(aligned.actions),
        features_selected=[f for f in aligned.feature_names if f in used],
        n_nodes=count_nodes(chained.tree) if chained.tree is not None else 0,
        seconds=seconds,
        config=config,
        features_preselected=list(aligned.feature_names if candidates is None else candidates),
        n_features=len(aligned.feature_names),
        n_demonstrations=aligned.n_demonstrations if n_demonstrations is None else int(n_demonstrations),
        participants=sorted({d.demo.participant for d in aligned.demos}),
        plan=list(chained.plan),
        transient={m.action: [p.condition.feature for p in m.pre if not p.stable] for m in models},
        scene_conditions=sorted({(owner, c.feature) for owner, c in chained.scene_conditions}),
        sources=[s for s in sources if s],
        threshold=threshold,
        threshold_automatic=threshold_automatic,
        task_objects=list(task_objects),
        in_tree=set(chained.in_tree),
        conflicts=[(action, c.feature, c.min, c.max, value) for action, c, value in chained.conflicts],
        goal_guards=[(c.feature, c.min, c.max) for c in chained.goal_guards],
        order_dependent={m.action: list(m.order_dependent) for m in models},
        effects_added={a: list(f) for a, f in (effects_added or {}).items()},
        effects_unseparated={a: list(f) for a, f in (effects_unseparated or {}).items()},
    )
    if replay and chained.tree is not None:
        result.replay = replay_tree(chained.tree, aligned.demos, aligned.feature_names, result.actions)
    return result


def write_outputs(result: LearnResult, out_dir: Path | str, extra: dict | None = None) -> None:
    """Write ``tree.xml`` (only when built; a stale one is removed), ``conditions.json`` and
    ``report.json`` into ``out_dir``, each atomically. The report's ``demonstrations`` lists the
    demonstrations' files relative to ``out_dir`` (absolute when that is not possible); ``extra`` is
    merged into the report.

    Raises:
        OutputError: ``out_dir`` exists and is not a folder, or cannot be created.
    """
    out = ensure_folder(out_dir)
    if result.tree is not None:
        atomic_write_text(out / "tree.xml", to_xml(result.tree))
    else:
        (out / "tree.xml").unlink(missing_ok=True)
    atomic_write_text(out / "conditions.json", json.dumps(result.conditions_json(), indent=2) + "\n")
    report = result.report()
    report["demonstrations"] = [relative_to(source, out) for source in result.sources]
    report.update(extra or {})
    atomic_write_text(out / "report.json", json.dumps(report, indent=2) + "\n")


def relative_to(path: str | Path, folder: Path) -> str:
    """``path`` relative to ``folder`` when both are on one file system tree, else absolute (POSIX form)."""
    try:
        return Path(os.path.relpath(Path(path).resolve(), folder.resolve())).as_posix()
    except ValueError:  # another drive (Windows)
        return Path(path).resolve().as_posix()
