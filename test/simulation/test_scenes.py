"""simulation/scenes.py and the execution protocol of run_simulated: new scenes, perturbation kinds, the
tree-SUCCESS rule, sensing, and the same outcome in py_trees and BehaviorTree.CPP."""

from __future__ import annotations

import numpy as np
import pytest
from hand_trees import lift_trash_tree, trash_tree

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.tree import Condition
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.scenes import (
    DISTRACTOR_SCENE_SHIFT,
    MOMENTS,
    PERTURBATIONS,
    Disturbance,
    draw_disturbance,
    make_scenes,
    new_scene,
    run_scene,
)
from bt_learner_ros.simulation.tasks import get_task, minimum_jerk, robot_duration
from bt_learner_ros.simulation.harness import run_simulated
from bt_learner_ros.simulation.world import CARRY_LIFT, World


def test_new_scenes_displace_every_distractor_and_are_reproducible() -> None:
    task = get_task("trash")
    assert task.distractors == ["mug", "box", "book", "lamp"]
    assert DISTRACTOR_SCENE_SHIFT == (0.03, 0.08)  # the protocol: each distractor 3-8 cm from where it stood
    nominal = task.nominal_positions()
    edge = np.asarray(task.table_extent) - 0.05  # kept 5 cm inside the table's edge
    # the start scene bumps a desk object by a normal of 1 mm per axis (the tasks' spread): 5 sigma on each
    # axis is 5 * sqrt(2) = 7 mm of the distance
    bump = 5 * np.sqrt(2) * 0.001
    clipped = 0
    for seed in range(20):
        positions = new_scene(task, np.random.default_rng(seed))
        for name in task.distractors:
            i = task.index(name)
            shift = np.linalg.norm(positions[i, :2] - nominal[i, :2])
            at_edge = bool(np.isclose(np.abs(positions[i, :2]), edge).any())
            # 3-8 cm away, or pushed back onto the table (then closer, never farther)
            assert 0.03 - bump <= shift <= 0.08 + bump or (at_edge and shift <= 0.08 + bump), (seed, name, shift)
            assert (np.abs(positions[i, :2]) <= edge + 1e-9).all(), (seed, name)
            assert positions[i, 2] == nominal[i, 2]  # still on the table
            clipped += at_edge
    assert 0 < clipped < 20  # the lamp stands near a corner: sometimes, not always, pushed back
    scenes = make_scenes(task, seed=7, n_scenes=5, protocol="fixed")
    again = make_scenes(task, seed=7, n_scenes=5)
    assert [s.seed for s in scenes] == [s.seed for s in again]  # both protocols: the same scenes
    np.testing.assert_array_equal(scenes[4].positions, again[4].positions)
    assert [s.perturbation for s in scenes] == [k for k, _ in PERTURBATIONS] + [PERTURBATIONS[0][0]]
    assert all(s.disturbance is None for s in scenes) and all(s.disturbance is not None for s in again)
    assert [s.disturbance for s in again] == [s.disturbance for s in make_scenes(task, seed=7, n_scenes=5)]
    assert not np.allclose(scenes[0].positions, make_scenes(task, seed=8, n_scenes=1)[0].positions)
    with pytest.raises(ConfigError, match="number of scenes"):
        make_scenes(task, 0, 0)


@pytest.mark.parametrize("protocol", ["fixed", "random"])
@pytest.mark.parametrize("index", [0, 1, 2, 3])
def test_a_correct_tree_does_the_task_in_new_scenes_in_both_engines(index: int, protocol: str) -> None:
    task = get_task("trash")
    scene = make_scenes(task, seed=11, n_scenes=4, protocol=protocol)[index]
    kind = scene.disturbance.kind if scene.disturbance is not None else scene.perturbation
    for perturbed in (False, True):
        ours = run_scene(trash_tree(), task, scene, perturbed)
        btcpp = run_scene(trash_tree(), task, scene, perturbed, engine="btcpp")
        assert ours.success and btcpp.success, (scene.label, ours.reason, btcpp.reason)
        if perturbed:
            assert ours.perturbation.startswith(kind) and "nothing done" not in ours.perturbation


@pytest.mark.parametrize("index", [0, 1, 2, 3])
def test_a_correct_lift_style_tree_does_the_task_in_new_scenes_disturbed_at_random(index: int) -> None:
    task = get_task("trash", "lift")
    scene = make_scenes(task, seed=5, n_scenes=4)[index]
    for perturbed in (False, True):
        for engine in ("py_trees", "btcpp"):
            run = run_scene(lift_trash_tree(), task, scene, perturbed, engine=engine)
            assert run.success, (scene.label, engine, run.reason)


def test_success_needs_the_tree_to_return_success_with_the_goal_holding() -> None:
    task = get_task("trash")
    world = World(task, seed=0)
    always = Condition("d_hand_trash", 0.0, 10.0)  # holds at once: the tree "succeeds" without doing anything
    result = run_simulated(always, world)
    assert not result.success and result.reason == "the tree returned SUCCESS but the goal does not hold"
    assert result.ticks == 1
    # the laxer rule only asks for the goal at some tick, whatever the tree returns
    laxer = run_simulated(always, World(task, seed=0), success_rule="goal", time_limit=3.0)
    assert not laxer.success and laxer.reason.startswith("stuck")
    with pytest.raises(ConfigError, match="unknown success rule"):
        run_simulated(always, World(task, seed=0), success_rule="maybe")
    with pytest.raises(ConfigError, match="unknown perturbation trigger"):
        run_simulated(always, World(task, seed=0), perturb_on="noon")


def test_target_and_distractor_perturbations_shift_what_they_name() -> None:
    task = get_task("trash")
    world = World(task, seed=4)
    can, before = task.index("trashcan"), world.positions.copy()
    assert world.perturb("target").startswith("target: trashcan shifted")
    assert 0.039 <= np.linalg.norm(world.positions[can, :2] - before[can, :2]) <= 0.081
    moved = world.perturb("distractor")
    name = moved.split()[1].rstrip(",")
    assert name in task.distractors
    assert np.linalg.norm(world.positions[task.index(name)] - before[task.index(name)]) >= 0.049
    # with the trash in the can the goal holds: nothing is a target any more
    world.positions[task.index("trash")] = world.positions[can] + [0.0, 0.0, 0.03]
    assert world.perturb("target") == "target: no target, nothing done"
    # stacking, cube3 carried to cube2, which rests on cube1: the stack moves as one
    stacking = get_task("stacking")
    world = World(stacking, seed=0)
    c1, c2, c3 = (stacking.index(c) for c in ("cube1", "cube2", "cube3"))
    world.positions[c2] = world.positions[c1] + [0.0, 0.0, 0.05]
    world.held = c3
    offset = world.positions[c2] - world.positions[c1]
    assert world.perturb("target").startswith("target: cube1, cube2 shifted")
    np.testing.assert_allclose(world.positions[c2] - world.positions[c1], offset)


def test_occluded_markers_keep_their_last_position_and_noise_is_added() -> None:
    task = get_task("trash")
    exact = World(task, seed=1)
    noisy = World(task, seed=1, noise=0.002)
    assert 0 < abs(noisy.feature("d_hand_trash") - exact.feature("d_hand_trash")) < 0.02
    occluded = World(task, seed=1, occlusion_rate=1000.0)  # every marker occluded at once after the first step
    occluded.feature("d_hand_trash")
    occluded.step(0.05)
    seen = occluded.feature("dx_hand_trash")
    occluded.positions[0, 0] += 0.1  # the hand moves while its marker is hidden
    occluded._features = None
    assert occluded.feature("dx_hand_trash") == pytest.approx(seen)


def test_a_default_learned_trash_tree_does_the_task_in_new_scenes() -> None:
    """Regression (fixed seeds): the default learner on one simulated participant's three demonstrations
    succeeds in at least 9 of 10 new scenes, undisturbed."""
    task = get_task("trash")
    demos = [simulate_demonstration(task, 2, d, seed=0) for d in range(3)]  # participant p03
    result = learn(demos, LearnConfig(jitter_copies=task.jitter_copies, jitter_sigma=task.jitter_sigma))
    assert result.built, result.reason
    assert not {"mug", "box", "book", "lamp"} & set(result.task_objects)
    successes = [run_scene(result.tree, task, scene).success for scene in make_scenes(task, seed=3, n_scenes=10)]
    # The target for trash is exec >= 0.95 in new scenes: a learner at 0.95 succeeds in at least 9 of
    # 10 scenes with probability 0.95^10 + 10 * 0.95^9 * 0.05 = 0.91; one at 0.80, with probability 0.38.
    assert sum(successes) >= 9, successes


def _carry_to(world: World, action: str, moment: float, steps: int = 10) -> np.ndarray:
    """Start ``action`` (a reach or carry of ``world``) and step it, ``steps`` steps over its planned
    duration, until a disturbance at ``moment`` is due; returns the hand's planned (start, end)."""
    disturbance = Disturbance("drop", action, moment)
    start = world.positions[0].copy()
    spec = world.task.action(action)
    obj = world.task.index(spec.target or spec.obj)
    end = world.positions[obj] + [0.0, 0.0, spec.height]
    if spec.kind == "carry":
        end = end - (world.positions[world.held] - world.positions[0])
    dt = robot_duration(float(np.linalg.norm(end - start))) / steps
    world.start(action)
    while not disturbance.due(world):
        world.step(dt)
    return np.stack([start, end])


def test_a_knock_during_a_carry_comes_at_its_moment_and_the_object_lands_on_the_table() -> None:
    task = get_task("trash")
    world = World(task, seed=0)
    for action in ("Move-to-Trash", "Grasp-Trash"):
        world.start(action)
        while world.poll(action) is SkillState.RUNNING:
            world.step(0.05)
    start, end = _carry_to(world, "Move-to-Trashcan", 0.5)
    # half-way in time: minimum jerk is half-way in space, and the arc at its peak, CARRY_LIFT higher
    assert world.progress("Move-to-Trashcan") == pytest.approx(0.5)
    np.testing.assert_allclose(world.positions[0], (start + end) / 2 + [0.0, 0.0, CARRY_LIFT], atol=1e-9)
    knock = Disturbance("drop", "Move-to-Trashcan", 0.5)
    text = knock.apply(world)
    assert text.startswith("drop: trash knocked out of the hand") and text.endswith(
        "(drop during Move-to-Trashcan at 50%)")
    trash = world.positions[task.index("trash")]
    x0, x1, y0, y1 = task.start_regions["trash"]
    assert world.held is None and x0 <= trash[0] <= x1 and y0 <= trash[1] <= y1 and trash[2] == 0.03
    assert world.poll("Move-to-Trashcan") is SkillState.FAILED  # the carry lost its object


def test_an_object_moved_during_its_reach_is_reached_where_it_lies_now() -> None:
    task = get_task("stacking", "lift")
    world = World(task, seed=3)
    start, end = _carry_to(world, "Move-to-Cube3", 0.3)
    assert world.progress("Move-to-Cube3") == pytest.approx(0.3)
    expected = start + (end - start) * minimum_jerk(0.3)
    expected[2] += 0.03 * 4 * minimum_jerk(0.3) * (1 - minimum_jerk(0.3))  # the reach's arc
    np.testing.assert_allclose(world.positions[0], expected, atol=1e-9)
    cube3 = task.index("cube3")
    before = world.positions[cube3].copy()
    assert "cube3 moved" in Disturbance("move", "Move-to-Cube3", 0.3, "cube3").apply(world)
    assert not np.allclose(world.positions[cube3], before) and world.positions[cube3, 2] == 0.025
    while world.poll("Move-to-Cube3") is SkillState.RUNNING:
        world.step(0.05)
    assert world.poll("Move-to-Cube3") is SkillState.SUCCEEDED  # re-planned toward the new spot
    np.testing.assert_allclose(world.positions[0], world.positions[cube3] + [0.0, 0.0, 0.04], atol=1e-9)


def test_an_object_taken_back_out_after_its_release_and_a_target_moved_during_a_carry() -> None:
    task = get_task("trash")
    after = Disturbance("move", "Drop-Trash", 1.0, "trash")
    result = run_simulated(trash_tree(), World(task, seed=2), disturbance=after)
    assert result.success, result.reason
    assert result.perturbation.startswith("move: trash moved") and result.perturbation.endswith(
        "(move after Drop-Trash)")
    assert result.actions.count("Drop-Trash") == 2 and result.actions.count("Move-to-Trash") >= 2
    world = World(task, seed=2)
    assert not after.due(world)
    world.start("Drop-Trash")  # nothing held: fails at once, so it has not succeeded
    assert not after.due(world)
    moved = run_simulated(trash_tree(), World(task, seed=2), disturbance=Disturbance("target", "Move-to-Trashcan",
                                                                                      0.6))
    assert moved.success and moved.perturbation.startswith("target: trashcan shifted"), moved.reason


def test_random_disturbances_cover_every_kind_with_actions_of_its_kind() -> None:
    task = get_task("stacking")
    rng = np.random.default_rng(0)
    drawn = [draw_disturbance(task, rng) for _ in range(200)]
    kinds = {(d.kind, d.after) for d in drawn}
    assert kinds == {("drop", False), ("move", False), ("move", True), ("target", False)}
    for d in drawn:
        spec = task.action(d.action)
        allowed = {("drop", False): {"carry"}, ("target", False): {"carry"}, ("move", False): {"reach"},
                   ("move", True): {"drop", "place"}}[(d.kind, d.after)]
        assert spec.kind in allowed
        assert d.after or MOMENTS[0] <= d.moment <= MOMENTS[1]
        assert d.obj == (spec.obj if d.kind == "move" else "")
    assert {d.action for d in drawn if d.kind == "drop"} == {"Move-Cube2-to-Cube1", "Move-Cube3-to-Cube2"}
    with pytest.raises(ConfigError, match="unknown disturbance protocol 'chaos'"):
        make_scenes(task, 0, 2, protocol="chaos")
