"""The world simulator: skills, physics, features, perturbations, and trees run to (or not to) the goal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import lift_trash_tree, stacking_tree, trash_tree

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.executor import TreeExecutor
from bt_learner_ros.bt.tree import Action, Condition, Control, Node
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.tasks import (
    GRASP_HEIGHT,
    GRASP_HEIGHT_TOLERANCE,
    GRASP_LIFT,
    PREGRASP_HEIGHT,
    ROBOT_MIN_DURATION,
    get_task,
    robot_duration,
)
from bt_learner_ros.simulation.world import LIVELOCK_STARTS, STUCK_SECONDS, LivelockDetector, World, run_simulated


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


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_correct_trash_tree_reaches_the_goal(correct_trash_tree: Node, seed: int) -> None:
    result = run_simulated(correct_trash_tree, World(get_task("trash"), seed=seed))
    assert result.success, result.reason
    assert result.actions[:4] == ["Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan", "Drop-Trash"]
    assert result.time < 10.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_correct_stacking_tree_reaches_the_goal(correct_stacking_tree: Node, seed: int) -> None:
    result = run_simulated(correct_stacking_tree, World(get_task("stacking"), seed=seed))
    assert result.success, result.reason
    assert result.actions == get_task("stacking").action_names


def test_broken_trees_do_not_reach_the_goal() -> None:
    no_grasp = run_simulated(trash_tree(with_grasp=False), World(get_task("trash"), seed=0))
    assert not no_grasp.success
    assert "Grasp-Trash" not in no_grasp.actions and "Move-to-Trashcan" in no_grasp.actions
    wrong_order = run_simulated(stacking_tree(order_ok=False), World(get_task("stacking"), seed=0), time_limit=20)
    assert not wrong_order.success


@pytest.mark.parametrize("kind, at", [("drop", 2.5), ("move", 1.0), ("default", 100.0)])
def test_a_reactive_tree_recovers_from_a_perturbation(correct_trash_tree: Node, kind: str, at: float) -> None:
    result = run_simulated(correct_trash_tree, World(get_task("trash"), seed=0), perturb_at=at, perturb_kind=kind)
    assert result.perturbation and "nothing done" not in result.perturbation
    assert result.success, (result.reason, result.perturbation)
    assert result.actions.count("Move-to-Trash") >= 2  # it went back for the trash


def test_stacking_recovers_when_the_stack_is_knocked_over(correct_stacking_tree: Node) -> None:
    result = run_simulated(correct_stacking_tree, World(get_task("stacking"), seed=1), perturb_at=3.0)
    assert "cube2 moved" in result.perturbation
    assert result.success, result.reason
    assert result.actions.count("Place-Cube2") == 2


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


def test_run_simulated_rejects_bad_arguments(correct_trash_tree: Node) -> None:
    with pytest.raises(ConfigError):
        run_simulated(correct_trash_tree, World(get_task("trash")), tick_hz=0)
    with pytest.raises(ConfigError):
        run_simulated(correct_trash_tree, World(get_task("trash")), perturb_at=1.0, perturb_kind="nope")


def test_a_run_is_stuck_only_after_a_second_of_idle_ticks() -> None:
    # A tree that never acts: its condition fails and nothing can change it. One idle tick is not enough
    # to call it stuck (a tree with memory nodes may fail for one tick and go on at the next); a second is.
    never = Control("ReactiveSequence", [Condition("d_trash_trashcan", 5.0, 6.0), Action("Drop-Trash")])
    result = run_simulated(never, World(get_task("trash"), seed=0), tick_hz=10.0)
    assert not result.success and result.reason.startswith("stuck: the tree returns FAILURE")
    assert result.time == pytest.approx(STUCK_SECONDS, abs=0.11) and result.actions == []


def test_lift_style_reach_ends_at_the_grasp_pose_and_the_grasp_closes_and_lifts() -> None:
    task = get_task("trash", "lift")
    trash = task.index("trash")
    world = World(task, seed=0)
    assert _run_skill(world, "Move-to-Trash") is SkillState.SUCCEEDED
    assert world.feature("dz_hand_trash") == pytest.approx(-GRASP_HEIGHT, abs=1e-3)  # at the grasp pose
    assert world.feature("d_hand_trash") == pytest.approx(GRASP_HEIGHT, abs=1e-3)
    lying = world.positions[trash].copy()
    offset = world.positions[trash] - world.positions[0]
    assert _run_skill(world, "Grasp-Trash") is SkillState.SUCCEEDED
    assert world.held == trash
    np.testing.assert_allclose(world.positions[trash] - world.positions[0], offset, atol=1e-12)  # offset kept
    np.testing.assert_allclose(world.positions[trash] - lying, [0.0, 0.0, GRASP_LIFT], atol=1e-12)  # lifted
    assert world.feature("dz_table_trash") == pytest.approx(0.03 + GRASP_LIFT, abs=1e-9)
    assert not world.carrying()  # a grasp is not yet a carry
    assert _run_skill(world, "Move-to-Trashcan") is SkillState.SUCCEEDED
    assert world.feature("d_trash_trashcan") == pytest.approx(0.31, abs=1e-3)
    assert _run_skill(world, "Drop-Trash") is SkillState.SUCCEEDED
    assert world.goal_reached()


def test_lift_style_grasp_fails_from_the_pre_grasp_pose_and_succeeds_at_the_grasp_pose() -> None:
    lift, descend = get_task("trash", "lift"), get_task("trash")
    trash = lift.index("trash")
    for height, ok in ((PREGRASP_HEIGHT, False), (GRASP_HEIGHT + GRASP_HEIGHT_TOLERANCE + 0.002, False),
                       (GRASP_HEIGHT + GRASP_HEIGHT_TOLERANCE - 0.002, True), (GRASP_HEIGHT, True)):
        world = World(lift, seed=0)
        world.positions[0] = world.positions[trash] + [0.0, 0.0, height]
        world.start("Grasp-Trash")
        assert world.poll("Grasp-Trash") is (SkillState.RUNNING if ok else SkillState.FAILED), height
    # the descend style grasps from its pre-grasp pose (and descends to the grasp height)
    world = World(descend, seed=0)
    world.positions[0] = world.positions[trash] + [0.0, 0.0, PREGRASP_HEIGHT]
    assert _run_skill(world, "Grasp-Trash") is SkillState.SUCCEEDED
    assert world.feature("d_hand_trash") == pytest.approx(GRASP_HEIGHT, abs=1e-9)
    assert world.feature("dz_table_trash") == pytest.approx(0.03, abs=1e-9)  # nothing lifted


@pytest.mark.parametrize("seed", [0, 1])
def test_a_correct_lift_style_tree_reaches_the_goal_and_the_descend_tree_does_not(correct_trash_tree: Node,
                                                                                  seed: int) -> None:
    result = run_simulated(lift_trash_tree(), World(get_task("trash", "lift"), seed=seed))
    assert result.success, result.reason
    assert result.actions[:4] == ["Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan", "Drop-Trash"]
    # the descend style's tree takes "hand within 5 cm" for "held": in this style the reach already ends
    # there, so the tree skips the grasp and the carry fails (the "goes from reach straight to carry")
    wrong = run_simulated(correct_trash_tree, World(get_task("trash", "lift"), seed=seed), time_limit=15.0)
    assert not wrong.success and "Grasp-Trash" not in wrong.actions and "Move-to-Trashcan" in wrong.actions


def test_a_tree_that_loops_reach_carry_ends_as_a_livelock_within_the_bound() -> None:
    """A tree that never grasps: the reach succeeds, the carry fails at once (nothing held), the memory
    sequence starts over. The run ends as a livelock after LIVELOCK_STARTS starts of one action, each
    cycle a reach of ROBOT_MIN_DURATION with the hand already there, plus a tick."""
    loop = Control("Sequence", [Action("Move-to-Trash"), Action("Move-to-Trashcan")])
    result = run_simulated(loop, World(get_task("trash"), seed=0))
    assert not result.success and result.livelock
    assert result.reason.startswith(f"livelock: Move-to-Trash started {LIVELOCK_STARTS} times without SUCCESS")
    assert "Move-to-Trash -> Move-to-Trashcan -> " in result.reason and result.reason.endswith("-> ...)")
    assert result.actions.count("Move-to-Trash") == LIVELOCK_STARTS
    first = robot_duration(float(np.linalg.norm(World(get_task("trash"), seed=0).positions[0]
                                                - World(get_task("trash"), seed=0).positions[2]
                                                - [0.0, 0.0, PREGRASP_HEIGHT])))
    cycle = ROBOT_MIN_DURATION + 0.2  # the reach, the tick its success is seen, the tick the carry fails
    assert result.time <= first + (LIVELOCK_STARTS - 1) * cycle + 0.5


def test_the_detector_counts_every_start_and_forgets_them_at_root_success() -> None:
    detector = LivelockDetector(3)
    assert detector.observe(["Reach", "Carry"], "FAILURE") == ""
    assert detector.observe(["Reach"], "RUNNING") == ""
    assert detector.observe(["Carry"], "SUCCESS") == ""  # the root succeeded: the count starts over
    assert detector.observe(["Reach", "Carry", "Reach", "Carry"], "FAILURE") == ""
    assert detector.observe(["Reach"], "FAILURE") == (
        "livelock: Reach started 3 times without SUCCESS (Carry -> Reach -> Carry -> ...)")
    with pytest.raises(ConfigError, match="livelock bound must be >= 1 start, got 0"):
        LivelockDetector(0)


def test_a_tree_that_skips_the_grasp_is_a_livelock_and_the_executor_reports_it_blocked(correct_trash_tree: Node
                                                                                      ) -> None:
    """The descend style's tree in the lift style's world takes the hand at the object for "held": it
    goes from reach straight to carry, which fails at once, again and again. The harness ends the run
    as a livelock; the executor node's TreeExecutor, ticked against the same world, says it is blocked
    within a few seconds."""
    result = run_simulated(correct_trash_tree, World(get_task("trash", "lift"), seed=0))
    assert result.livelock and "Move-to-Trashcan started" in result.reason and "Grasp-Trash" not in result.actions
    world = World(get_task("trash", "lift"), seed=0)
    executor = TreeExecutor(world, clock=lambda: world.time)
    executor.set_tree(correct_trash_tree)
    while world.time < 20.0:
        executor.features.update(dict(zip(world.feature_names, world.features())), world.time)
        report = executor.tick(world.time)
        if report.stuck_reason:
            break
        world.step(0.1)
    assert report.stuck_reason and report.blocked.startswith("blocked: "), report
    assert world.time <= executor.stuck_timeout_s + 3.0  # the reach, then the stuck timeout
