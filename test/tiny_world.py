"""A tiny pick-and-place world for tests: demonstrations to learn from, and a world to tick trees in.

One hand, one cube, a target platform (top at z = 0.05 m, at x = 0.4 m) and a lamp that wanders at
random (a distractor). The task, as demonstrated: Reach the cube (the hand grasps it as soon as it is
within 1 cm), Lift it to z = 0.10 m, Carry it over the target, Place it on the platform (z = 0.05 m),
Release it (the hand rises 0.10 m above the cube). Place lowers the cube, so it invalidates its own
pre-condition "cube at lift height" -- the trap of the task.

Features (metres): ``d_hand_cube``, ``dz_table_cube`` (cube height), ``dx_cube_target``,
``d_hand_lamp``, ``dz_table_lamp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.data.dataset import Demonstration

FEATURES = ["d_hand_cube", "dz_table_cube", "dx_cube_target", "d_hand_lamp", "dz_table_lamp"]
ACTIONS = ["Reach", "Lift", "Carry", "Place", "Release"]
TARGET_X = 0.4
LIFT_Z = 0.10
PLATFORM_Z = 0.05
RELEASE_RISE = 0.10
GRASP_DISTANCE = 0.01


@dataclass
class PickPlaceWorld:
    """The world state and the skills that change it, one step per :meth:`step`.

    Implements the :class:`bt_learner_ros.bt.behaviours.SkillRunner` protocol; ``starts`` counts how often
    each skill was started.
    """

    hand_x: float = -0.2
    hand_z: float = 0.2
    cube_x: float = 0.0
    cube_z: float = 0.0
    lamp_x: float = 0.3
    lamp_z: float = 0.3
    holding: bool = False
    speed: float = 0.02
    running: str | None = None
    done: bool = False
    starts: dict[str, int] = field(default_factory=dict)
    history: list[str] = field(default_factory=list)

    # -- features ---------------------------------------------------------------------------
    def features(self) -> dict[str, float]:
        return {
            "d_hand_cube": math.hypot(self.hand_x - self.cube_x, self.hand_z - self.cube_z),
            "dz_table_cube": self.cube_z,
            "dx_cube_target": TARGET_X - self.cube_x,
            "d_hand_lamp": math.hypot(self.hand_x - self.lamp_x, self.hand_z - self.lamp_z),
            "dz_table_lamp": self.lamp_z,
        }

    def feature(self, name: str) -> float:
        return self.features()[name]

    # -- skills (SkillRunner protocol) ----------------------------------------------------------
    def start(self, action: str) -> None:
        self.running, self.done = action, False
        self.starts[action] = self.starts.get(action, 0) + 1
        self.history.append(action)

    def poll(self, action: str) -> SkillState:
        if self.running != action:
            return SkillState.FAILED
        return SkillState.SUCCEEDED if self.done else SkillState.RUNNING

    def cancel(self, action: str) -> None:
        if self.running == action:
            self.running = None

    # -- dynamics ----------------------------------------------------------------------------
    def _move_hand(self, x: float, z: float, speed: float) -> bool:
        dx, dz = x - self.hand_x, z - self.hand_z
        distance = math.hypot(dx, dz)
        if distance <= speed:
            self.hand_x, self.hand_z = x, z
        else:
            self.hand_x += dx / distance * speed
            self.hand_z += dz / distance * speed
        if self.holding:
            self.cube_x, self.cube_z = self.hand_x, self.hand_z
        return distance <= speed

    def step_skill(self, action: str, speed: float) -> bool:
        """Advance ``action`` by one step; True when it has completed."""
        if action == "Reach":
            arrived = self._move_hand(self.cube_x, self.cube_z, speed)
            if math.hypot(self.hand_x - self.cube_x, self.hand_z - self.cube_z) < GRASP_DISTANCE:
                self.holding = True  # the hand closes as soon as the cube is within reach
            return arrived
        if action == "Carry":
            return self._move_hand(TARGET_X, self.hand_z, speed)
        if action == "Lift":
            return self._move_hand(self.hand_x, LIFT_Z, speed)
        if action == "Place":
            return self._move_hand(self.hand_x, PLATFORM_Z, speed)
        if action == "Release":
            self.holding = False
            return self._move_hand(self.hand_x, self.cube_z + RELEASE_RISE, speed)
        raise ValueError(action)

    def step(self) -> None:
        """One time step: the running skill advances."""
        if self.running is not None and not self.done:
            self.done = self.step_skill(self.running, self.speed)

    def goal_reached(self) -> bool:
        f = self.features()
        return abs(f["dx_cube_target"]) < 0.01 and abs(f["dz_table_cube"] - PLATFORM_Z) < 0.01 and not self.holding


def demonstrate(rng: np.random.Generator, name: str = "demo", participant: str = "p01", noise: float = 0.001,
                rate: float = 30.0) -> Demonstration:
    """One demonstration with random initial positions and a random pace per action."""
    world = PickPlaceWorld(hand_x=rng.uniform(-0.5, 0.3), hand_z=rng.uniform(0.1, 0.5),
                           cube_x=rng.uniform(-0.1, 0.1), lamp_x=rng.uniform(-0.3, 0.3), lamp_z=rng.uniform(0.2, 0.4))
    rows: list[list[float]] = []
    labels: list[str] = []

    def record(label: str) -> None:
        world.lamp_x += rng.normal(0, 0.01)
        world.lamp_z += rng.normal(0, 0.01)
        f = world.features()
        rows.append([f[n] + rng.normal(0, noise) for n in FEATURES])
        labels.append(label)

    for _ in range(3):
        record("")
    for action in ACTIONS:
        speed = rng.uniform(0.008, 0.016)
        for _ in range(int(rng.integers(6, 10))):  # a pause at the start of the action
            record(action)
        while not world.step_skill(action, speed):
            record(action)
        for _ in range(int(rng.integers(6, 10))):  # and at its end
            record(action)
    for _ in range(2):
        record("")
    t = np.arange(len(rows)) / rate
    return Demonstration(participant, name, t, np.array(labels, dtype=object), list(FEATURES), np.array(rows))


def demonstrations(n: int = 6, seed: int = 0) -> list[Demonstration]:
    rng = np.random.default_rng(seed)
    return [demonstrate(rng, f"demo{i}") for i in range(n)]


def tick_until(root, world: PickPlaceWorld, max_ticks: int = 2000) -> int:
    """Tick a py_trees root and step the world until the goal holds and the tree succeeded.

    Returns the number of ticks used (``max_ticks`` when the goal was never reached).
    """
    import py_trees

    for tick in range(1, max_ticks + 1):
        root.tick_once()
        if root.status == py_trees.common.Status.SUCCESS and world.goal_reached():
            return tick
        world.step()
    return max_ticks
