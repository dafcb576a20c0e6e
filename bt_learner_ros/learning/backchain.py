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

Achieving: action ``a`` achieves ``c`` on feature ``f`` when ``f`` is one of ``a``'s post-conditions,
its post-condition range overlaps ``c``'s range, and ``f`` did not already lie in ``c``'s range when
``a`` started (the post-condition is an effect of ``a``, not a feature that merely stayed put). When
the mean value ``a`` leaves ``f`` at lies outside ``c`` (the ranges only overlap), the model takes
the closest value inside ``c``: an action chosen to achieve a condition is assumed to achieve it.
Candidates are ordered by how closely they precede the action that needs ``c`` in the demonstrations.
Last resort: when a condition that fails in the model has no such achiever (or only ones already
being expanded on its branch: the action that needs it, an action it needs), the actions whose
post-condition holds it although it already held when they started are taken (the plain ILBERT rule:
the post-conditions say it holds after them). This happens when the earlier action that brought the
feature into range did not select it as a post-condition -- the hand's height over the table at the
end of a stacking, which the last placement leaves and restores -- and turns a build failure into a
tree. Second last resort: when no action's post-condition holds the condition at all, the actions
that brought its feature into the range in the demonstrations (outside when they started, inside at
their end, by the mean values) are taken. The post-condition phase of one action and the
pre-condition phase of the next are a few samples apart; a threshold often selects a feature in one
and not in the other (a hand-to-distractor distance as a pre-condition of the drop, not as a
post-condition of the carry before it), and without this rule that alone ends the build. Neither rule
is used to judge scene conditions or for recovery expansions, so trees that were built without them
do not change.

Scene conditions: a learned condition that holds in the demonstrations' initial state and that no
action performed before it (in at least one demonstration, ``preceding``) achieves -- the hand's rest pose before a
motion, where the trash stood, distances between static distractors -- describes the scene the
demonstrations started in, not something the robot
can bring about. Checking it in the tree could only make the tree fail where it could act (after
the trash is knocked to a new spot, "the trash stands where it stood" is false, and no action makes
it true), so such conditions are kept in the learned conditions but not put in the tree; they are
reported as ``scene_conditions``. A condition that no action achieves and that does not hold
initially still ends the build (below).

Order: the demonstrations may show the actions in different orders; backchaining orders them from
their conditions alone (an action runs when its pre-conditions hold, and those are achieved first), the
way PA-BT derives ordering constraints. The demonstrated order of ``actions`` only breaks ties between
achievers, and scene conditions are judged by what precedes an action in any demonstration.

Recovery expansions: the plan's loop expands only the conditions that fail in the model's nominal
run, so a condition that held there stays a bare leaf -- and when the world later breaks it (the
trash is knocked out of the hand), nothing in the tree can make it true again. Once the plan is
found, such bare conditions are given their achievers too (depth first, an achiever not yet on the
branch). The conditions of one PPA that the same action achieves share one subtree,
``Fallback(Sequence(c1, c2), PPA(a))``, so each achieving action appears once per PPA (checking
only one of them lets a condition that holds by coincidence skip the action the other needs). The
recovery expansions add at most ``recovery_budget`` times the plan's nodes.

Failure, never a hang: a failing condition without any achiever ends the build with a reason naming
the action, the feature, its range and its value in the model (an initial-state requirement that does
not hold); a condition whose achievers are all already being expanded on the same branch ends it
with a cycle reason; expansions and tree size are bounded.

Reactivity without oscillation. A pre-condition is re-checked every tick (ReactiveSequence) so that
the tree reacts to real changes of the world -- except a pre-condition that the action's own motion
invalidates (in the demonstrations its feature leaves the pre-condition range while the action runs,
e.g. the height of a cube that is being placed). Re-checking such a condition would halt the action
halfway and re-run the achiever of the condition, then the action again, for ever. Those
*transient* pre-conditions are checked once before the action starts, in a memory ``Sequence``
(which a halt from above resets, so they are checked again on the next attempt). The
pre-conditions of an action are ordered by when they became true before the action in the
demonstrations, earliest first, and laid out as nested ReactiveSequence / Sequence runs in that
order, e.g. ``ReactiveSequence(r1, Sequence(t1, ReactiveSequence(r2, RunAction(a))))``: each
condition is re-checked (or not) only while conditions and actions established after it run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Collection, Mapping, Sequence

from bt_learner_ros.bt.tree import Action, Condition, Control, Node
from bt_learner_ros.errors import TreeBuildError
from bt_learner_ros.learning.config import DEFAULT_RECOVERY_BUDGET

DEFAULT_MAX_EXPANSIONS = 2000
DEFAULT_MAX_NODES = 200_000


@dataclass(frozen=True)
class PreCondition:
    """A pre-condition of an action, with what the tree layout needs.

    Attributes:
        condition: the feature range.
        stable: the action's own motion leaves the feature inside the range (re-checked every tick);
            ``False`` = transient, checked once before the action starts.
        order: when the condition became true before the action in the demonstrations (any scale,
            smaller = earlier); the tree checks earlier ones first.
    """

    condition: Condition
    stable: bool = True
    order: float = 0.0


@dataclass(frozen=True)
class GoalCondition:
    """A goal condition and when it became true for good in the demonstrations (smaller = earlier)."""

    condition: Condition
    order: float = 0.0


@dataclass
class ActionModel:
    """What backchaining knows about a demonstrated action.

    Attributes:
        action: the label.
        pre: its pre-conditions.
        post: its post-conditions, feature -> (min, max).
        effects: feature -> the value the action leaves it at (for post-condition features).
        start: feature -> the value the feature has when the action starts in the demonstrations (to
            tell an effect from a feature that stays put); a missing feature counts as changed.
        end: feature -> the value the feature has at the end of the action in the demonstrations (its
            post-condition phase), for every learned feature, post-condition or not.
        order_dependent: features of learned pre-conditions left out of ``pre``: different actions made
            them true in demonstrations of different orders (not needed by the action).
    """

    action: str
    pre: list[PreCondition] = field(default_factory=list)
    post: dict[str, tuple[float, float]] = field(default_factory=dict)
    effects: dict[str, float] = field(default_factory=dict)
    start: dict[str, float] = field(default_factory=dict)
    end: dict[str, float] = field(default_factory=dict)
    order_dependent: list[str] = field(default_factory=list)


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
            ``feature`` that the tree achieves by running ``action``, ``("goal", "goal", feature)``.
        conflicts: ``(action, condition, value)`` where, in the model run of the built tree, ``action`` was
            run to achieve ``condition`` but leaves its feature at ``value``, outside the range (the
            post-condition range only overlaps it): found at build time, a place where the robot may
            repeat the action at run time.
    """

    tree: Node | None
    reason: str = ""
    expansions: int = 0
    plan: list[str] = field(default_factory=list)
    scene_conditions: list[tuple[str, Condition]] = field(default_factory=list)
    in_tree: set[tuple[str, str, str]] = field(default_factory=set)
    conflicts: list[tuple[str, Condition, float]] = field(default_factory=list)

    @property
    def built(self) -> bool:
        return self.tree is not None


def _holds(condition: Condition, state: Mapping[str, float]) -> bool:
    return condition.holds(state.get(condition.feature, math.nan))


def _describe(condition: Condition) -> str:
    return f"{condition.feature} in [{condition.min:.4g}, {condition.max:.4g}]"


@dataclass(eq=False)
class _Slot:
    """A condition in the tree under construction; ``expansion`` is None while it is a bare leaf."""

    condition: Condition
    stable: bool
    owner: str | None  # the action whose pre-condition this is; None for a goal condition
    path: tuple[str, ...]  # the actions whose PPA encloses this slot, outermost first
    expansion: list["_PPA"] | None = None
    also: list[Condition] = field(default_factory=list)  # more conditions the same expansion achieves


@dataclass(eq=False)
class _PPA:
    model: ActionModel
    slots: list[_Slot]


@dataclass
class _Run:
    state: dict[str, float]
    setter: dict[str, str] = field(default_factory=dict)
    executed: list[str] = field(default_factory=list)
    failed: _Slot | None = None
    conflicts: list[tuple[str, Condition, float]] = field(default_factory=list)


def _tick_slot(slot: _Slot, run: _Run) -> bool:
    if _holds(slot.condition, run.state):
        return True
    if slot.expansion is None:
        if run.failed is None:
            run.failed = slot
        return False
    for ppa in slot.expansion:
        if _tick_ppa(ppa, run):
            if not _holds(slot.condition, run.state):
                # a conflict: the achiever leaves the feature outside the range it was chosen for (their ranges
                # only overlap). The model goes on as if achieved; the conflict is reported with the tree.
                feature = slot.condition.feature
                run.conflicts.append((ppa.model.action, slot.condition, float(run.state.get(feature, math.nan))))
                run.state[feature] = min(max(run.state[feature], slot.condition.min), slot.condition.max)
            return True
    return False


def _tick_ppa(ppa: _PPA, run: _Run) -> bool:
    for slot in ppa.slots:
        if not _tick_slot(slot, run):
            return False
    for feature, value in ppa.model.effects.items():
        run.state[feature] = value
        run.setter[feature] = ppa.model.action
    run.executed.append(ppa.model.action)
    return True


def achievers(condition: Condition, actions: Sequence[ActionModel], needed_by: str | None,
              held_at_start: bool = False) -> list[ActionModel]:
    """The actions whose post-conditions achieve ``condition`` (see the module doc), best first.

    Args:
        condition: the condition to achieve.
        actions: the actions, in demonstrated order.
        needed_by: the action whose pre-condition it is (``None``: a goal condition, needed after the
            last action); candidates that precede it closely in the demonstrations come first.
        held_at_start: also count an action whose post-condition holds ``condition`` although the
            feature already lay in the range when it started (the plain ILBERT rule; the build's last
            resort, see the module doc).
    """
    found = []
    for model in actions:
        feature = condition.feature
        if feature not in model.post or feature not in model.effects:
            continue
        low, high = model.post[feature]
        if high < condition.min or low > condition.max:
            continue
        if not held_at_start and feature in model.start and condition.holds(model.start[feature]):
            continue  # the feature already lay in the range when the action started: not its effect
        found.append(model)
    return _closest_first(found, actions, needed_by)


def implicit_achievers(condition: Condition, actions: Sequence[ActionModel],
                       needed_by: str | None) -> list[ActionModel]:
    """The actions that bring ``condition``'s feature into its range in the demonstrations without having
    it as a post-condition: by the mean values, it lies outside the range when they start and inside
    when they end (``ActionModel.start`` / ``end``). The build's second last resort (module doc)."""
    feature = condition.feature
    found = [m for m in actions if feature not in m.post and feature in m.end and feature in m.start
             and condition.holds(m.end[feature]) and not condition.holds(m.start[feature])]
    return _closest_first(found, actions, needed_by)


def _closest_first(found: list[ActionModel], actions: Sequence[ActionModel],
                   needed_by: str | None) -> list[ActionModel]:
    """``found`` ordered by how closely each precedes ``needed_by`` (None: the end) in the demonstrations."""
    position = {a.action: i for i, a in enumerate(actions)}
    consumer = position.get(needed_by, len(actions)) if needed_by is not None else len(actions)
    span = len(actions) + 1
    return sorted(found, key=lambda m: (consumer - position[m.action]) % span or span)


_ACHIEVER_KINDS = ((achievers, {}), (achievers, {"held_at_start": True}), (implicit_achievers, {}))
"""How backchaining looks for a failing condition's achievers, in order (the module doc)."""


def _ppa_size(model: ActionModel, split_transient: bool) -> int:
    if not model.pre:
        return 1
    kinds = [p.stable or not split_transient for p in sorted(model.pre, key=lambda p: p.order)]
    runs = 1 + sum(1 for x, y in zip(kinds, kinds[1:]) if x != y)
    return len(model.pre) + 1 + runs


def backchain(goal: Sequence[GoalCondition | Condition], actions: Sequence[ActionModel],
              initial: Mapping[str, float], split_transient: bool = True, reactive_fallback: bool = False,
              check_scene_conditions: bool = False, recovery_budget: float = DEFAULT_RECOVERY_BUDGET,
              max_expansions: int = DEFAULT_MAX_EXPANSIONS, max_nodes: int = DEFAULT_MAX_NODES,
              preceding: Mapping[str, Collection[str]] | None = None) -> BackchainResult:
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

    Returns:
        The tree, or ``tree=None`` with the reason.
    """
    goals = [g if isinstance(g, GoalCondition) else GoalCondition(g) for g in goal]
    if not goals:
        return BackchainResult(None, "empty goal: no post-condition was selected for the last action")
    scene: list[tuple[str, Condition]] = []

    if preceding is None:
        preceding = {a.action: {b.action for b in actions[:i]} for i, a in enumerate(actions)}
    every = {a.action for a in actions}

    judged: dict[tuple[Condition, str | None], bool] = {}

    def in_tree(condition: Condition, owner: str | None) -> bool:
        """False for a scene condition: it holds in the initial state and no action that comes before
        ``owner`` in a demonstration achieves it."""
        key = (condition, owner)
        if key not in judged:
            before = set(preceding.get(owner, ())) if owner is not None else every
            judged[key] = (check_scene_conditions or not _holds(condition, initial)
                           or any(m.action in before for m in achievers(condition, actions, owner)))
            if not judged[key]:
                scene.append((owner or "goal", condition))
        return judged[key]

    goals = [g for g in goals if in_tree(g.condition, None)]
    if not goals:
        return BackchainResult(None, "no goal condition is changed by the demonstrated actions: every one holds in "
                                     "the initial state and no action achieves it", 0, [], scene)
    goal_slots = [_Slot(g.condition, True, None, ()) for g in sorted(goals, key=lambda g: g.order)]
    n_nodes = len(goal_slots) + (1 if len(goal_slots) > 1 else 0)
    expansions = 0
    while True:
        run = _Run(dict(initial))
        if all(_tick_slot(slot, run) for slot in goal_slots):
            if recovery_budget > 0:  # may merge goal slots
                _expand_for_recovery(goal_slots, actions, in_tree, [int(recovery_budget * n_nodes)], split_transient)
            tree = _to_node(goal_slots, _Layout(split_transient, reactive_fallback))
            return BackchainResult(tree, "", expansions, run.executed, scene, _checked(goal_slots),
                                   list(run.conflicts))
        slot = run.failed
        if slot is None:  # pragma: no cover - a failing tick always fails at a bare condition
            return BackchainResult(None, "the goal does not hold and no condition can be expanded", expansions)
        if expansions >= max_expansions:
            return BackchainResult(None, f"gave up after {max_expansions} expansions without reaching the goal "
                                         f"(last: {_describe(slot.condition)})", expansions)
        owner = f"pre-condition of {slot.owner}" if slot.owner else "goal condition"
        # achievers, then the two last resorts (module doc): the first kind with a candidate not already
        # being expanded on this branch is taken (the later kinds are only looked for when needed)
        seen: dict[str, ActionModel] = {}
        usable: list[ActionModel] = []
        for find, options in _ACHIEVER_KINDS:
            found = find(slot.condition, actions, slot.owner, **options)
            seen.update((m.action, m) for m in found)
            usable = [m for m in found if m.action not in slot.path and m.action != slot.owner]
            if usable:
                break
        candidates = list(seen.values())
        value = run.state.get(slot.condition.feature, math.nan)
        if not candidates:
            where = (f"after {run.setter[slot.condition.feature]}" if slot.condition.feature in run.setter
                     else "in the demonstrations' initial state")
            return BackchainResult(
                None,
                f"unachievable {owner}: {_describe(slot.condition)} -- no action's post-condition brings "
                f"{slot.condition.feature} into this range, no demonstrated action moved it there, and it "
                f"does not hold {where} "
                f"({slot.condition.feature} = {value:.4g})",
                expansions,
            )
        if not usable:
            return BackchainResult(
                None,
                f"cycle: achieving {owner} {_describe(slot.condition)} needs "
                f"{', '.join(m.action for m in candidates)}, already being expanded on this branch "
                f"({' > '.join(slot.path)})",
                expansions,
            )
        slot.expansion = []
        for model in usable:
            pres = sorted((p for p in model.pre if in_tree(p.condition, model.action)), key=lambda p: p.order)
            path = slot.path + (model.action,)
            slot.expansion.append(_PPA(model, [_Slot(p.condition, p.stable, model.action, path) for p in pres]))
            n_nodes += _ppa_size(model, split_transient)
        n_nodes += 1  # the ReactiveFallback
        expansions += 1
        if n_nodes > max_nodes:
            return BackchainResult(None, f"tree would exceed {max_nodes} nodes (after {expansions} expansions)",
                                   expansions)


def _expand_for_recovery(slots: list[_Slot], actions: Sequence[ActionModel], in_tree,  # noqa: ANN001
                         budget: list[int], split_transient: bool) -> None:
    """Give every bare condition in ``slots`` that an action not yet on its branch achieves an
    achiever, depth first. Conditions of one PPA (or of the goal) with the same achiever share one
    subtree: ``Fallback(Sequence(c1, c2), PPA(a))``, so each achieving action appears once per PPA.
    ``budget[0]`` is the number of nodes it may still add; an expansion that does not fit is skipped."""
    # keyed by (achieving action, stable): a condition checked once (transient) must not share the
    # check of a condition re-checked every tick, or it would be re-checked too
    by_action: dict[tuple[str, bool], _Slot] = {}
    for slot in slots:
        if slot.expansion is not None and len(slot.expansion) == 1:
            by_action.setdefault((slot.expansion[0].model.action, slot.stable), slot)
    merged: list[_Slot] = []
    for slot in list(slots):
        if slot.expansion is not None:
            continue
        usable = [m for m in achievers(slot.condition, actions, slot.owner)
                  if m.action not in slot.path and m.action != slot.owner]
        if not usable:
            continue
        model = usable[0]
        if (model.action, slot.stable) in by_action:
            by_action[(model.action, slot.stable)].also.append(slot.condition)
            budget[0] -= 1
            merged.append(slot)
            continue
        cost = 1 + _ppa_size(model, split_transient)
        if cost > budget[0]:
            continue
        budget[0] -= cost
        pres = sorted((p for p in model.pre if in_tree(p.condition, model.action)), key=lambda p: p.order)
        path = slot.path + (model.action,)
        slot.expansion = [_PPA(model, [_Slot(p.condition, p.stable, model.action, path) for p in pres])]
        by_action[(model.action, slot.stable)] = slot
    for slot in merged:
        slots.remove(slot)
    for slot in slots:
        for ppa in slot.expansion or []:
            _expand_for_recovery(ppa.slots, actions, in_tree, budget, split_transient)


def _checked(slots: Sequence[_Slot]) -> set[tuple[str, str, str]]:
    """:attr:`BackchainResult.in_tree` of the slots and everything below them."""
    found: set[tuple[str, str, str]] = set()
    for slot in slots:
        for condition in (slot.condition, *slot.also):
            found.add((slot.owner, "pre", condition.feature) if slot.owner else ("goal", "goal", condition.feature))
            for ppa in slot.expansion or []:
                found.add((ppa.model.action, "post", condition.feature))
        for ppa in slot.expansion or []:
            found |= _checked(ppa.slots)
    return found


@dataclass(frozen=True)
class _Layout:
    split_transient: bool
    reactive_fallback: bool


def _slot_node(slot: _Slot, layout: _Layout) -> Node:
    if slot.expansion is None:
        return slot.condition
    kind = "ReactiveFallback" if layout.reactive_fallback else "Fallback"
    check: Node = Control("Sequence", [slot.condition, *slot.also]) if slot.also else slot.condition
    return Control(kind, [check, *(_ppa_node(p, layout) for p in slot.expansion)])


def _ppa_node(ppa: _PPA, layout: _Layout) -> Node:
    return _chain(ppa.slots, Action(ppa.model.action), layout)


def _chain(slots: Sequence[_Slot], action: Action, layout: _Layout) -> Node:
    """Nested runs: ReactiveSequence for stable pre-conditions, Sequence (memory) for transient ones."""
    if not slots:
        return action
    reactive = slots[0].stable or not layout.split_transient
    end = 1
    while end < len(slots) and (slots[end].stable or not layout.split_transient) == reactive:
        end += 1
    children = [_slot_node(s, layout) for s in slots[:end]]
    children.append(_chain(slots[end:], action, layout))
    return Control("ReactiveSequence" if reactive else "Sequence", children)


def _to_node(goal_slots: Sequence[_Slot], layout: _Layout) -> Node:
    nodes = [_slot_node(s, layout) for s in goal_slots]
    return nodes[0] if len(nodes) == 1 else Control("ReactiveSequence", nodes)


def require_built(result: BackchainResult) -> Node:
    """The tree, or raise :class:`TreeBuildError` with the reason."""
    if result.tree is None:
        raise TreeBuildError(result.reason)
    return result.tree
