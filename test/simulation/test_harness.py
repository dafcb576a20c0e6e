"""The execution harness: trees run in the simulated world to (or not to) the goal, in both engines."""

from __future__ import annotations

import pytest
from conftest import stacking_tree, trash_tree

from bt_learner_ros.bt.tree import Action, Condition, Control, Node
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.harness import MAX_STARTS, STUCK_SECONDS, run_simulated
from bt_learner_ros.simulation.tasks import get_task
from bt_learner_ros.simulation.world import World

ENGINES = ("py_trees", "btcpp")


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_correct_trash_tree_reaches_the_goal(correct_trash_tree: Node, seed: int, engine: str) -> None:
    result = run_simulated(correct_trash_tree, World(get_task("trash"), seed=seed), engine=engine)
    assert result.success, result.reason
    assert result.reason == "goal reached"
    assert result.actions[:4] == ["Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan", "Drop-Trash"]
    assert result.time < 10.0


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_correct_stacking_tree_reaches_the_goal(correct_stacking_tree: Node, seed: int, engine: str) -> None:
    result = run_simulated(correct_stacking_tree, World(get_task("stacking"), seed=seed), engine=engine)
    assert result.success, result.reason
    assert result.actions == get_task("stacking").action_names


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_both_engines_run_a_tree_alike(correct_stacking_tree: Node, seed: int) -> None:
    # the same tree, world, noise and perturbation: the same ticks, actions, time and outcome
    def run(engine: str):
        world = World(get_task("stacking"), seed=seed, noise=0.002, occlusion_rate=0.1)
        return run_simulated(correct_stacking_tree, world, perturb_kind="drop", perturb_on="carry", engine=engine)

    py_trees, btcpp = run("py_trees"), run("btcpp")
    assert py_trees.perturbation.startswith("drop: cube2 knocked out of the hand")
    assert btcpp == py_trees


def test_broken_trees_do_not_reach_the_goal() -> None:
    no_grasp = run_simulated(trash_tree(with_grasp=False), World(get_task("trash"), seed=0))
    assert not no_grasp.success
    assert "Grasp-Trash" not in no_grasp.actions and "Move-to-Trashcan" in no_grasp.actions
    wrong_order = run_simulated(stacking_tree(order_ok=False), World(get_task("stacking"), seed=0), time_limit=20)
    assert not wrong_order.success


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("kind, at", [("drop", 2.5), ("move", 1.0), ("default", 100.0)])
def test_a_reactive_tree_recovers_from_a_perturbation(correct_trash_tree: Node, kind: str, at: float,
                                                      engine: str) -> None:
    result = run_simulated(correct_trash_tree, World(get_task("trash"), seed=0), perturb_at=at, perturb_kind=kind,
                           engine=engine)
    assert result.perturbation and "nothing done" not in result.perturbation
    assert result.success, (result.reason, result.perturbation)
    assert result.actions.count("Move-to-Trash") >= 2  # it went back for the trash


def test_stacking_recovers_when_the_stack_is_knocked_over(correct_stacking_tree: Node) -> None:
    result = run_simulated(correct_stacking_tree, World(get_task("stacking"), seed=1), perturb_at=3.0)
    assert "cube2 moved" in result.perturbation
    assert result.success, result.reason
    assert result.actions.count("Place-Cube2") == 2


def test_run_simulated_rejects_bad_arguments(correct_trash_tree: Node) -> None:
    world = World(get_task("trash"))
    with pytest.raises(ConfigError, match="tick_hz must be > 0, got 0"):
        run_simulated(correct_trash_tree, world, tick_hz=0)
    with pytest.raises(ConfigError, match="unknown perturbation 'nope'"):
        run_simulated(correct_trash_tree, world, perturb_at=1.0, perturb_kind="nope")
    with pytest.raises(ConfigError, match="unknown engine 'gazebo'; expected one of py_trees, btcpp"):
        run_simulated(correct_trash_tree, world, engine="gazebo")
    assert world.time == 0.0 and world.started == []


@pytest.mark.parametrize("engine", ENGINES)
def test_a_run_is_stuck_only_after_a_second_of_idle_ticks(engine: str) -> None:
    # A tree that never acts: its condition fails and nothing can change it. One idle tick is not enough
    # to call it stuck (a tree with memory nodes may fail for one tick and go on at the next); a second is.
    never = Control("ReactiveSequence", [Condition("d_trash_trashcan", 5.0, 6.0), Action("Drop-Trash")])
    result = run_simulated(never, World(get_task("trash"), seed=0), tick_hz=10.0, engine=engine)
    assert not result.success and result.reason.startswith("stuck: the tree returns FAILURE")
    assert result.time == pytest.approx(STUCK_SECONDS, abs=0.11) and result.actions == []
    assert result.ticks == 10  # ticks at t = 0.0, 0.1, ..., 0.9 s, each followed by an idle step: the tenth ends it


@pytest.mark.parametrize("engine", ENGINES)
def test_an_action_started_again_and_again_is_a_livelock(engine: str) -> None:
    # the reach succeeds, then a condition nothing achieves fails the root: every tick after starts the
    # reach again (the hand is already there) -- MAX_STARTS starts end the run
    reach = Control("ReactiveFallback", [Condition("d_trash_trashcan", 5.0, 6.0), Action("Move-to-Trash")])
    again = Control("ReactiveSequence", [reach, Condition("d_trash_trashcan", 5.0, 6.0)])
    result = run_simulated(again, World(get_task("trash"), seed=0), time_limit=60.0, engine=engine)
    assert not result.success
    assert result.reason == f"livelock: an action was started {MAX_STARTS} times"
    assert result.actions == ["Move-to-Trash"] * MAX_STARTS


@pytest.mark.parametrize("perturbation, limit", [(dict(perturb_on="carry"), lambda t: 2.0 * t),
                                                 (dict(perturb_at=40.0, time_limit=7.0), lambda t: 7.0)])
def test_the_time_limit_waits_for_the_perturbation(perturbation: dict, limit) -> None:
    # a tree that never acts, with a perturbation pending that never comes (nothing is ever carried) or
    # comes late: it is not stuck while the perturbation is pending, and ends at the time limit
    never = Control("ReactiveSequence", [Condition("d_trash_trashcan", 5.0, 6.0), Action("Drop-Trash")])
    task = get_task("trash")
    result = run_simulated(never, World(task, seed=0), tick_hz=10.0, **perturbation)
    expected = limit(task.time_limit)
    assert not result.success and result.reason == f"time limit ({expected:.0f} s), last tick FAILURE"
    assert result.time == pytest.approx(expected, abs=0.1 + 1e-9)


def test_a_run_is_stuck_only_once_the_perturbation_came() -> None:
    never = Control("ReactiveSequence", [Condition("d_trash_trashcan", 5.0, 6.0), Action("Drop-Trash")])
    result = run_simulated(never, World(get_task("trash"), seed=0), tick_hz=10.0, perturb_at=3.0)
    assert result.perturbation.startswith("move: trash moved to") and "at t=3.00 s" in result.perturbation
    assert result.reason.startswith("stuck: the tree returns FAILURE")
    assert result.time == pytest.approx(3.0 + STUCK_SECONDS, abs=0.1 + 1e-9)
