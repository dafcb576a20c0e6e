"""A world that executes trees: the robot's hand, the task's objects, and the skills behind ``RunAction``.

:class:`World` is both a :class:`~bt_learner_ros.bt.behaviours.SkillRunner` (``start``/``poll``/``cancel``)
and a feature source (``feature(name)``), so :func:`bt_learner_ros.bt.behaviours.build` turns any tree into
something that runs against it, and :func:`run_simulated` does exactly that. The simulated-world ROS node
wraps the same class.

Kinematics are those of the human demonstrations (:mod:`.tasks`): the hand moves along minimum-jerk
reaches (duration :func:`~.tasks.robot_duration` of the distance); a grasped object is attached to
the hand; a released one falls under gravity onto what lies below (the trashcan's bottom, a cube's top,
the table, the floor). What each action kind does, and when a skill fails at once, is documented in
:mod:`.tasks` (``reach``, ``grasp``, ``carry``, ``drop``, ``place``). In short: a skill that cannot
succeed from the current state fails at start (grasp with the hand away from the object, carry or
release with nothing in hand, reach with the hand full); a reach or carry whose target moves while it
runs re-plans toward the new target; an action the task does not know fails at start.

Grasping (descend and close; in the ``lift`` skill style close and lift, see :mod:`.tasks`), placing
(lower and open) and dropping (open) take one control step: a reactive tree checks an action's
pre-conditions while it runs, and the demonstrated hand leaves the pre-grasp range (the object its
resting height, the held cube its carry height) while grasping (placing); a slow robot descent or lift
would be halted by the tree half-way, every time. The world's skills are those of its task's
:attr:`~.tasks.TaskDefinition.skill_style`. Reaches, carries and the retreat after a release
take their minimum-jerk duration.

Simulated time only advances in :meth:`World.step`; nothing here sleeps.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Generator, Sequence

import numpy as np

from bt_learner_ros.bt.behaviours import SkillState, build, halt
from bt_learner_ros.bt.tree import Node
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.tasks import (
    GRASP_HEIGHT_TOLERANCE,
    GRASP_REACH,
    GRAVITY,
    RETREAT_HEIGHT,
    ActionSpec,
    GoalRelation,
    TaskDefinition,
    reach_path,
    robot_duration,
)

if TYPE_CHECKING:  # pragma: no cover
    from bt_learner_ros.simulation.scenes import Disturbance

PERTURBATIONS: tuple[str, ...] = ("default", "drop", "move", "target", "distractor")
TRIGGERS: tuple[str, ...] = ("carry", "placed")
"""When :func:`run_simulated` perturbs without a time: ``carry`` -- the first tick an object is held and lifted
more than :data:`LIFTED` above where it would rest; ``placed`` -- the first tick a goal relation holds."""
SUCCESS_RULES: tuple[str, ...] = ("tree", "goal")
"""``tree``: a run succeeds when the root first returns SUCCESS and the goal holds then (DESIGN.md's
contract); ``goal``: when the goal holds at any tick, whatever the tree returns (the earlier, laxer rule)."""
LIVELOCK_STARTS = 20
"""Starts of one action without root SUCCESS after which a run is a livelock (:class:`LivelockDetector`).

Measured across tasks: a reactive tree under marker noise restarts an action whose conditions flicker at
a range boundary (and tries a reach that fails at once while the hand is full), so a run that recovers
from one disturbance and succeeds may start one action many times. With the default learner on the
three tasks (``bt-learn simulate --seed 21``, descend style, every participant, 10 new scenes each run
undisturbed and disturbed at random; ``benchmarks/bench_livelock_bound.py``), the most starts of one
action in a successful run were 11 (trash, 398 successful runs), 14 (stacking, 153) and 10 (tidy, 163).
20 keeps 6 starts (more than 40 %) above the largest, so no measured recovery is cut short. A cycling
tree then ends after 2 s when a carry fails at once on every tick (0.1 s per start), 3-4 s in the
livelocks measured (a reach restarted while a carry fails), and at most about 14 s when every reach of
the cycle runs its minimum duration (ROBOT_MIN_DURATION plus two ticks per start). The executor node's
``stuck_restarts`` (5) only reports a tree as blocked (the node goes on ticking); here the run ends, so
the bound must not cut the slow recoveries short."""
SETTLE_SECONDS = 0.5  # s the world may take, without ticks, for falling objects to land before a SUCCESS is judged
LIFTED = 0.05  # m above its rest height: a held object counts as carried
TARGET_SHIFT = (0.04, 0.08)  # m, horizontal shift of a ``target`` perturbation
DISTRACTOR_SHIFT = (0.05, 0.10)  # m, horizontal shift of a ``distractor`` perturbation
OCCLUSION_SECONDS = (0.1, 0.3)  # s, how long one occlusion of a marker lasts
CARRY_LIFT = 0.10  # m arc of a carry
REPLAN_DISTANCE = 0.01  # m a target must move before a running reach re-plans
STUCK_SECONDS = 1.0  # s of idle ticks (no skill, no motion, the tree not RUNNING) after which a run is stuck

SkillPlan = Generator[None, None, SkillState]


@dataclass
class ExecutionResult:
    """The outcome of :func:`run_simulated`.

    Attributes:
        success: the goal held (after the perturbation, when one was requested) within the time limit.
        time: simulated seconds at the end of the run.
        actions: the actions started, in order (repeats included).
        ticks: how many times the tree was ticked.
        reason: why the run ended (``goal reached``, ``time limit ...``, ``stuck: ...``, ``livelock: ...``).
        perturbation: what the perturbation did, ``""`` when there was none.
        livelock: the run ended as a livelock (:class:`LivelockDetector`), not as another failure.
    """

    success: bool
    time: float
    actions: list[str] = field(default_factory=list)
    ticks: int = 0
    reason: str = ""
    perturbation: str = ""
    livelock: bool = False


class LivelockDetector:
    """Tells a tree that cycles (reach -> carry -> reach -> carry ...) from one that recovers.

    The rule is the executor's (:class:`~bt_learner_ros.bt.executor.TreeExecutor`, ``stuck_restarts``):
    one action started ``max_starts`` times without the root returning SUCCESS in between. Unlike the
    executor, every start counts, also one whose skill fails at once (a carry with nothing in hand is
    half of the cycle). :meth:`cycle` names the repeating sequence of starts.

    Args:
        max_starts: the bound, :data:`LIVELOCK_STARTS` (see there for its derivation).
    """

    def __init__(self, max_starts: int) -> None:
        if max_starts < 1:
            raise ConfigError(f"the livelock bound must be >= 1 start, got {max_starts}")
        self.max_starts = max_starts
        self.starts: Counter[str] = Counter()
        self.recent: list[str] = []

    def observe(self, started: Sequence[str], root: str) -> str:
        """Count the actions ``started`` since the last call, then the root's status of this tick;
        returns ``"livelock: ..."`` once one action reached the bound, else ``""``."""
        self.starts.update(started)
        self.recent = (self.recent + list(started))[-4 * self.max_starts:]
        if root == "SUCCESS":
            self.starts.clear()
            self.recent = []
            return ""
        action, count = max(self.starts.items(), key=lambda item: item[1], default=("", 0))
        if count < self.max_starts:
            return ""
        return f"livelock: {action} started {count} times without SUCCESS ({self.cycle()})"

    def cycle(self) -> str:
        """The shortest sequence of starts that the last ones repeat, ``A -> B -> A -> ...``."""
        recent = self.recent
        for period in range(1, len(recent) // 2 + 1):
            if recent[-period:] == recent[-2 * period:-period]:
                return " -> ".join(recent[-period:] + recent[-period:][:1]) + " -> ..."
        return " -> ".join(recent[-6:])


class World:
    """The simulated task scene and robot hand.

    Args:
        task: the task definition.
        seed: picks the start scene (start poses as in a demonstration) and the perturbations.
        noise: standard deviation of the marker noise on :meth:`features`, metres (0 = exact).
        positions: an explicit start scene, shape (n_objects, 3), metres; default: sampled from ``seed``.
        occlusion_rate: occlusions per second per marker (the reference marker excepted); an occluded
            marker keeps its last observed position for ``OCCLUSION_SECONDS``, as the perception node's
            occlusion hold does (0 = never).
        geometry: per action, the offset (3,) in metres its skill ends at, as
            :func:`skill_geometry` measures it in demonstrations (reach/grasp: hand minus object; carry:
            held object minus target; drop/place: hand minus target after the retreat); actions not in
            it use the task's nominal geometry. The robot then does what this demonstrator did.

    Attributes:
        feature_names: the task's features, in column order.
        time: simulated seconds since the start.
        positions: marker positions, shape (n_objects, 3), metres (row 0 is the hand).
        started: every action started, in order.
    """

    def __init__(self, task: TaskDefinition, seed: int = 0, noise: float = 0.0,
                 positions: np.ndarray | None = None, geometry: dict[str, np.ndarray] | None = None,
                 occlusion_rate: float = 0.0) -> None:
        self.task = task
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), task.seed_key, 7]))
        if positions is None:
            positions = task.sample_scene(self.rng)
        positions = np.asarray(positions, dtype=float)
        if positions.shape != (len(task.objects), 3):
            raise ConfigError(f"positions: expected shape ({len(task.objects)}, 3), got {positions.shape}")
        self.positions = positions.copy()
        self.noise = float(noise)
        self.occlusion_rate = float(occlusion_rate)
        self._observed = self.positions.copy()
        self._occluded_until = np.zeros(len(task.objects))
        self.geometry = {a: np.asarray(g, dtype=float).reshape(3) for a, g in (geometry or {}).items()}
        self.feature_names: list[str] = task.feature_names
        self._feature_index = {name: i for i, name in enumerate(self.feature_names)}
        self.time = 0.0
        self.held: int | None = None
        self.offset = np.zeros(3)
        self.falling: dict[int, tuple[float, float]] = {}  # object -> (release time, release height)
        self.started: list[str] = []
        self._skill: tuple[str, SkillPlan] | None = None
        self._states: dict[str, SkillState] = {}
        self._dt = 0.0
        self._fraction = 0.0  # share of the running skill's planned motion done, 0 to 1
        self._features: np.ndarray | None = None

    # -- feature source -------------------------------------------------------------------------------

    def features(self) -> np.ndarray:
        """The current features, shape (F,), metres (with marker noise when configured)."""
        if self._features is None:
            positions = self.positions
            if self.noise > 0 or self.occlusion_rate > 0:
                positions = positions.copy()
                if self.noise > 0:
                    positions += self.rng.normal(0.0, self.noise, positions.shape)
                hidden = self._occluded_until > self.time
                positions[hidden] = self._observed[hidden]
                self._observed = positions
            self._features = self.task.layout.compute(positions)
        return self._features

    def feature(self, name: str) -> float:
        """The current value of feature ``name``, metres; NaN for a feature the task does not have."""
        index = self._feature_index.get(name)
        return math.nan if index is None else float(self.features()[index])

    # -- skill runner ---------------------------------------------------------------------------------

    def start(self, action: str) -> None:
        """Start the skill of ``action``. A skill that ends at once (fails at start, or has nothing to
        do) leaves a running skill alone; otherwise the running skill is cancelled (one hand)."""
        self.started.append(action)
        try:
            spec = self.task.action(action)
        except ConfigError:
            self._states[action] = SkillState.FAILED
            return
        plan = self._plan(spec)
        if plan is None:
            self._states[action] = SkillState.FAILED
            return
        self._dt = 0.0
        previous_fraction, self._fraction = self._fraction, 0.0
        try:
            next(plan)
        except StopIteration as stop:
            self._states[action] = stop.value
            self._fraction = previous_fraction  # the running skill (if any) goes on
            return
        if self._skill is not None:
            self.cancel(self._skill[0])
        self._states[action] = SkillState.RUNNING
        self._skill = (action, plan)

    def progress(self, action: str) -> float:
        """How far the skill of ``action`` has come: while it runs, the share (0 to 1) of its planned
        motion done (a re-planned reach starts over); 1 once it has succeeded (until it is started
        again); 0 otherwise. The moment of a disturbance "during" an action (:mod:`.scenes`)."""
        if self._skill is not None and self._skill[0] == action:
            return self._fraction
        return 1.0 if self._states.get(action) is SkillState.SUCCEEDED else 0.0

    def poll(self, action: str) -> SkillState:
        """The state of the skill of ``action`` started last (FAILED if it never was)."""
        return self._states.get(action, SkillState.FAILED)

    def cancel(self, action: str) -> None:
        """Stop the skill of ``action`` where it is (the hand stops; a held object stays held)."""
        if self._skill is not None and self._skill[0] == action:
            self._skill[1].close()
            self._skill = None
            self._states[action] = SkillState.FAILED

    # -- time -----------------------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance the running skill, the held object and falling objects by ``dt`` seconds."""
        if dt < 0:
            raise ConfigError(f"dt must be >= 0 seconds, got {dt}")
        self.time += dt
        self._advance(dt)
        self._physics()
        if self.occlusion_rate > 0 and dt > 0:
            start = self.rng.random(len(self.task.objects)) < -math.expm1(-self.occlusion_rate * dt)
            start[1] = False  # the reference marker
            start &= self._occluded_until <= self.time
            self._occluded_until[start] = self.time + self.rng.uniform(*OCCLUSION_SECONDS, int(start.sum()))
        self._features = None

    def _advance(self, dt: float) -> None:
        if self._skill is None:
            return
        action, plan = self._skill
        self._dt = dt
        try:
            next(plan)
        except StopIteration as stop:
            self._states[action] = stop.value
            self._skill = None
        self._follow()

    def _follow(self) -> None:
        if self.held is not None:
            self.positions[self.held] = self.positions[0] + self.offset
        self._features = None

    def _physics(self) -> None:
        """Falling objects fall; unsupported resting ones start falling."""
        for index, spec in enumerate(self.task.objects):
            if spec.role != "movable" or index == self.held or index in self.falling:
                continue
            rest = self.task.rest_height(self.positions, index, self._no_support())
            if self.positions[index, 2] > rest + 1e-3:
                self.falling[index] = (self.time, float(self.positions[index, 2]))
        for index, (t0, z0) in list(self.falling.items()):
            rest = self.task.rest_height(self.positions, index, self._no_support(index))
            z = z0 - 0.5 * GRAVITY * (self.time - t0) ** 2
            if z <= rest:
                self.positions[index, 2] = rest
                del self.falling[index]
            else:
                self.positions[index, 2] = z

    def _no_support(self, *extra: int) -> frozenset[int]:
        ignore = {0, *self.falling, *extra}
        if self.held is not None:
            ignore.add(self.held)
        return frozenset(ignore)

    # -- skills (generators: each next() is one step of self._dt seconds) ------------------------------

    def _offset(self, spec: ActionSpec) -> np.ndarray:
        """Where ``spec``'s skill ends, relative to its object (reach, grasp) or target (the others)."""
        if spec.name in self.geometry:
            return self.geometry[spec.name]
        if spec.kind in ("drop", "place"):
            return np.array([np.nan, np.nan, np.nan])  # retreat straight up
        return np.array([0.0, 0.0, spec.height])

    def _plan(self, spec: ActionSpec) -> SkillPlan | None:
        """The skill of ``spec`` as a step generator, or None when it fails at start."""
        obj = self.task.index(spec.obj)
        offset = self._offset(spec)
        if spec.kind == "reach":
            if self.held is not None:
                return None
            return self._move(lambda: self.positions[obj] + offset, 0.03)
        if spec.kind == "grasp":
            if self.held == obj:
                return self._done()
            if self.held is not None or obj in self.falling:
                return None
            delta = self.positions[0] - self.positions[obj]
            if self.task.skill_style == "lift":  # the hand must be at the grasp pose
                off = delta - offset
                if math.hypot(off[0], off[1]) > GRASP_REACH or abs(off[2]) > GRASP_HEIGHT_TOLERANCE:
                    return None
                return self._close_and_lift(obj, offset, spec.lift)
            if math.hypot(delta[0], delta[1]) > GRASP_REACH or not 0.0 <= delta[2] <= 0.15:
                return None
            return self._grasp(obj, offset)
        if self.held != obj:
            return None
        target = self.task.index(spec.target)
        if spec.kind == "carry":
            return self._move(lambda: self.positions[target] + offset - self.offset, CARRY_LIFT)
        return self._release(obj, target, offset, lower=spec.kind == "place")

    def _done(self) -> SkillPlan:
        return SkillState.SUCCEEDED
        yield  # pragma: no cover - makes this a generator

    def _move(self, target_of: Callable[[], np.ndarray], lift: float) -> SkillPlan:
        """Minimum-jerk reach of the hand toward ``target_of()``, re-planning when the target moves."""
        start = self.positions[0].copy()
        target = target_of().copy()
        duration = robot_duration(float(np.linalg.norm(target - start)))
        elapsed = 0.0
        while True:
            yield
            elapsed += self._dt
            moved = target_of()
            if np.linalg.norm(moved - target) > REPLAN_DISTANCE:
                start, target = self.positions[0].copy(), moved.copy()
                duration = robot_duration(float(np.linalg.norm(target - start)))
                elapsed = self._dt
            self._fraction = min(elapsed / duration, 1.0)
            self.positions[0] = reach_path(start, target, self._fraction, lift)
            self._follow()
            if elapsed >= duration:
                return SkillState.SUCCEEDED

    def _grasp(self, obj: int, offset: np.ndarray) -> SkillPlan:
        """Descend to ``offset`` from the object and close, within one step (see :class:`World`)."""
        yield
        self.positions[0] = self.positions[obj] + offset
        self.held = obj
        self.offset = self.positions[obj] - self.positions[0]
        self._follow()
        return SkillState.SUCCEEDED

    def _close_and_lift(self, obj: int, offset: np.ndarray, lift: float) -> SkillPlan:
        """Close the hand at the grasp pose ``offset`` from the object and lift hand and object by ``lift``
        metres, within one step (the ``lift`` style; see :class:`World`). After a reach that ended at the
        grasp pose the hand-object offset does not change; a hand a halted reach left short of it (within
        the tolerances of :meth:`_plan`) is brought there as the fingers close."""
        yield
        self.positions[0] = self.positions[obj] + offset
        self.held = obj
        self.offset = self.positions[obj] - self.positions[0]
        self.positions[0, 2] += lift
        self._follow()
        return SkillState.SUCCEEDED

    def _release(self, obj: int, target: int, offset: np.ndarray, lower: bool) -> SkillPlan:
        """Open the hand within one step (``place``: after lowering the object onto its support), then
        retreat upwards while a dropped object falls."""
        yield
        if lower:
            rest = self.task.rest_height(self.positions, obj, self._no_support(obj))
            self.positions[0, 2] += rest + 0.002 - self.positions[obj, 2]
            self._follow()
        self.held = None
        self.falling[obj] = (self.time, float(self.positions[obj, 2]))
        up = self.positions[0] + np.array([0.0, 0.0, RETREAT_HEIGHT])
        if not np.isnan(offset).any():
            up = self.positions[target] + offset
        yield from self._move(lambda: up, 0.0)
        while obj in self.falling:
            yield
        return SkillState.SUCCEEDED

    # -- task -----------------------------------------------------------------------------------------

    def idle(self) -> bool:
        """No skill is running and nothing is falling."""
        return self._skill is None and not self.falling

    def goal_reached(self) -> bool:
        """The task's goal holds, with nothing held and nothing falling."""
        return self.held is None and not self.falling and self.task.goal_reached(self.positions)

    def perturb(self, kind: str = "default", obj: str = "") -> str:
        """Disturb the task mid-execution; returns what was done.

        ``drop``: the held object is knocked out of the hand and lands at a random free spot of its
        start region. ``move``: an object that is not held is put back at a random free spot: ``obj``
        when given (e.g. the object being reached, or one just released into its container), else
        (trash: the trash, even out of the trashcan; tidy: the last object put away, or the paper when
        none is; stacking: the top cube of the stack, or the next cube to be picked when none is
        stacked yet). ``target``: where the held object is being taken (else the
        support of the first goal relation that does not hold yet) is shifted on the table by
        :data:`TARGET_SHIFT`, with everything resting on or in it. ``distractor``: one of the task's
        distractors is shifted by :data:`DISTRACTOR_SHIFT`. ``default``: ``drop`` when something is held,
        else ``move``.
        """
        if kind not in PERTURBATIONS:
            raise ConfigError(f"unknown perturbation {kind!r}; expected one of {', '.join(PERTURBATIONS)}")
        if kind == "default":
            kind = "drop" if self.held is not None else "move"
        if kind in ("target", "distractor"):
            return self._shift(kind)
        if kind == "drop":
            if self.held is None:
                return "drop: nothing held, nothing done"
            index = self.held
            self.held = None
            if self._skill is not None:  # the running skill loses its object
                self.cancel(self._skill[0])
            verb = "knocked out of the hand"
        else:
            index = self.task.index(obj) if obj else self._movable_to_disturb()
            if index == self.held:
                return f"move: {self.task.objects[index].name} is held, nothing done"
            verb = "moved"
        spot = self.task.random_table_spot(self.rng, self.positions, self.task.objects[index].name)
        self.positions[index] = spot
        self.falling.pop(index, None)
        self._physics()
        self._features = None
        name = self.task.objects[index].name
        return f"{kind}: {name} {verb} to ({spot[0]:.3f}, {spot[1]:.3f}) at t={self.time:.2f} s"

    def _shift(self, kind: str) -> str:
        """The ``target`` and ``distractor`` perturbations (see :meth:`perturb`)."""
        if kind == "distractor":
            names = self.task.distractors
            if not names:
                return "distractor: the task has none, nothing done"
            group = [self.task.index(names[int(self.rng.integers(len(names)))])]
            low, high = DISTRACTOR_SHIFT
        else:
            target = self._target()
            if target is None:
                return "target: no target, nothing done"
            group = self._stack_of(target)
            low, high = TARGET_SHIFT
        angle = self.rng.uniform(0.0, 2.0 * math.pi)
        shift = self.rng.uniform(low, high) * np.array([math.cos(angle), math.sin(angle), 0.0])
        bottom = self.positions[group[0], :2] + shift[:2]
        extent = np.asarray(self.task.table_extent) - 0.05
        shift[:2] += np.clip(bottom, -extent, extent) - bottom  # stays on the table
        for index in group:
            self.positions[index] += shift
        self._features = None
        names = ", ".join(self.task.objects[i].name for i in group)
        return f"{kind}: {names} shifted by ({shift[0]:.3f}, {shift[1]:.3f}) at t={self.time:.2f} s"

    def _target(self) -> int | None:
        """Where the held object is being taken, else the support of the first unmet goal relation."""
        if self.held is not None:
            held = self.task.objects[self.held].name
            for spec in self.task.actions:
                if spec.kind == "carry" and spec.obj == held and spec.target:
                    return self.task.index(spec.target)
        for relation in self.task.goal_relations:
            if not self.task.relation_holds(relation, self.positions):
                return self.task.index(relation.support)
        return None

    def _stack_of(self, index: int) -> list[int]:
        """``index``'s stack from its bottom: the movable object it rests on (transitively), itself, and
        everything resting on or in it (by the task's goal relations' geometry), bottom first."""
        def on(upper: int, lower: int) -> bool:
            relation = GoalRelation(self.task.objects[upper].name,
                                    "in" if self.task.objects[lower].is_container else "on",
                                    self.task.objects[lower].name)
            return self.task.relation_holds(relation, self.positions)

        movable = [i for i, o in enumerate(self.task.objects) if o.role == "movable" and i != self.held]
        bottom = index
        while True:
            below = [j for j in movable if j != bottom and on(bottom, j)]
            if not below:
                break
            bottom = below[0]
        group = [bottom]
        for current in group:
            group.extend(j for j in movable if j not in group and on(j, current))
        return group

    def carrying(self) -> bool:
        """An object is held and lifted more than :data:`LIFTED` above where it would rest."""
        if self.held is None:
            return False
        rest = self.task.rest_height(self.positions, self.held, self._no_support(self.held))
        return bool(self.positions[self.held, 2] - rest > LIFTED)

    def placed(self) -> bool:
        """Some goal relation holds, with nothing held or falling."""
        return self.held is None and not self.falling and any(
            self.task.relation_holds(r, self.positions) for r in self.task.goal_relations)

    def _movable_to_disturb(self) -> int:
        """The object a ``move`` perturbation displaces: the last goal object already in place, else the
        first goal object (the next to be handled)."""
        placed = [r for r in self.task.goal_relations if self.task.relation_holds(r, self.positions)]
        relation = placed[-1] if placed else self.task.goal_relations[0]
        return self.task.index(relation.obj)


def _relative(values: dict[str, np.ndarray], a: str, b: str) -> np.ndarray:
    """Position of ``a`` minus position of ``b`` from the pair features (dx_<a>_<b> = b - a), (N, 3)."""
    if f"dx_{b}_{a}" in values:
        return np.stack([values[f"{c}_{b}_{a}"] for c in ("dx", "dy", "dz")], axis=-1)
    return -np.stack([values[f"{c}_{a}_{b}"] for c in ("dx", "dy", "dz")], axis=-1)


def skill_geometry(task: TaskDefinition, demos: Sequence[Demonstration], n_p: int = 5) -> dict[str, np.ndarray]:
    """How these demonstrations end each action, as the robot's skill targets (see :class:`World`).

    For every action: the mean over demonstrations of the last ``n_p`` samples of the action (NaN
    ignored) of hand minus object (reach, grasp), held object minus target (carry) or hand minus target
    (drop, place), metres, from the pair features. Actions whose features are missing are left out.
    """
    geometry: dict[str, np.ndarray] = {}
    for spec in task.actions:
        a, b = ("hand", spec.obj) if spec.kind in ("reach", "grasp") else \
            ((spec.obj, spec.target) if spec.kind == "carry" else ("hand", spec.target))
        samples = []
        for demo in demos:
            index = np.flatnonzero(demo.actions == spec.name)[-n_p:]
            if not index.size:
                continue
            suffixes = (f"_{a}_{b}", f"_{b}_{a}")
            try:
                columns = {n: demo.feature(n)[index] for n in demo.feature_names if n.endswith(suffixes)}
                samples.append(_relative(columns, a, b))
            except KeyError:
                continue
        if samples:
            mean = np.nanmean(np.concatenate(samples), axis=0)
            if np.isfinite(mean).all():
                geometry[spec.name] = mean
    return geometry


def run_simulated(tree: Node, world: World, time_limit: float | None = None, tick_hz: float = 10.0,
                  perturb_at: float | None = None, perturb_kind: str = "default", perturb_on: str | None = None,
                  success_rule: str = "tree",
                  ticker: tuple[Callable[[], str], Callable[[], None]] | None = None,
                  disturbance: "Disturbance | None" = None) -> ExecutionResult:
    """The simulated-time runner of the evaluation: tick ``tree`` against ``world`` until the run is decided.

    This is not a second executor: the executor node's :class:`~bt_learner_ros.bt.executor.TreeExecutor`
    ticks on the wall clock against live features (staleness, tree swaps, status). Here the world's
    clock advances exactly ``1 / tick_hz`` simulated seconds per tick, so a run is deterministic and
    much faster than real time -- what :mod:`bt_learner_ros.evaluation.runner` needs for its
    execution-success rows.

    Each tick: perturb when due, tick the tree once, judge, then advance the world by ``1 / tick_hz`` s.
    A perturbation is due at simulated ``perturb_at`` seconds, or on ``perturb_on`` (:data:`TRIGGERS`:
    ``carry``, ``placed``); when the tree returns SUCCESS while one is still pending, it is done then and
    the run goes on.

    ``success_rule`` (:data:`SUCCESS_RULES`): ``tree`` (default, DESIGN.md's contract) -- the run ends
    the first time the root returns SUCCESS (after the perturbation), and succeeds iff the world's goal
    holds at that moment (objects still falling, e.g. a cube released 2 mm above its support, are let
    land first, for at most ``SETTLE_SECONDS``); ``goal`` -- the run succeeds as soon as the goal holds
    at any tick after the perturbation, whatever the tree returns (the laxer rule of the "demonstrated
    scene" figures). Like the executor node, a tick that returns FAILURE does not end the run (the tree
    is ticked again at its rate: a reactive tree often fails for a tick while an object falls). The run
    ends at the time limit; early as a *livelock* when one action has been started :data:`LIVELOCK_STARTS`
    times without the root returning SUCCESS in between (:class:`LivelockDetector`; ``livelock`` is set
    in the result); or when it is stuck:
    for ``STUCK_SECONDS`` of consecutive ticks the tree returns SUCCESS or FAILURE, no skill runs,
    nothing falls, nothing moves and no skill starts. (One such tick is not enough: a tree with memory
    nodes, or a skill that ends at once because the hand is already there, fails for a tick and goes on
    at the next.)

    Args:
        tree: the tree to run (model nodes of :mod:`bt_learner_ros.bt.tree`).
        world: the world; it is advanced in place.
        time_limit: simulated seconds; default: the task's ``time_limit`` (plus ``perturb_at``, or plus
            the same again when a perturbation is triggered by an event).
        tick_hz: tick rate, Hz.
        perturb_at: when to perturb, simulated seconds; None = never (unless ``perturb_on``).
        perturb_kind: see :meth:`World.perturb`.
        perturb_on: perturb on this event instead of (or before) ``perturb_at``.
        success_rule: ``tree`` or ``goal``.
        ticker: ``(tick, halt)`` of another engine bound to ``world`` (``tick()`` returns ``SUCCESS``,
            ``FAILURE`` or ``RUNNING``), e.g. :func:`~.scenes.btcpp_ticker`; default: ``tree`` in py_trees.
        disturbance: instead of ``perturb_*``, a disturbance at a moment of one action
            (:class:`~.scenes.Disturbance`: ``due(world)`` says when, ``apply(world)`` does it).
    """

    if tick_hz <= 0:
        raise ConfigError(f"tick_hz must be > 0, got {tick_hz}")
    if perturb_kind not in PERTURBATIONS:
        raise ConfigError(f"unknown perturbation {perturb_kind!r}; expected one of {', '.join(PERTURBATIONS)}")
    if perturb_on is not None and perturb_on not in TRIGGERS:
        raise ConfigError(f"unknown perturbation trigger {perturb_on!r}; expected one of {', '.join(TRIGGERS)}")
    if success_rule not in SUCCESS_RULES:
        raise ConfigError(f"unknown success rule {success_rule!r}; expected one of {', '.join(SUCCESS_RULES)}")
    if time_limit is not None:
        limit = time_limit
    elif perturb_on is not None or disturbance is not None:
        limit = 2.0 * world.task.time_limit
    else:
        limit = world.task.time_limit + (perturb_at or 0.0)
    tick, stop = ticker if ticker is not None else _py_trees_ticker(tree, world)
    result = ExecutionResult(success=False, time=world.time)
    first_action = len(world.started)
    pending = perturb_at is not None or perturb_on is not None or disturbance is not None
    dt = 1.0 / tick_hz
    stuck_ticks, idle_ticks = max(2, math.ceil(STUCK_SECONDS * tick_hz)), 0
    livelock = LivelockDetector(LIVELOCK_STARTS)

    def perturb() -> str:
        return disturbance.apply(world) if disturbance is not None else world.perturb(perturb_kind)

    def due() -> bool:
        if disturbance is not None and disturbance.due(world):
            return True
        if perturb_at is not None and world.time >= perturb_at:
            return True
        if perturb_on == "carry" and world.carrying():
            return True
        if perturb_on == "placed" and world.placed():
            return True
        return success_rule == "goal" and world.goal_reached()

    try:
        while True:
            if pending and due():
                result.perturbation = perturb()
                pending = False
            before, n_started = world.positions.copy(), len(world.started)
            status = tick()
            result.ticks += 1
            if success_rule == "tree" and status == "SUCCESS":
                if pending:  # done before the perturbation came: perturb now and go on
                    result.perturbation = perturb()
                    pending = False
                    status = tick()
                    result.ticks += 1
                if status == "SUCCESS":
                    settle = 0.0  # an object released a few mm above its support is still falling: let it land
                    while world.falling and settle < SETTLE_SECONDS:
                        world.step(dt)
                        settle += dt
                    result.success = world.goal_reached()
                    result.reason = ("goal reached" if result.success
                                     else "the tree returned SUCCESS but the goal does not hold")
                    break
            if success_rule == "goal" and not pending and world.goal_reached():
                result.success, result.reason = True, "goal reached"
                break
            if world.time >= limit:
                result.reason = f"time limit ({limit:.0f} s), last tick {status}"
                break
            cycling = livelock.observe(world.started[n_started:], status)
            if cycling:
                result.reason, result.livelock = cycling, True
                break
            world.step(dt)
            idle = (status != "RUNNING" and not pending and world.idle() and len(world.started) == n_started
                    and np.allclose(before, world.positions, atol=1e-9))
            idle_ticks = idle_ticks + 1 if idle else 0
            if idle_ticks >= stuck_ticks:
                result.reason = (f"stuck: the tree returns {status} and nothing moves "
                                 f"for {STUCK_SECONDS:g} s")
                break
    finally:
        stop()
    result.time = world.time
    result.actions = world.started[first_action:]
    return result


def _py_trees_ticker(tree: Node, world: World) -> tuple[Callable[[], str], Callable[[], None]]:
    """``(tick, halt)`` of ``tree`` built in py_trees against ``world``."""
    root = build(tree, world.feature, world)

    def tick() -> str:
        root.tick_once()
        return str(root.status.name)

    return tick, lambda: halt(root)
