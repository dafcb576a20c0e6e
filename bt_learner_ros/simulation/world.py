"""A world that executes trees: the robot's hand, the task's objects, and the skills behind ``RunAction``.

:class:`World` is both a :class:`~bt_learner_ros.bt.behaviours.SkillRunner` (``start``/``poll``/``cancel``)
and a feature source (``feature(name)``), so either engine of :mod:`bt_learner_ros.bt.engines` runs any
tree against it, and :func:`bt_learner_ros.simulation.harness.run_simulated` does exactly that. The
simulated-world ROS node wraps the same class.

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
from typing import Callable, Generator, Sequence

import numpy as np

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.data.features import feature_objects
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.sensing import MarkerSensing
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

PERTURBATIONS: tuple[str, ...] = ("default", "drop", "move", "target", "distractor")
LIFTED = 0.05  # m above its rest height: a held object counts as carried
TARGET_SHIFT = (0.04, 0.08)  # m, horizontal shift of a ``target`` perturbation
DISTRACTOR_SHIFT = (0.05, 0.10)  # m, horizontal shift of a ``distractor`` perturbation
CARRY_LIFT = 0.10  # m arc of a carry
REPLAN_DISTANCE = 0.01  # m a target must move before a running reach re-plans

SkillPlan = Generator[None, None, SkillState]


class World:
    """The simulated task scene and robot hand.

    Args:
        task: the task definition.
        seed: picks the start scene (start poses as in a demonstration) and the perturbations.
        noise: standard deviation of the marker noise on :meth:`features`, metres (0 = exact).
        positions: an explicit start scene, shape (n_objects, 3), metres; default: sampled from ``seed``.
        occlusion_rate: occlusions per second per marker (the reference marker excepted); an occluded
            marker keeps its last observed position for :data:`~.sensing.OCCLUSION_SECONDS`, as the
            perception node's occlusion hold does (0 = never).
        geometry: per action, the offset (3,) in metres its skill ends at, as
            :func:`skill_geometry` measures it in demonstrations (reach/grasp: hand minus object; carry:
            held object minus target; drop/place: hand minus target after the retreat); actions not in
            it use the task's nominal geometry. The robot then does what this demonstrator did.

    Attributes:
        feature_names: the task's features, in column order.
        time: simulated seconds since the start.
        positions: marker positions, shape (n_objects, 3), metres (row 0 is the hand).
        sensing: how :meth:`features` sees them (:class:`~.sensing.MarkerSensing`; its ``tracker``: what the
            perception node does beyond the hold, told of every disturbance).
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
        self.sensing = MarkerSensing(self.positions, self.rng, noise, occlusion_rate)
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
        """The current features, shape (F,), metres, as sensed (:attr:`sensing`: noise, occlusions)."""
        if self._features is None:
            self._features = self.task.layout.compute(self.sensing.sense(self.positions, self.time))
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
        self.sensing.step(self.time, dt)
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
        self._moved_in_no_time()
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
        self._moved_in_no_time()
        names = ", ".join(self.task.objects[i].name for i in group)
        return f"{kind}: {names} shifted by ({shift[0]:.3f}, {shift[1]:.3f}) at t={self.time:.2f} s"

    def _moved_in_no_time(self) -> None:
        """A disturbance moved objects between two frames: new features, and the sensing told."""
        self._features = None
        self.sensing.moved_in_no_time()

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
            try:
                columns = {n: demo.feature(n)[index] for n in demo.feature_names
                           if feature_objects(n, task.object_names) in ((a, b), (b, a))}
                samples.append(_relative(columns, a, b))
            except KeyError:
                continue
        if samples:
            mean = np.nanmean(np.concatenate(samples), axis=0)
            if np.isfinite(mean).all():
                geometry[spec.name] = mean
    return geometry
