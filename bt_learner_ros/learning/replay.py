"""The tree replayed on its own demonstrations: which action it would run at each recorded sample.

Before any robot moves, a learned tree can be ticked against the features the person produced while
demonstrating. The person's labels say which action the tree should be running at each sample; the
tree says which one it would run. Where they differ, a condition does not separate what it is meant to
separate (DESIGN.md, "contract -- conditions discriminate"): a post-condition that already holds
before its action makes the tree skip the action, a goal that holds early makes the tree stop.

**How the tree is ticked.** The real tree semantics: the py_trees tree of
:func:`bt_learner_ros.bt.behaviours.build`, ticked with ``tick_once`` as
:class:`~bt_learner_ros.bt.executor.TreeExecutor` ticks it, and the action it runs read as the executor
reports it (the first running ``RunAction``, depth first) -- no re-implementation of the control nodes
that could disagree with the executor. (``TreeExecutor`` itself is not used: its per-tick snapshot of
every node's status costs four times the tick, measured on the stacking tree below.) One tick per
recorded sample (30 Hz in the simulated demonstrations, the camera's rate on a real recording), against
that sample's features after the interpolation of missing values that learning uses
(:func:`~bt_learner_ros.learning.preprocessing.prepare`): an occluded marker is not what this check is
about. Every sample gets a verdict; ticking at the executor's 20 Hz instead would save little, since a
tick whose outcome is known is left out anyway (:func:`replay_demonstration`), and would blur the
boundaries by a sample.

**What a skill does in the replay** (no world, no skills -- the recording is the world):

- a ``RunAction`` the tree starts is RUNNING while the recording goes on, and SUCCEEDED at the first
  sample after the end of a segment of that action in the recording that ends after the skill was
  started (the person finished that action; the features from then on show its effect). A skill the
  tree starts during the person's segment of that action thus succeeds when the person's segment
  ends; one started before the person begins the action succeeds when the person's next segment of it
  ends;
- an action the tree starts that the person does not do afterwards (a re-run of one the person has
  finished: the reach again, after the hand left the object) runs as long as the person's own
  segments of it last (their median length in the demonstration), then SUCCEEDED -- unless the tree
  halts it first. The samples it runs count against the agreement; what the tree does afterwards is
  judged on its own (a skill that never ended would make every later action look skipped, which
  the tree does not do: a robot's skill ends). An action the demonstration never shows stays RUNNING
  until the tree halts it or the recording ends;
- nothing ever FAILS: a failing skill is not what a replay can show.

**What is reported**, per demonstration and pooled over demonstrations:

- *agreement* of action ``a``: the share of the samples labelled ``a`` (the person doing it) at which the
  tree runs ``a`` (its first running ``RunAction``, depth first, as the executor reports it);
- *skipped* actions: a segment of action ``a`` is skipped when the tree does not run ``a`` at any sample
  from the start of the segment before it (the tree may start ``a`` a little early) to the start of the
  next segment of ``a`` (or the recording's end: it may start it late) -- e.g. a tree that goes from
  the reach straight to the carry skips the grasp;
- *early success*: samples before the last action starts at which the root returns SUCCESS -- the tree
  believes the goal reached while the person still has an action to do.

**Several orders.** When the demonstrations show the actions in several orders (the tidy-up task: the
paper or the cup first), each demonstration is replayed with the goal's parts -- the children of the
root, a conjunction -- in the order that demonstration achieved them (:func:`in_demonstrated_order`):
otherwise a tree that puts the paper first would "skip" every action of a person who put the cup away
first, though both orders reach the goal. The report says so (``goal_order_followed``).

:func:`leave_one_out` learns on all demonstrations but one (the same :class:`~.config.LearnConfig`) and
replays the one left out: how the tree does on a demonstration it has not seen.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np

import py_trees

from bt_learner_ros.bt.behaviours import RunAction, SkillState, build, halt
from bt_learner_ros.bt.tree import Action, Condition, Control, Node, iter_nodes
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.errors import BtLearnerError
from bt_learner_ros.learning.config import DEFAULT_MARGIN, LearnConfig
from bt_learner_ros.learning.preprocessing import PreparedDemonstration, Segment, orders_differ, prepare

AGREEMENT_BOUND = 0.90
"""The least agreement per action that ``bt-learn check`` accepts.

Derivation. A tree that is right disagrees with the person only at the boundaries of the person's
labels: a running action ends where the person's segment ends (its skill succeeds there), or a few
samples earlier where a reactive node sees its post-condition hold (the post-condition's range comes
from the action's last N_p samples; the annotator shifts each boundary by up to 4 frames in the
simulation). Measured, the default's trees replayed on their own demonstrations (``bt-learn simulate
--seed 21``, the 39 participants of trash, stacking and tidy): 33 trees agree at 0.975-1.00 on every
action; the other 6 lose whole segments (lowest action 0.00-0.86: a skipped action, or an action halted
halfway whose achiever then runs in its place). One lost segment in one of k demonstrations costs 1/k
of that action's samples -- agreement 0.67 with 3 demonstrations, 0.83 with 6, 0.90 only with 10. So
0.90 lies above the boundary blur and below one lost segment among up to 9 demonstrations; skipped
segments are also checked on their own. It is the target of issue 16 as well (replay agreement per
action, leave one out).
"""
LEAVE_ONE_OUT_MIN = 3
"""Fewest demonstrations for :func:`leave_one_out`: learning needs two of each action
(:data:`~.config.MIN_DEMONSTRATIONS`), and one is left out."""

_RUNNING = py_trees.common.Status.RUNNING


class _RecordedSkills:
    """The :class:`~bt_learner_ros.bt.behaviours.SkillRunner` of a replay: the recording is the world (see
    the module doc). ``sample`` is the index of the sample being ticked."""

    def __init__(self, segments: Sequence[Segment]) -> None:
        self.sample = 0
        self._ends: dict[str, list[int]] = {}
        lengths: dict[str, list[int]] = {}
        for segment in segments:
            self._ends.setdefault(segment.action, []).append(segment.stop)
            lengths.setdefault(segment.action, []).append(segment.length)
        self._duration = {a: int(np.median(n)) for a, n in lengths.items()}
        self._started: dict[str, int] = {}

    def start(self, action: str) -> None:
        self._started[action] = self.sample

    def _done(self, action: str, started: int) -> float:
        """The sample at which the skill of ``action`` started at ``started`` succeeds (inf: never)."""
        ends = [stop for stop in self._ends.get(action, ()) if stop > started]
        if ends:
            return ends[0]  # the person finishes the action there
        if action in self._duration:
            return started + self._duration[action]  # a re-run the person never does: as long as theirs
        return math.inf

    def due(self) -> bool:
        """Whether a running skill succeeds at the current sample or before (a tick must not be left out)."""
        return any(self._done(a, s) <= self.sample for a, s in self._started.items())

    def poll(self, action: str) -> SkillState:
        started = self._started.get(action)
        if started is None:
            return SkillState.FAILED
        if self.sample >= self._done(action, started):
            del self._started[action]
            return SkillState.SUCCEEDED
        return SkillState.RUNNING

    def cancel(self, action: str) -> None:
        self._started.pop(action, None)


@dataclass
class DemonstrationReplay:
    """The tree ticked against one demonstration (see the module doc).

    Attributes:
        demonstration: the demonstration's label (``participant/name``).
        t: sample times, seconds, shape (T,).
        person: the person's action at each sample, shape (T,), ``""`` = unlabelled.
        tree: the action the tree runs at each sample, shape (T,), ``""`` = none.
        root: the root's status after each sample's tick, shape (T,): ``RUNNING``, ``SUCCESS`` or
            ``FAILURE`` (all ``FAILURE`` when there was no tree).
        segments: the person's action segments, in order.
        built: whether there was a tree to replay (leave one out: whether the others built one).
        reason: why there was none ("" when built).
    """

    demonstration: str
    t: np.ndarray
    person: np.ndarray
    tree: np.ndarray
    root: np.ndarray
    segments: list[Segment]
    built: bool = True
    reason: str = ""

    def agreement_counts(self) -> dict[str, tuple[int, int]]:
        """Action -> (samples where the tree runs the person's action, samples of the person's action)."""
        counts: dict[str, tuple[int, int]] = {}
        for segment in self.segments:
            span = slice(segment.start, segment.stop)
            agree = int(np.count_nonzero(self.tree[span] == segment.action))
            old = counts.get(segment.action, (0, 0))
            counts[segment.action] = (old[0] + agree, old[1] + segment.length)
        return counts

    def skipped(self) -> list[tuple[str, float]]:
        """(action, time its segment starts, s) of every skipped segment (see the module doc), in order."""
        found = []
        for k, segment in enumerate(self.segments):
            start = self.segments[k - 1].start if k else 0
            later = [s.start for s in self.segments[k + 1:] if s.action == segment.action]
            stop = later[0] if later else len(self.t)
            if not np.any(self.tree[start:stop] == segment.action):
                found.append((segment.action, float(self.t[segment.start])))
        return found

    def early_success(self) -> tuple[int, float | None]:
        """(samples before the last action starts at which the root returned SUCCESS, the time of the
        first of them, s). During the last action the goal comes to hold as the person finishes it
        (its ranges are learned from the last samples of the action); its agreement counts those samples."""
        if not self.segments:
            return 0, None
        early = np.flatnonzero(self.root[:self.segments[-1].start] == "SUCCESS")
        return int(early.size), (float(self.t[early[0]]) if early.size else None)


@dataclass
class Replay:
    """A tree (or, leaving one out, a tree per demonstration) replayed on demonstrations.

    Attributes:
        actions: the actions, in demonstrated order.
        demonstrations: one replay per demonstration.
        seconds: time spent (ticking; leaving one out, learning too), seconds.
        leave_one_out: whether each demonstration was replayed on the tree learned without it.
        goal_order_followed: whether the demonstrations show several orders, so that each was replayed
            with the goal's parts in its own order (:func:`in_demonstrated_order`).
    """

    actions: list[str]
    demonstrations: list[DemonstrationReplay]
    seconds: float = 0.0
    leave_one_out: bool = False
    goal_order_followed: bool = False

    def counts(self) -> dict[str, tuple[int, int]]:
        """Action -> (agreeing samples, samples of the action), pooled over the demonstrations."""
        pooled: dict[str, list[int]] = {a: [0, 0] for a in self.actions}
        for replay in self.demonstrations:
            for action, (agree, total) in replay.agreement_counts().items():
                pooled.setdefault(action, [0, 0])
                pooled[action][0] += agree
                pooled[action][1] += total
        return {a: (c[0], c[1]) for a, c in pooled.items()}

    def agreement(self) -> dict[str, float]:
        """Action -> the share of its samples at which the tree runs it (NaN: never demonstrated)."""
        return {a: (agree / total if total else math.nan) for a, (agree, total) in self.counts().items()}

    def worst_agreement(self) -> float:
        """The smallest agreement over the demonstrated actions (NaN when there is none)."""
        values = [v for v in self.agreement().values() if not math.isnan(v)]
        return min(values) if values else math.nan

    def skipped(self) -> list[tuple[str, str, float]]:
        """(demonstration, action, time its segment starts, s) of every skipped segment."""
        return [(r.demonstration, action, at) for r in self.demonstrations for action, at in r.skipped()]

    def early_success(self) -> list[tuple[str, int, float]]:
        """(demonstration, labelled samples with root SUCCESS, first such time, s) where there are some."""
        found = []
        for r in self.demonstrations:
            n, first = r.early_success()
            if n:
                found.append((r.demonstration, n, float(first)))  # type: ignore[arg-type]
        return found

    def not_built(self) -> list[tuple[str, str]]:
        """(demonstration, reason) of the replays without a tree (leave one out: the others built none)."""
        return [(r.demonstration, r.reason) for r in self.demonstrations if not r.built]

    def passes(self, bound: float = AGREEMENT_BOUND) -> bool:
        """No skipped action, a tree for every demonstration, every action's agreement >= ``bound``."""
        worst = self.worst_agreement()
        return not self.skipped() and not self.not_built() and not math.isnan(worst) and worst >= bound

    def summary(self) -> dict:
        """The JSON form (``report.json``'s ``replay``, and its ``leave_one_out``)."""
        return {
            "agreement": {a: (None if math.isnan(v) else round(v, 4)) for a, v in self.agreement().items()},
            "samples": {a: total for a, (_, total) in self.counts().items()},
            "skipped": [{"demonstration": d, "action": a, "t": round(at, 3)} for d, a, at in self.skipped()],
            "early_success": [{"demonstration": d, "samples": n, "t": round(first, 3)}
                              for d, n, first in self.early_success()],
            "not_built": [{"demonstration": d, "reason": reason} for d, reason in self.not_built()],
            "demonstrations": [r.demonstration for r in self.demonstrations],
            "goal_order_followed": self.goal_order_followed,
            "seconds": round(self.seconds, 4),
        }

    def describe(self) -> str:
        """One line: the worst agreement and its action, what is skipped, early successes, folds not built."""
        agreement = self.agreement()
        known = {a: v for a, v in agreement.items() if not math.isnan(v)}
        if known:
            worst = min(known, key=lambda a: known[a])
            text = f"agreement >= {known[worst]:.2f} ({worst} lowest)"
        else:
            text = "no action demonstrated"
        skipped = self.skipped()
        if skipped:
            shown = ", ".join(f"{a} in {d}" for d, a, _ in skipped[:3])
            text += f"; {len(skipped)} skipped: {shown}" + (", ..." if len(skipped) > 3 else "")
        else:
            text += "; no action skipped"
        early = self.early_success()
        if early:
            text += f"; goal believed reached early in {len(early)} of {len(self.demonstrations)} demonstrations"
        failed = self.not_built()
        if failed:
            text += f"; no tree without {', '.join(d for d, _ in failed)}"
        return text

    def table(self) -> list[str]:
        """The per-action table as lines of text (what ``bt-learn check`` prints)."""
        agreement = self.agreement()
        counts = self.counts()
        skipped: dict[str, int] = {}
        for _, action, _ in self.skipped():
            skipped[action] = skipped.get(action, 0) + 1
        width = max([len("action"), *map(len, self.actions)])
        lines = [f"{'action':{width}s}  {'agreement':>9s}  {'samples':>7s}  skipped"]
        for action in self.actions:
            value = agreement.get(action, math.nan)
            shown = "-" if math.isnan(value) else f"{value:.3f}"
            lines.append(f"{action:{width}s}  {shown:>9s}  {counts.get(action, (0, 0))[1]:7d}  "
                         f"{skipped.get(action, 0)} of {len(self.demonstrations)} demonstrations")
        return lines


def _tree_features(tree: Node) -> list[str]:
    return sorted({n.feature for n in iter_nodes(tree) if isinstance(n, Condition)})


def _goal_head(node: Node) -> list[Condition]:
    """The goal conditions a child of the root checks: itself, or the first child of its Fallback (a
    condition, or a sequence of conditions); [] when it is neither."""
    if isinstance(node, Condition):
        return [node]
    if isinstance(node, Control) and node.kind in ("Fallback", "ReactiveFallback") and node.children:
        head = node.children[0]
        if isinstance(head, Condition):
            return [head]
        if isinstance(head, Control) and all(isinstance(c, Condition) for c in head.children):
            return list(head.children)  # type: ignore[arg-type]
    return []


def in_demonstrated_order(tree: Node, demo: PreparedDemonstration, feature_names: Sequence[str]) -> Node:
    """``tree`` with the goal's parts (the children of a root ``ReactiveSequence``) in the order ``demo``
    achieved them.

    The root of a backchained tree is the conjunction of the goal conditions, each with the subtree
    that achieves it; a conjunction is the same goal in any order, and backchaining picks one. A
    person who demonstrated another order (the cup before the paper) is replayed on the same tree
    with the parts in their order: each part's key is the end of the demonstration's last run of the
    part's achiever (the action its subtree ends with, the PPA's action). A part without one in the
    demonstration is keyed by the sample from which its goal conditions hold to the end, within the
    noise margin (:data:`~.config.DEFAULT_MARGIN`) of their ranges; a part that does not hold at the
    end keeps its place, after the others. The tree itself is unchanged; only the replay of a task
    demonstrated in several orders uses this (:func:`replay`).

    Why the achiever first: the goal's ranges come from the other demonstrations. Where the one replayed
    ends a little outside one of them (tidy, lift style, seed 21, p02 leaving demo4 out: its cup rested
    0.055 m from the bin's marker, the goal allowed 0.054), the part that checks it went last: the drop
    of the cup after the paper, and the tree, which had the carry of the cup achieve its other part, ran
    the reach of the paper during the person's drop of the cup. The labels say which action the person
    ran when; the order of the parts is the order of those actions.
    """
    if not (isinstance(tree, Control) and tree.kind == "ReactiveSequence"):
        return tree
    index = {name: i for i, name in enumerate(feature_names)}
    n = demo.values.shape[0]

    def achieved(child: Node) -> float:
        head = _goal_head(child)
        if not head or any(c.feature not in index for c in head):
            return math.inf
        values = demo.values[:, [index[c.feature] for c in head]]
        lows = np.array([c.min for c in head])
        highs = np.array([c.max for c in head])
        holds = np.all((values >= lows) & (values <= highs), axis=1)
        if not holds[-1]:
            return math.inf
        # achieved from the last sample where it fails by more than the noise margin: a value of a resting
        # object that strays a few millimetres over its range's edge is noise, not the part undone
        failing = np.flatnonzero(~np.all((values >= lows - DEFAULT_MARGIN) & (values <= highs + DEFAULT_MARGIN),
                                         axis=1))
        return float(failing[-1] + 1 if failing.size else 0) / max(1, n)

    last_end = {segment.action: segment.stop for segment in demo.segments}

    def achiever_ran(child: Node) -> float:
        if not (isinstance(child, Control) and child.kind in ("Fallback", "ReactiveFallback")
                and len(child.children) > 1):
            return math.inf
        actions = [node.action for node in iter_nodes(child.children[-1]) if isinstance(node, Action)]
        return last_end[actions[-1]] / max(1, n) if actions and actions[-1] in last_end else math.inf

    keys = []
    for child in tree.children:
        key = achiever_ran(child)
        keys.append(key if math.isfinite(key) else achieved(child))
    order = sorted(range(len(tree.children)), key=lambda k: (keys[k], k))
    if order == list(range(len(tree.children))):
        return tree
    return Control(tree.kind, [tree.children[k] for k in order], tree.name)


def _condition_flips(tree: Node, values: np.ndarray, index: dict[str, int]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Where the truth of each condition of ``tree`` differs from the sample before: shape (T, K), the
    first sample always; and feature -> its columns. A feature the values lack is always unknown (fails)."""
    listed = sorted({(n.feature, n.min, n.max) for n in iter_nodes(tree)
                     if isinstance(n, Condition) and n.feature in index})
    flips = np.zeros((values.shape[0], len(listed)), bool)
    flips[:1] = True
    columns: dict[str, list[int]] = {}
    for k, (feature, _, _) in enumerate(listed):
        columns.setdefault(feature, []).append(k)
    if listed:
        series = values[:, [index[f] for f, _, _ in listed]]
        holds = (series >= np.array([lo for _, lo, _ in listed])) & (series <= np.array([hi for _, _, hi in listed]))
        flips[1:] = holds[1:] != holds[:-1]
    return flips, {f: np.array(c) for f, c in columns.items()}


def replay_demonstration(tree: Node | None, demo: PreparedDemonstration, feature_names: Sequence[str],
                         reason: str = "", every_sample: bool = False) -> DemonstrationReplay:
    """Tick ``tree`` once per sample of ``demo`` (see the module doc).

    A tick whose outcome is known is left out: when the previous tick left every node's status as the
    one before it did (a fixed point: the next tick starts from the same state and takes the same path),
    and nothing that path reads can differ at this sample -- no condition on a feature it read changes
    truth, no segment of the demonstration ends here (a skill's state) -- the tick would leave
    everything as it is. ``every_sample`` ticks anyway (the same result; for tests).

    Args:
        tree: the tree; ``None`` when there is none (then it runs nothing, and ``reason`` says why).
        demo: the demonstration, interpolated and segmented; ``demo.values`` has shape (T, F), metres.
        feature_names: the F names of ``demo.values``' columns.
        reason: why there is no tree.
        every_sample: tick at every sample, even where the outcome is known.

    Returns:
        What the tree runs at each sample.
    """
    source = demo.demo
    n = source.n_samples
    person = np.asarray([str(a) if a is not None else "" for a in source.actions], dtype=object)
    if tree is None:
        return DemonstrationReplay(source.label, source.t, person, np.full(n, "", dtype=object),
                                   np.full(n, "FAILURE", dtype=object), list(demo.segments), False,
                                   reason or "no tree")
    index = {name: i for i, name in enumerate(feature_names)}
    used = [(f, index[f]) for f in _tree_features(tree) if f in index]  # a feature it lacks reads unknown
    names = [f for f, _ in used]
    rows = demo.values[:, [i for _, i in used]].tolist() if used else [[] for _ in range(n)]
    flips, columns = _condition_flips(tree, demo.values, index)
    boundary = np.zeros(n, bool)
    boundary[:] = every_sample
    for segment in demo.segments:  # a skill may succeed here
        boundary[min(segment.stop, n - 1)] = True
    values: dict[str, float] = {}
    read: set[str] = set()

    def feature(name: str) -> float:
        read.add(name)
        return values.get(name, math.nan)

    skills = _RecordedSkills(demo.segments)
    root = build(tree, feature, skills)
    nodes = list(root.iterate())
    actions = [b for b in nodes if isinstance(b, RunAction)]  # depth first, as the executor reports them
    ran = np.full(n, "", dtype=object)
    status = np.full(n, "FAILURE", dtype=object)
    before: list = []
    fixed = False
    watched = np.zeros(0, int)  # the columns of the conditions on the features the last tick read
    for i in range(n):
        skills.sample = i
        if fixed and not boundary[i] and not flips[i, watched].any() and not skills.due():
            ran[i], status[i] = ran[i - 1], status[i - 1]
            continue
        skills.sample = i
        values.update(zip(names, rows[i]))
        read.clear()
        root.tick_once()
        ran[i] = next((b.action.action for b in actions if b.status is _RUNNING), "")
        status[i] = root.status.name
        after = [b.status for b in nodes]
        fixed, before = after == before, after
        watched = np.concatenate([columns[f] for f in read if f in columns] or [np.zeros(0, int)])
    halt(root)
    return DemonstrationReplay(source.label, source.t, person, ran, status, list(demo.segments))


def _replay_all(trees: Sequence[tuple[Node | None, str]], demos: Sequence[PreparedDemonstration],
                feature_names: Sequence[Sequence[str]], actions: Sequence[str], started: float,
                leave_one_out: bool = False) -> Replay:
    """Replay ``trees[k]`` (tree, reason when None) on ``demos[k]`` (values in ``feature_names[k]`` order);
    with the goal's parts in each demonstration's order when the demonstrations show several orders."""
    follow = orders_differ([d.sequence for d in demos])
    replays = []
    for (tree, reason), demo, names in zip(trees, demos, feature_names):
        if follow and tree is not None:
            tree = in_demonstrated_order(tree, demo, names)
        replays.append(replay_demonstration(tree, demo, names, reason))
    return Replay(list(actions), replays, time.perf_counter() - started, leave_one_out, follow)


def replay(tree: Node | None, demos: Sequence[PreparedDemonstration], feature_names: Sequence[str],
           actions: Sequence[str], reason: str = "") -> Replay:
    """Replay ``tree`` on every demonstration of ``demos`` (see :func:`replay_demonstration`); when the
    demonstrations show the actions in several orders, each with the goal's parts in its own order
    (:func:`in_demonstrated_order`).

    Cost, measured on the simulated stacking task (participant 1, 6 demonstrations, 2744 samples, the
    default's tree of 279 nodes): 0.11 s of CPU time (912 ticks; the tree of the paper's VAD without
    pre-selection, 498 nodes: 0.12 s), against 0.06 s for the learning itself; the trash task's tree of
    56 nodes on 3 demonstrations: 0.01 s. Through :class:`~bt_learner_ros.bt.executor.TreeExecutor`, a
    tick at every sample: 0.82 s for the stacking tree (its per-tick snapshot of every node's status).
    ``benchmarks/bench_learn.py`` times :func:`~bt_learner_ros.learning.pipeline.learn` with and without it.

    Args:
        tree: the tree (``None``: none was built, ``reason`` says why).
        demos: the demonstrations, interpolated and segmented, values in ``feature_names`` order.
        feature_names: the columns of their values.
        actions: the actions, in demonstrated order.
    """
    started = time.perf_counter()
    return _replay_all([(tree, reason)] * len(demos), demos, [feature_names] * len(demos), actions, started)


def replay_recorded(tree: Node | None, demos: Sequence[Demonstration], actions: Sequence[str],
                    reason: str = "") -> Replay:
    """:func:`replay` on demonstrations as read (each interpolated on its own columns).

    Raises:
        DatasetError: a demonstration without any label, or with a feature never observed.
    """
    started = time.perf_counter()
    prepared = [prepare([demo])[0] for demo in demos]
    return _replay_all([(tree, reason)] * len(demos), prepared, [d.feature_names for d in demos], actions,
                       started)


def leave_one_out(demos: Sequence[Demonstration], config: LearnConfig,
                  actions: Sequence[str] | None = None) -> Replay | None:
    """Learn on all demonstrations but one, replay the one left out; for each demonstration in turn.

    Estimates how a tree learned with ``config`` does on a demonstration it has not seen. A fold whose
    learning fails (an action the others show fewer than twice, no tree built) replays no tree: the
    tree runs nothing, every action of that demonstration is skipped, and the reason is kept. It costs
    one learning per demonstration, so :func:`~bt_learner_ros.learning.pipeline.learn` does not run it
    (``bt-learn learn``, ``bt-learn check`` and the evaluation do).

    Args:
        demos: one participant's demonstrations.
        config: how to learn (as for the tree of all demonstrations).
        actions: the actions in demonstrated order (default: those of the first fold's learning).

    Returns:
        The replays, ``None`` when there are fewer than :data:`LEAVE_ONE_OUT_MIN` demonstrations.

    Raises:
        DatasetError: a demonstration without any label, or with a feature never observed.
    """
    from bt_learner_ros.learning.pipeline import learn  # the pipeline imports this module

    demos = list(demos)
    if len(demos) < LEAVE_ONE_OUT_MIN:
        return None
    started = time.perf_counter()
    trees: list[tuple[Node | None, str]] = []
    order: list[str] = list(actions or [])
    for k in range(len(demos)):
        try:
            result = learn(demos[:k] + demos[k + 1:], config, replay=False)
        except BtLearnerError as err:
            trees.append((None, str(err)))
            continue
        trees.append((result.tree, result.reason))
        order = order or list(result.actions)
    prepared = [prepare([demo])[0] for demo in demos]
    for demo in prepared:  # actions only a left-out demonstration shows
        order += [a for a in demo.sequence if a not in order]
    return _replay_all(trees, prepared, [d.feature_names for d in demos], order, started, leave_one_out=True)


__all__ = [
    "AGREEMENT_BOUND", "LEAVE_ONE_OUT_MIN", "DemonstrationReplay", "Replay", "in_demonstrated_order",
    "leave_one_out", "orders_differ", "replay", "replay_demonstration", "replay_recorded",
]
