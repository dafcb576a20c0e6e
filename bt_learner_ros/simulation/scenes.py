"""Execution in new scenes: does a learned tree do the *task*, not replay the demonstration scene?

The protocol behind the headline execution figures of ``bt-learn evaluate`` (DESIGN.md, contract
"execution success"):

- **new scenes**: every scene is drawn from the task's own start distribution
  (:meth:`~.tasks.TaskDefinition.sample_scene`: movable objects anywhere in their start regions),
  independently of the demonstrations, and every static distractor (:attr:`~.tasks.TaskDefinition.distractors`)
  is displaced on the table by :data:`DISTRACTOR_SCENE_SHIFT` (a different direction and distance in
  every scene) -- the table arranged anew;
- **the robot's own skills**: the world's skills have the task's nominal geometry, the same for every
  participant (no :func:`~.world.skill_geometry` fitted to the demonstrator);
- **sensing as in the recordings**: :data:`NOISE` marker noise on every feature, and short occlusions
  (:data:`OCCLUSION_RATE` per marker and second) during which a marker's last position is held, as the
  perception node does (:mod:`.sensing`; the evaluation adds the perception node's object permanence,
  :func:`~bt_learner_ros.evaluation.runner.perceived_occlusions`: a hidden hand or carried object moves
  with what it carries or what carries it);
- **success** = the tree's root returns SUCCESS and the world's goal holds at that moment, within the
  time limit (``success_rule="tree"`` of :func:`~.harness.run_simulated`);
- **disturbances**, one per perturbed run, at a random moment of a random action (:data:`DISTURBANCES`,
  the ``random`` protocol, the default): the object knocked out of the hand during a carry, the object
  moved during its reach, the object taken back out of its container (off its base) after its release,
  or the carry's target moved during the carry -- which one, of which action, and when (the share of
  the action's planned motion done, uniform in :data:`MOMENTS`) drawn per scene (:class:`Disturbance`).
  The ``fixed`` protocol (:data:`PROTOCOLS`, the earlier figures) cycles through four fixed kinds
  instead (:data:`PERTURBATIONS`): the carried object knocked out of the hand once it is lifted, the
  target moved at the same moment, a distractor moved then, and the placed object moved away after it
  was placed;
- **both engines**: :func:`run_scene` runs a tree in py_trees (the executor node's library) or in
  BehaviorTree.CPP (``behaviortreepy``, the exported XML as a BT.CPP user loads it), with the same world
  (the adapters: :mod:`bt_learner_ros.bt.engines`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.engines import ENGINES
from bt_learner_ros.bt.tree import Node
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.harness import ExecutionResult, run_simulated
from bt_learner_ros.simulation.tasks import ActionKind, TaskDefinition
from bt_learner_ros.simulation.world import World

N_SCENES = 10
"""Scenes per participant (each run once undisturbed and once perturbed)."""
NOISE = 0.002
"""Marker noise during execution, metres (standard deviation per axis; the recordings have 1-3 mm)."""
OCCLUSION_RATE = 0.1
"""Occlusions per second per marker during execution (each lasts 0.1-0.3 s, the last position held)."""
DISTRACTOR_SCENE_SHIFT = (0.03, 0.08)
"""How far each distractor stands from where it stood in the demonstrations, metres (uniform)."""
PERTURBATIONS: tuple[tuple[str, str], ...] = (("drop", "carry"), ("target", "carry"), ("move", "placed"),
                                              ("distractor", "carry"))
"""(kind, trigger) of :meth:`~.world.World.perturb` / :func:`~.harness.run_simulated`, cycled over the scenes
of the ``fixed`` protocol."""
DISTURBANCES: tuple[tuple[str, tuple[ActionKind, ...], bool], ...] = (
    ("drop", ("carry",), False), ("move", ("reach",), False), ("move", ("drop", "place"), True),
    ("target", ("carry",), False))
"""The ``random`` protocol's disturbances: (kind of :meth:`~.world.World.perturb`, the action kinds it
happens during, whether it happens *after* the action instead): the object knocked out of the hand during
a carry; the object moved during its reach; the object taken back out of its container (off its base)
after its release; the carry's target moved during the carry. Each perturbed run draws one, uniformly."""
MOMENTS = (0.05, 0.95)
"""The moment of a disturbance during an action: the share of the action's planned motion done, uniform
in this interval (not at the very start or end, where "during" would be "before" or "after")."""
PROTOCOLS: tuple[str, ...] = ("random", "fixed")
"""``random``: each perturbed run disturbed at a random moment of a random action (:data:`DISTURBANCES`);
``fixed``: the four fixed kinds and moments of :data:`PERTURBATIONS`, cycled over the scenes."""


@dataclass(frozen=True)
class Disturbance:
    """A disturbance at a moment of one action (the ``random`` protocol), seen and done by
    :func:`~.harness.run_simulated` through :meth:`due` and :meth:`apply`.

    Attributes:
        kind: ``drop``, ``move`` or ``target`` (:meth:`~.world.World.perturb`).
        action: the action during which (or, ``after``, once it has succeeded) it happens.
        moment: share of the action's planned motion done when it happens, in :data:`MOMENTS`
            (:meth:`~.world.World.progress`); 1 for ``after``.
        obj: the object moved (``move``), else "".
    """

    kind: str
    action: str
    moment: float
    obj: str = ""

    @property
    def after(self) -> bool:
        return self.moment >= 1.0

    def due(self, world: World) -> bool:
        """The action (the last time it was started) has come this far, or (``after``) has succeeded: a
        released object has landed (a release ends when it has)."""
        if self.after:
            return world.poll(self.action) is SkillState.SUCCEEDED
        return world.progress(self.action) >= self.moment

    def apply(self, world: World) -> str:
        """Disturb ``world``; returns what was done and when."""
        return f"{world.perturb(self.kind, self.obj)} ({self.label})"

    @property
    def label(self) -> str:
        """``drop during Move-to-Trashcan at 43 %``, ``move after Drop-Trash``."""
        return f"{self.kind} after {self.action}" if self.after else \
            f"{self.kind} during {self.action} at {self.moment:.0%}"


def draw_disturbance(task: TaskDefinition, rng: np.random.Generator) -> Disturbance:
    """One disturbance of the ``random`` protocol: a kind of :data:`DISTURBANCES`, one of the task's
    actions it can happen during (or after), a moment in :data:`MOMENTS`; all uniform."""
    kind, kinds, after = DISTURBANCES[int(rng.integers(len(DISTURBANCES)))]
    actions = [a for a in task.actions if a.kind in kinds]
    if not actions:
        raise ConfigError(f"task {task.name}: no action of kind {' or '.join(kinds)} to disturb")
    spec = actions[int(rng.integers(len(actions)))]
    moment = 1.0 if after else float(rng.uniform(*MOMENTS))
    return Disturbance(kind, spec.name, moment, spec.obj if kind == "move" else "")


@dataclass(frozen=True)
class Scene:
    """One execution scene.

    Attributes:
        index: its number among a participant's scenes.
        seed: the world's seed (noise, occlusions, perturbation spots).
        positions: the start scene, shape (n_objects, 3), metres.
        perturbation: the kind of the perturbed run's perturbation (the ``fixed`` protocol).
        trigger: when it happens (``carry`` or ``placed``).
        disturbance: the perturbed run's disturbance in the ``random`` protocol (then it replaces
            ``perturbation`` and ``trigger``), None in the ``fixed`` one.
    """

    index: int
    seed: int
    positions: np.ndarray = field(compare=False, repr=False)
    perturbation: str = "drop"
    trigger: str = "carry"
    disturbance: Disturbance | None = None

    @property
    def label(self) -> str:
        """What the perturbed run's disturbance is (``drop during Move-to-Trashcan at 43 %``, ``drop``)."""
        return self.disturbance.label if self.disturbance is not None else self.perturbation


def new_scene(task: TaskDefinition, rng: np.random.Generator) -> np.ndarray:
    """A start scene drawn from the task's distribution with every distractor displaced by
    :data:`DISTRACTOR_SCENE_SHIFT`, kept on the table. Shape (n_objects, 3), metres."""
    positions = task.sample_scene(rng)
    extent = np.asarray(task.table_extent) - 0.05
    for name in task.distractors:
        index = task.index(name)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        distance = rng.uniform(*DISTRACTOR_SCENE_SHIFT)
        xy = positions[index, :2] + distance * np.array([math.cos(angle), math.sin(angle)])
        positions[index, :2] = np.clip(xy, -extent, extent)
    return positions


def make_scenes(task: TaskDefinition, seed: int, n_scenes: int = N_SCENES, protocol: str = "random") -> list[Scene]:
    """``n_scenes`` new scenes, reproducible from ``seed`` (a participant's seed gives its own scenes),
    with the perturbed runs' disturbances of ``protocol`` (:data:`PROTOCOLS`). Both protocols give the
    same scenes (the disturbances are drawn from a random stream of their own)."""
    if n_scenes < 1:
        raise ConfigError(f"the number of scenes must be >= 1, got {n_scenes}")
    if protocol not in PROTOCOLS:
        raise ConfigError(f"unknown disturbance protocol {protocol!r}; expected one of {', '.join(PROTOCOLS)}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), task.seed_key, 11]))
    disturbances = np.random.default_rng(np.random.SeedSequence([int(seed), task.seed_key, 13]))
    scenes = []
    for index in range(n_scenes):
        kind, trigger = PERTURBATIONS[index % len(PERTURBATIONS)]
        scene = Scene(index, int(rng.integers(2**31)), new_scene(task, rng), kind, trigger)
        if protocol == "random":
            scene = replace(scene, disturbance=draw_disturbance(task, disturbances))
        scenes.append(scene)
    return scenes


def scene_world(task: TaskDefinition, scene: Scene, noise: float = NOISE,
                occlusion_rate: float = OCCLUSION_RATE) -> World:
    """The world of ``scene``: nominal robot skills, noisy and briefly occluded markers."""
    return World(task, seed=scene.seed, noise=noise, positions=scene.positions, occlusion_rate=occlusion_rate)


def run_scene(tree: Node, task: TaskDefinition, scene: Scene, perturbed: bool = False, engine: str = "py_trees",
              tick_hz: float = 10.0, noise: float = NOISE, occlusion_rate: float = OCCLUSION_RATE,
              see: Callable[[World], None] | None = None) -> ExecutionResult:
    """Run ``tree`` in ``scene`` (see the module doc), undisturbed or with the scene's perturbation.

    Args:
        tree: the learned tree.
        task: its task.
        scene: from :func:`make_scenes`.
        perturbed: apply ``scene.disturbance`` (``random`` protocol), else ``scene.perturbation`` on
            ``scene.trigger``.
        engine: ``py_trees`` or ``btcpp`` (the tree exported to BT.CPP v4 XML and run by BehaviorTree.CPP).
        tick_hz: tick rate, Hz.
        noise, occlusion_rate: sensing, see :func:`scene_world`.
        see: called with the scene's world before the run, to change how the tree senses it (e.g. replace
            ``world.features`` by what a camera and perception make of ``world.positions``); None = the
            world's own features.
    """
    if engine not in ENGINES:
        raise ConfigError(f"unknown engine {engine!r}; expected one of {', '.join(ENGINES)}")
    world = scene_world(task, scene, noise, occlusion_rate)
    if see is not None:
        see(world)
    kwargs = dict(tick_hz=tick_hz, success_rule="tree")
    if perturbed and scene.disturbance is not None:
        kwargs.update(disturbance=scene.disturbance)
    elif perturbed:
        kwargs.update(perturb_kind=scene.perturbation, perturb_on=scene.trigger)
    return run_simulated(tree, world, engine=engine, **kwargs)
