"""Building a reactive Behavior Tree by backchaining from the goal.

The paper adopts the BT building of Scherf et al. 2023 (ILBERT), which uses the backchaining of
Colledanchise & Oegren ("Behavior Trees in Robotics and AI", section 3.5; "Towards Blended Reactive
Planning and Acting using Behavior Trees", 2019): start from the goal conditions; a condition that
does not hold is replaced by a *postcondition-precondition-action* (PPA) subtree

    ReactiveFallback(c, PPA(a_1), PPA(a_2), ...)        PPA(a) = all pre-conditions of a, then RunAction(a)

with the actions ``a_i`` whose post-conditions achieve ``c``, and the pre-conditions of ``a_i`` are
expanded the same way when they do not hold. As in Colledanchise & Oegren's planner, a condition is
expanded when ticking the tree reaches it and it fails; the tree is ticked against a model of the
world made of the learned conditions (STRIPS reading: the initial state is the demonstrations'
mean initial state, running ``a`` sets each of its post-condition features to the mean value it has
at the end of ``a`` in the demonstrations, every other feature keeps its value; actions complete in
one tick). The loop repeats until the goal holds in the model, so every action appears only where
the plan needs it, not once per condition.

Achievers (:mod:`.achievers`): the actions whose post-condition range overlaps the condition and
that change its feature (it did not lie in the range when they started), closest before the action
that needs it first; two last resorts when there is none (a post-condition that already held when the
action started; an action that moved the feature into range without selecting it).

Scene conditions: a learned condition that holds in the demonstrations' initial state and that no
action performed before it (in at least one demonstration, ``preceding``) achieves -- the hand's rest pose before a
motion, where the trash stood, distances between static distractors -- describes the scene the
demonstrations started in, not something the robot
can bring about. Checking it in the tree could only make the tree fail where it could act (after
the trash is knocked to a new spot, "the trash stands where it stood" is false, and no action makes
it true), so such conditions are kept in the learned conditions but not put in the tree; they are
reported as ``scene_conditions``. A condition that no action achieves and that does not hold
initially still ends the build (below).

Undone pre-conditions (``check_undone_preconditions``): judging a condition by the initial state
alone calls scenery what the task needs but the demonstrations happened to start with -- the hand's
rest height equals the height over the trash that the grasp needs. The paper's tree checks every
pre-condition (a PPA is all pre-conditions of its action, then the action). A pre-condition that holds
initially is kept in the tree when some action ends, in the demonstrations, with its feature outside the
range (the drop leaves the hand high above the trash: another action can undo it; the action's own
motion is the transient layout's case) and an action that comes before it in a demonstration holds it
by its post-condition (the reach: it can be restored) -- a relation of the actor (the hand), which an
action moves; a relation between two objects that an action merely held (the cup's height to the
trashcan while the paper is dropped, in the tidy-up) is not restored by it. It holds in the model's
nominal run, so the plan does not change; the recovery expansions give it that restorer (the plain
ILBERT rule, :mod:`.recovery`), so that after a disturbance the tree redoes the reach instead of
grasping from wherever the hand is. What no action changes (distances between static objects, the
trashcan's height under the trash) stays a scene condition.

Order: the demonstrations may show the actions in different orders; backchaining orders them from
their conditions alone (an action runs when its pre-conditions hold, and those are achieved first), the
way PA-BT derives ordering constraints. The demonstrated order of ``actions`` only breaks ties between
achievers, and scene conditions are judged by what precedes an action in any demonstration.

Recovery expansions (:mod:`.recovery`): once the plan is found, the conditions it left bare (they
held in the nominal run) are given their achievers too, within ``recovery_budget`` times the plan's
nodes, so that the tree can restore them when the world breaks them.

Conflicts, resolved where a tree exists. An achiever *really* achieves a condition when the value its
model leaves the feature at lies in the range; one whose post-condition range only overlaps it is a
conflict -- the model takes it as achieved, the robot repeats it at run time. A later kind of
achiever that really achieves the condition is taken instead (:func:`.achievers.find_achievers`: the
grasp that closes the hand to the cup after the reach ended just outside the range the carry needs,
which without this led the plan into re-reaching, then into a cycle; tidy-up shown in one order).
And a condition that fails with no achiever off its branch, after an action of an earlier sibling
subtree undid it, is PA-BT's conflict: the subtree that needs it is moved before the one that undid it
(:mod:`.conflicts`), and the plan goes on. Where no move helps, the planner backtracks: the innermost
expanded condition above the cycle that has achievers of another kind left
(:func:`.achievers.achiever_options`: the regular achievers when the preferred ones were a later kind's
that really achieve the condition, the plain ILBERT rule's, the implicit ones) is expanded with them
instead (stacking, seed 0, p04 at the paper's VAD 3e-3 without pre-selection: the achiever that really
achieves "cube2 on cube1" led into a cycle through the placing of cube3; backtracking builds 1564 nodes).

Failure, never a hang: a failing condition without any achiever ends the build with a reason naming
the action, the feature, its range and its value in the model (an initial-state requirement that does
not hold); a condition whose achievers are all already being expanded on the same branch, where no
move and no other achiever above resolves it, ends it with a cycle reason (kept in the reason when the
backtracking then ends at a bound); expansions (moves included) and tree size are bounded.
Conflicts that no achiever resolves are reported with the tree (``BackchainResult.conflicts``).

The layout (:mod:`.tree_layout`): stable pre-conditions are re-checked every tick (ReactiveSequence),
transient ones -- which the action's own motion invalidates -- are checked once before it starts
(memory Sequence), so the tree reacts to the world without oscillating.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Collection, Mapping, Sequence

from bt_learner_ros.bt.tree import Condition, Node
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.errors import TreeBuildError
from bt_learner_ros.learning.achievers import achiever_options, achievers, implicit_achievers
from bt_learner_ros.learning.config import DEFAULT_ACTOR, DEFAULT_RECOVERY_BUDGET
from bt_learner_ros.learning.conflicts import undoing_sibling
from bt_learner_ros.learning.goal_guards import guard_goal_slots
from bt_learner_ros.learning.plan_tree import ModelRun, Slot, checked, make_ppa, ppa_size, tick_slots
from bt_learner_ros.learning.recovery import expand_for_recovery
from bt_learner_ros.learning.strips import ActionModel, GoalCondition, PreCondition, describe, holds
from bt_learner_ros.learning.tree_layout import Layout, to_node

__all__ = ["DEFAULT_MAX_EXPANSIONS", "DEFAULT_MAX_NODES", "DEFAULT_RECOVERY_BUDGET", "ActionModel",
           "BackchainResult", "GoalCondition", "PreCondition", "achievers", "backchain", "implicit_achievers",
           "require_built"]

DEFAULT_MAX_EXPANSIONS = 2000
"""A bound that ends a build that does not converge, not a budget that shapes trees: on every participant of
``bt-learn simulate --seed 0`` and ``--seed 21`` of the three tasks in both styles, the default learner's
builds take at most 8 expansions and the paper's steps (``--paper --preselect none``, VAD 1e-3) at most 132
(stacking); 2000 is 15 times that."""
DEFAULT_MAX_NODES = 200_000
"""A bound on the tree's size, for the same reason: the largest tree of those builds has 384 nodes with the
defaults and 1765 with the paper's steps (stacking, lift style); a tree of 200 000 nodes is no longer one a
person can read or Groot2 can draw."""


@dataclass
class BackchainResult:
    """The outcome of :func:`backchain`.

    Attributes:
        tree: the tree, ``None`` when it could not be built.
        reason: why not ("" when built).
        expansions: how many conditions were expanded.
        plan: the actions in the order the final tree runs them in the model, from the initial state.
        scene_conditions: ``(owner, condition)`` of the learned conditions left out of the tree.
        in_tree: which learned conditions the tree checks: ``(action, "pre", feature)`` for a
            pre-condition of ``action`` in its PPA, ``(action, "post", feature)`` for a condition on
            ``feature`` that the tree achieves by running ``action`` or, in the model's run of the built tree,
            finds holding on the value ``action`` left it at by that post-condition (the drop's bare "over the
            trashcan" after the carry that was run for another of its pre-conditions;
            :attr:`~.plan_tree.ModelRun.confirmed`), ``("goal", "goal", feature)``.
        conflicts: ``(action, condition, value)`` where, in the model run of the built tree, ``action`` was
            run to achieve ``condition`` but leaves its feature at ``value``, outside the range (the
            post-condition range only overlaps it): found at build time, a place where the robot may
            repeat the action at run time.
        goal_guards: the conditions added to goal checks that one horizontal offset alone made
            (:mod:`.goal_guards`).
    """

    tree: Node | None
    reason: str = ""
    expansions: int = 0
    plan: list[str] = field(default_factory=list)
    scene_conditions: list[tuple[str, Condition]] = field(default_factory=list)
    in_tree: set[tuple[str, str, str]] = field(default_factory=set)
    conflicts: list[tuple[str, Condition, float]] = field(default_factory=list)
    goal_guards: list[Condition] = field(default_factory=list)

    @property
    def built(self) -> bool:
        return self.tree is not None


class _SceneConditions:
    """Judges which learned conditions are scene conditions (module doc) and collects them."""

    def __init__(self, actions: Sequence[ActionModel], initial: Mapping[str, float], check: bool,
                 preceding: Mapping[str, Collection[str]] | None, undone: bool = False, actor: str = "") -> None:
        if preceding is None:
            preceding = {a.action: {b.action for b in actions[:i]} for i, a in enumerate(actions)}
        self.actions, self.initial, self.check, self.preceding = actions, initial, check, preceding
        self.undone, self.actor = undone, actor
        self.every = {a.action for a in actions}
        self.judged: dict[tuple[Condition, str | None], bool] = {}
        self.found: list[tuple[str, Condition]] = []

    def __call__(self, condition: Condition, owner: str | None) -> bool:
        """False for a scene condition: it holds in the initial state and no action that comes before
        ``owner`` in a demonstration achieves it -- and, with ``undone``, it has no restorers
        (:meth:`restorers`)."""
        key = (condition, owner)
        if key not in self.judged:
            before = set(self.preceding.get(owner, ())) if owner is not None else self.every
            self.judged[key] = (self.check or not holds(condition, self.initial)
                                or any(m.action in before for m in achievers(condition, self.actions, owner))
                                or (self.undone and bool(self.restorers(condition, owner))))
            if not self.judged[key]:
                self.found.append((owner or "goal", condition))
        return self.judged[key]

    def restorers(self, condition: Condition, owner: str | None) -> list[ActionModel]:
        """The actions that restore an undone pre-condition of ``owner`` (module doc, "Undone
        pre-conditions"): empty unless an action other than ``owner`` ends, in the demonstrations, with the
        feature outside the range (it can undo it); then the actions that come before ``owner`` in a
        demonstration and hold the condition by their post-condition (the plain ILBERT rule), best first.
        With an ``actor``, only the actor's relations are restored: an action moves the actor, and a relation
        between two objects that it held by its post-condition without changing it is not its doing."""
        feature = condition.feature
        if owner is None or (self.actor and self.actor not in (feature_objects(feature) or ())):
            return []
        if not any(m.action != owner and feature in m.end and not condition.holds(m.end[feature])
                   for m in self.actions):
            return []
        before = set(self.preceding.get(owner, ()))
        return [m for m in achievers(condition, self.actions, owner, held_at_start=True) if m.action in before]


def backchain(goal: Sequence[GoalCondition | Condition], actions: Sequence[ActionModel],
              initial: Mapping[str, float], split_transient: bool = True, reactive_fallback: bool = False,
              check_scene_conditions: bool = False, recovery_budget: float = DEFAULT_RECOVERY_BUDGET,
              max_expansions: int = DEFAULT_MAX_EXPANSIONS, max_nodes: int = DEFAULT_MAX_NODES,
              preceding: Mapping[str, Collection[str]] | None = None,
              check_undone_preconditions: bool = False, actor: str = DEFAULT_ACTOR,
              final_states: Sequence[Mapping[str, float]] = (), model_margin: float = 0.0,
              retries: Mapping[str, str] | None = None) -> BackchainResult:
    """Build the tree that achieves ``goal`` from ``initial`` with ``actions`` (see the module doc).

    Args:
        goal: the goal conditions (checked in ``order``, earliest first).
        actions: the actions' learned models, in demonstrated order.
        initial: feature -> value in the initial state (metres).
        check_scene_conditions: also put scene conditions (see the module doc) in the tree; default
            ``False``: they are left out and reported.
        recovery_budget: after the plan is found, also expand the conditions it left bare, adding at
            most this many times the plan's nodes (see the module doc); 0 = none; default
            :data:`~bt_learner_ros.learning.config.DEFAULT_RECOVERY_BUDGET` (the paper's columns: 1).
        split_transient: lay out transient pre-conditions in a memory Sequence (the default); ``False``
            re-checks every pre-condition every tick (the naive layout, which oscillates when an action
            invalidates its own pre-condition).
        reactive_fallback: expand a condition into a ``ReactiveFallback`` (the achiever is halted the
            moment the condition holds); default ``Fallback``, see the module doc.
        max_expansions, max_nodes: bounds that end the build with a reason.
        preceding: action -> the actions that come before it in at least one demonstration (for scene
            conditions); default: the actions before it in ``actions``' order.
        check_undone_preconditions: keep in the tree a pre-condition that holds in the initial state when an
            action undoes it and another restores it (module doc, "Undone pre-conditions"), and give it
            its restorer in the recovery expansions; default ``False``, as
            :class:`~bt_learner_ros.learning.config.LearnConfig`'s (the scene rule; docs/method.md gives the
            measurement: on, stacking lost 0.10 of its runs in new scenes).
        actor: the object that acts (the hand): only its relations are restored (module doc); "" = any
            relation. Default: :class:`~bt_learner_ros.learning.config.LearnConfig`'s.
        final_states: each demonstration's end state (feature -> value): a goal condition on one
            horizontal offset of a pair also checks the other where a later goal condition's achiever
            needs it and every end state has it (:mod:`.goal_guards`); empty (the default) = none added.
        model_margin: in the model's run, a bare condition on a feature an action set holds only that far
            inside its range, and an achiever really achieves a condition only with its effect that far
            inside (:func:`~.plan_tree.holds_in_model`); metres, default 0 (anywhere in the range).
        retries: action -> the enabler its leaves retry through (:mod:`.retries`): the plan's leaves always get
            theirs, a recovery expansion pays for its own out of the recovery budget; default None: no retries.

    Returns:
        The tree, or ``tree=None`` with the reason.
    """
    goals = [g if isinstance(g, GoalCondition) else GoalCondition(g) for g in goal]
    # the same range twice (two last actions' post-conditions narrowed alike at rest): checked once
    goals = [g for i, g in enumerate(goals) if all(h.condition != g.condition for h in goals[:i])]
    if not goals:
        return BackchainResult(None, "empty goal: no post-condition was selected for the last action")
    in_tree = _SceneConditions(actions, initial, check_scene_conditions, preceding, check_undone_preconditions,
                               actor)
    goals = [g for g in goals if in_tree(g.condition, None)]
    if not goals:
        return BackchainResult(None, "no goal condition is changed by the demonstrated actions: every one holds in "
                                     "the initial state and no action achieves it", 0, [], in_tree.found)
    goal_slots = [Slot(g.condition, True, None, ()) for g in sorted(goals, key=lambda g: g.order)]
    n_nodes = len(goal_slots) + (1 if len(goal_slots) > 1 else 0)
    expansions = 0
    moved: set[tuple[int, int, int]] = set()
    first_cycle = ""  # the first cycle backtracked out of, for the reason of a build that then hits a bound
    while True:
        run = ModelRun(dict(initial), margin=model_margin)
        if tick_slots(goal_slots, run):
            retries = dict(retries or {})
            if recovery_budget > 0:  # may merge goal slots
                expand_for_recovery(goal_slots, actions, in_tree, [int(recovery_budget * n_nodes)], split_transient,
                                    in_tree.restorers if check_undone_preconditions else None, retries)
            guards = guard_goal_slots(goal_slots, run.held_by, final_states, actor)
            tree = to_node(goal_slots, Layout(split_transient, reactive_fallback, retries))
            # the root ReactiveSequence re-checks every goal condition at every tick, up to the one where the last
            # action ends: each on the value that the action which set it last left it at
            run.confirmed |= {(run.effect_of[c.feature], c.feature) for g in goal_slots for c in (g.condition, *g.also)
                              if c.feature in run.effect_of}
            confirmed = {(action, "post", feature) for action, feature in run.confirmed}
            return BackchainResult(tree, "", expansions, run.executed, in_tree.found, checked(goal_slots) | confirmed,
                                   list(run.conflicts), guards)
        slot = run.failed
        if slot is None:  # pragma: no cover - a failing tick always fails at a bare condition
            return BackchainResult(None, "the goal does not hold and no condition can be expanded", expansions)
        if expansions >= max_expansions:
            return BackchainResult(None, f"gave up after {max_expansions} expansions without reaching the goal "
                                         f"(last: {describe(slot.condition)}){first_cycle}", expansions)
        options, candidates = achiever_options(slot.condition, actions, slot.owner, slot.excluded, model_margin)
        if not options:
            move = undoing_sibling(run)  # PA-BT's conflict handling (module doc)
            if move is not None and move.key not in moved:
                moved.add(move.key)
                move.apply()
            else:
                usable = _another_achiever(run, in_tree)  # backtrack (module doc)
                if usable is None:
                    return BackchainResult(None, _no_achiever_reason(slot, candidates, run), expansions)
                first_cycle = first_cycle or f"; before backtracking, {_no_achiever_reason(slot, candidates, run)}"
                n_nodes += sum(ppa_size(model, split_transient) for model in usable) + 1
            expansions += 1
            continue
        usable = _not_needing_ancestors(options[0], run.failed_trail)
        slot.expansion = [make_ppa(model, slot.path, in_tree) for model in usable]
        slot.alternatives = options[1:]
        n_nodes += sum(ppa_size(model, split_transient) for model in usable) + 1  # + the Fallback
        expansions += 1
        if n_nodes > max_nodes:
            return BackchainResult(None, f"tree would exceed {max_nodes} nodes (after {expansions} expansions)"
                                         f"{first_cycle}", expansions)


def _not_needing_ancestors(usable: list[ActionModel], trail: Sequence[tuple[list[Slot], Slot]]) -> list[ActionModel]:
    """``usable`` without the achievers that need what the branch is achieving: an achiever with a
    pre-condition on the feature of a condition above it on the branch, in about that condition's range
    (the middle of its range lies in it). A Fallback ticks its achievers only while its condition fails,
    so such a pre-condition fails whenever the tree gets to the achiever's subtree, but where the two
    ranges differ: it runs its action there only by a margin's chance -- carrying cube3 onto cube2
    "achieves" the hand near cube2, but needs cube2 on cube1, which the branch is on its way to (stacking,
    seed 21: 299 -> 213 nodes for p01; N_nbt 309.7 -> 251.4, execution unchanged). The first achiever is
    always kept (whether a tree is built, and what a recovery tries, do not change)."""
    above = [s.condition for _, s in trail[:-1]]

    def needs_above(model: ActionModel) -> bool:
        return any(p.condition.feature == c.feature and c.holds(0.5 * (p.condition.min + p.condition.max))
                   for p in model.pre for c in above)

    return usable[:1] + [m for m in usable[1:] if not needs_above(m)]


def _another_achiever(run: ModelRun, in_tree: _SceneConditions) -> list[ActionModel] | None:
    """Backtracking out of a cycle: the innermost expanded condition above ``run.failed`` that has
    achievers of another kind left (:func:`~.achievers.achiever_options`) is expanded with the next of
    them instead; returns them, or None when no condition above has any left."""
    for _siblings, slot in reversed(run.failed_trail[:-1]):
        if slot.alternatives:
            usable = slot.alternatives.pop(0)
            slot.expansion = [make_ppa(model, slot.path, in_tree) for model in usable]
            return usable
    return None


def _no_achiever_reason(slot: Slot, candidates: Sequence[ActionModel], run: ModelRun) -> str:
    """Why ``slot`` cannot be expanded: no achiever at all (an unachievable condition), or only
    achievers already being expanded on its branch (a cycle)."""
    owner = f"pre-condition of {slot.owner}" if slot.owner else "goal condition"
    feature = slot.condition.feature
    if not candidates:
        value = run.state.get(feature, math.nan)
        where = f"after {run.setter[feature]}" if feature in run.setter else "in the demonstrations' initial state"
        return (f"unachievable {owner}: {describe(slot.condition)} -- no action's post-condition brings "
                f"{feature} into this range, no demonstrated action moved it there, and it does not hold {where} "
                f"({feature} = {value:.4g})")
    return (f"cycle: achieving {owner} {describe(slot.condition)} needs "
            f"{', '.join(m.action for m in candidates)}, already being expanded on this branch "
            f"({' > '.join(slot.path)})")


def require_built(result: BackchainResult) -> Node:
    """The tree, or raise :class:`TreeBuildError` with the reason."""
    if result.tree is None:
        raise TreeBuildError(result.reason)
    return result.tree
