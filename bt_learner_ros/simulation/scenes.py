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
  perception node does;
- **success** = the tree's root returns SUCCESS and the world's goal holds at that moment, within the
  time limit (``success_rule="tree"`` of :func:`~.harness.run_simulated`);
- **perturbations**, one per perturbed run, cycling through :data:`PERTURBATIONS`: the carried object
  knocked out of the hand, the target moved while the object is carried to it, a distractor moved
  mid-task, and the placed object moved away after it was placed;
- **both engines**: :func:`run_scene` runs a tree in py_trees (the executor node's library) or in
  BehaviorTree.CPP (``behaviortreepy``, the exported XML as a BT.CPP user loads it), with the same world
  (the adapters: :mod:`bt_learner_ros.bt.engines`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bt_learner_ros.bt.engines import ENGINES
from bt_learner_ros.bt.tree import Node
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.harness import ExecutionResult, run_simulated
from bt_learner_ros.simulation.tasks import TaskDefinition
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
"""(kind, trigger) of :meth:`~.world.World.perturb` / :func:`~.harness.run_simulated`, cycled over the scenes."""


@dataclass(frozen=True)
class Scene:
    """One execution scene.

    Attributes:
        index: its number among a participant's scenes.
        seed: the world's seed (noise, occlusions, perturbation spots).
        positions: the start scene, shape (n_objects, 3), metres.
        perturbation: the kind of the perturbed run's perturbation.
        trigger: when it happens (``carry`` or ``placed``).
    """

    index: int
    seed: int
    positions: np.ndarray = field(compare=False, repr=False)
    perturbation: str = "drop"
    trigger: str = "carry"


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


def make_scenes(task: TaskDefinition, seed: int, n_scenes: int = N_SCENES) -> list[Scene]:
    """``n_scenes`` new scenes, reproducible from ``seed`` (a participant's seed gives its own scenes)."""
    if n_scenes < 1:
        raise ConfigError(f"the number of scenes must be >= 1, got {n_scenes}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), task.seed_key, 11]))
    scenes = []
    for index in range(n_scenes):
        kind, trigger = PERTURBATIONS[index % len(PERTURBATIONS)]
        scenes.append(Scene(index, int(rng.integers(2**31)), new_scene(task, rng), kind, trigger))
    return scenes


def scene_world(task: TaskDefinition, scene: Scene, noise: float = NOISE,
                occlusion_rate: float = OCCLUSION_RATE) -> World:
    """The world of ``scene``: nominal robot skills, noisy and briefly occluded markers."""
    return World(task, seed=scene.seed, noise=noise, positions=scene.positions, occlusion_rate=occlusion_rate)


def run_scene(tree: Node, task: TaskDefinition, scene: Scene, perturbed: bool = False, engine: str = "py_trees",
              tick_hz: float = 10.0, noise: float = NOISE, occlusion_rate: float = OCCLUSION_RATE) -> ExecutionResult:
    """Run ``tree`` in ``scene`` (see the module doc), undisturbed or with the scene's perturbation.

    Args:
        tree: the learned tree.
        task: its task.
        scene: from :func:`make_scenes`.
        perturbed: apply ``scene.perturbation`` on ``scene.trigger``.
        engine: ``py_trees`` or ``btcpp`` (the tree exported to BT.CPP v4 XML and run by BehaviorTree.CPP).
        tick_hz: tick rate, Hz.
        noise, occlusion_rate: sensing, see :func:`scene_world`.
    """
    if engine not in ENGINES:
        raise ConfigError(f"unknown engine {engine!r}; expected one of {', '.join(ENGINES)}")
    world = scene_world(task, scene, noise, occlusion_rate)
    kwargs = dict(tick_hz=tick_hz, success_rule="tree")
    if perturbed:
        kwargs.update(perturb_kind=scene.perturbation, perturb_on=scene.trigger)
    return run_simulated(tree, world, engine=engine, **kwargs)
