"""The world simulator: skills, physics, features, perturbations (trees run in it: test_harness.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.tasks import get_task
from bt_learner_ros.simulation.world import World


def _run_skill(world: World, action: str, limit: float = 10.0, dt: float = 0.05) -> SkillState:
    world.start(action)
    while world.poll(action) is SkillState.RUNNING and world.time < limit:
        world.step(dt)
    return world.poll(action)


def test_features_are_the_layouts_of_the_positions() -> None:
    task = get_task("trash")
    world = World(task, seed=2)
    assert world.feature_names == task.feature_names
    np.testing.assert_allclose(world.features(), task.layout.compute(world.positions))
    assert world.feature("d_hand_trash") == pytest.approx(np.linalg.norm(world.positions[2] - world.positions[0]))
    assert math.isnan(world.feature("d_hand_nothing"))
    noisy = World(task, seed=2, noise=0.003)
    assert 0 < np.abs(noisy.features() - world.features()).max() < 0.03


def test_same_seed_same_scene() -> None:
    task = get_task("stacking")
    np.testing.assert_array_equal(World(task, seed=5).positions, World(task, seed=5).positions)
    assert not np.array_equal(World(task, seed=5).positions, World(task, seed=6).positions)
    with pytest.raises(ConfigError, match="expected shape"):
        World(task, positions=np.zeros((3, 3)))


def test_trash_skills_pick_carry_and_drop_into_the_trashcan() -> None:
    world = World(get_task("trash"), seed=0)
    assert _run_skill(world, "Move-to-Trash") is SkillState.SUCCEEDED
    assert world.feature("d_hand_trash") == pytest.approx(0.085, abs=1e-3)
    assert world.feature("dz_hand_trash") == pytest.approx(-0.085, abs=1e-3)
    assert _run_skill(world, "Grasp-Trash") is SkillState.SUCCEEDED
    assert world.held == world.task.index("trash")
    assert world.feature("d_hand_trash") == pytest.approx(0.04, abs=1e-3)
    assert _run_skill(world, "Move-to-Trashcan") is SkillState.SUCCEEDED
    assert world.feature("d_hand_trash") == pytest.approx(0.04, abs=1e-3)  # it came along
    assert world.feature("d_trash_trashcan") == pytest.approx(0.31, abs=1e-3)
    assert not world.goal_reached()
    assert _run_skill(world, "Drop-Trash") is SkillState.SUCCEEDED
    assert world.held is None
    assert world.feature("dz_trash_trashcan") == pytest.approx(-0.03, abs=1e-3)  # on the trashcan's bottom
    assert world.goal_reached()


def test_skills_that_cannot_succeed_fail_at_start() -> None:
    world = World(get_task("trash"), seed=0)
    world.start("Grasp-Trash")  # the hand is at rest, far from the trash
    assert world.poll("Grasp-Trash") is SkillState.FAILED
    world.start("Move-to-Trashcan")  # nothing held
    assert world.poll("Move-to-Trashcan") is SkillState.FAILED
    world.start("Drop-Trash")
    assert world.poll("Drop-Trash") is SkillState.FAILED
    world.start("Fly-Away")
    assert world.poll("Fly-Away") is SkillState.FAILED
    assert world.poll("Never-Started") is SkillState.FAILED
    assert world.started == ["Grasp-Trash", "Move-to-Trashcan", "Drop-Trash", "Fly-Away"]


def test_cancel_stops_the_hand_and_a_reach_replans_when_its_object_moves() -> None:
    world = World(get_task("trash"), seed=0)
    world.start("Move-to-Trash")
    for _ in range(5):
        world.step(0.05)
    world.cancel("Move-to-Trash")
    stopped = world.positions[0].copy()
    world.step(0.5)
    np.testing.assert_array_equal(world.positions[0], stopped)
    assert world.poll("Move-to-Trash") is SkillState.FAILED
    world.start("Move-to-Trash")
    world.step(0.2)
    world.positions[2, :2] += [0.1, 0.05]  # someone moves the trash
    assert _run_skill(world, "Move-to-Trash") is SkillState.SUCCEEDED
    assert world.feature("d_hand_trash") == pytest.approx(0.085, abs=1e-3)


def test_a_released_cube_lands_on_the_cube_below() -> None:
    world = World(get_task("stacking"), seed=1)
    for action in ("Move-to-Cube2", "Grasp-Cube2", "Move-Cube2-to-Cube1", "Place-Cube2"):
        assert _run_skill(world, action) is SkillState.SUCCEEDED, action
    assert world.feature("dz_cube1_cube2") == pytest.approx(0.05, abs=1e-3)
    assert abs(world.feature("dx_cube1_cube2")) < 1e-3
    assert not world.goal_reached()


def test_perturbations_do_what_they_say() -> None:
    world = World(get_task("trash"), seed=0)
    assert "nothing done" in world.perturb("drop")
    with pytest.raises(ConfigError, match="unknown perturbation"):
        world.perturb("earthquake")
    for action in ("Move-to-Trash", "Grasp-Trash"):
        _run_skill(world, action)
    world.start("Move-to-Trashcan")
    world.step(0.3)
    assert "knocked out of the hand" in world.perturb()
    assert world.held is None and world.poll("Move-to-Trashcan") is SkillState.FAILED
    assert world.feature("dz_table_trash") == pytest.approx(0.03)
