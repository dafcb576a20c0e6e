"""Both engine adapters (py_trees, BehaviorTree.CPP) on a hand-made tree against the tiny world: the same
outcome, the same actions in the same order, tick for tick."""

from __future__ import annotations

import pytest
from tiny_world import LIFT_Z, PLATFORM_Z, TARGET_X, PickPlaceWorld

from bt_learner_ros.bt.engines import ENGINES, FAILURE, RUNNING, SUCCESS, Ticker, make_ticker, require_engine
from bt_learner_ros.bt.tree import Action, Condition, Control, Node, to_xml
from bt_learner_ros.errors import ConfigError, InvalidTreeError


def rf(*children: Node) -> Control:
    return Control("ReactiveFallback", list(children))


def rs(*children: Node) -> Control:
    return Control("ReactiveSequence", list(children))


def pick_and_place_tree() -> Node:
    """The tiny world's task, backchained by hand. Place lowers the cube from lift height to the platform,
    so its pre-condition spans the whole descent (z in [0.04, 0.11] m) while carrying needs lift height."""
    over_target = Condition("dx_cube_target", -0.01, 0.01)
    on_platform = Condition("dz_table_cube", PLATFORM_Z - 0.005, PLATFORM_Z + 0.005)
    held = rf(Condition("d_hand_cube", 0.0, 0.01), Action("Reach"))
    lifted = rf(Condition("dz_table_cube", LIFT_Z - 0.01, LIFT_Z + 0.01), rs(held, Action("Lift")))
    above = rf(rs(over_target, Condition("dz_table_cube", PLATFORM_Z - 0.01, LIFT_Z + 0.01)),
               rs(lifted, Action("Carry")))
    placed = rf(rs(over_target, on_platform), rs(above, Action("Place")))
    goal = rs(over_target, on_platform, Condition("d_hand_cube", 0.09, 0.11))
    return rf(goal, rs(placed, Action("Release")))


def run(ticker: Ticker, world: PickPlaceWorld, max_ticks: int = 500) -> tuple[str, int]:
    """Tick until the root succeeds with the world's goal reached; (last status, ticks)."""
    for ticks in range(1, max_ticks + 1):
        status = ticker.tick()
        assert status in (SUCCESS, FAILURE, RUNNING)
        if status == SUCCESS and world.goal_reached():
            return status, ticks
        world.step()
    return status, max_ticks


@pytest.mark.parametrize("engine", ENGINES)
def test_each_engine_runs_the_hand_made_tree_to_the_goal(engine: str) -> None:
    world = PickPlaceWorld()
    status, ticks = run(make_ticker(engine, pick_and_place_tree(), world.feature, world), world)
    assert status == SUCCESS and ticks < 500
    assert world.history == ["Reach", "Lift", "Carry", "Place", "Release"]
    assert abs(world.cube_x - TARGET_X) < 0.01 and world.cube_z == pytest.approx(PLATFORM_Z) and not world.holding


def test_both_engines_give_the_same_outcome_and_action_sequence_tick_for_tick() -> None:
    runs = {}
    for engine in ENGINES:
        world = PickPlaceWorld(hand_x=0.3, hand_z=0.4, cube_x=-0.1)
        ticker = make_ticker(engine, pick_and_place_tree(), world.feature, world)
        first = run(ticker, world)
        world.cube_x, world.cube_z, world.holding = 0.0, 0.0, False  # perturbed: the cube is back on the table
        world.hand_z = 0.3
        second = run(ticker, world)
        runs[engine] = (first, second, world.history)
    assert runs["btcpp"] == runs["py_trees"]
    (status, _), (again, _), history = runs["py_trees"]
    assert status == again == SUCCESS
    assert history == ["Reach", "Lift", "Carry", "Place", "Release"] * 2


@pytest.mark.parametrize("engine", ENGINES)
def test_halt_cancels_the_running_skill(engine: str) -> None:
    world = PickPlaceWorld()
    ticker = make_ticker(engine, pick_and_place_tree(), world.feature, world)
    assert ticker.tick() == RUNNING and world.running == "Reach"
    ticker.halt()
    assert world.running is None


@pytest.mark.parametrize("engine", ENGINES)
def test_a_skill_that_fails_at_start_fails_the_tick(engine: str) -> None:
    # RunAction starts and polls in the same tick in both engines: an unknown skill fails at once
    class Refusing(PickPlaceWorld):
        def start(self, action: str) -> None:
            self.history.append(action)  # started, but nothing runs: poll answers FAILED

    world = Refusing()
    ticker = make_ticker(engine, rs(Action("Reach")), world.feature, world)
    assert ticker.tick() == FAILURE and world.history == ["Reach"]


@pytest.mark.parametrize("engine", ENGINES)
def test_the_xml_and_the_model_load_alike(engine: str) -> None:
    world = PickPlaceWorld()
    ticker = make_ticker(engine, to_xml(pick_and_place_tree()), world.feature, world)
    assert run(ticker, world)[0] == SUCCESS
    with pytest.raises(InvalidTreeError):
        make_ticker(engine, "<root BTCPP_format='4'><BehaviorTree ID='x'><Nope/></BehaviorTree></root>",
                    world.feature, world)


def test_an_unknown_engine_is_named() -> None:
    world = PickPlaceWorld()
    with pytest.raises(ConfigError, match="unknown engine 'gazebo'; expected one of py_trees, btcpp"):
        make_ticker("gazebo", pick_and_place_tree(), world.feature, world)
    with pytest.raises(ConfigError, match="unknown engine 'gazebo'"):
        require_engine("gazebo")
    for engine in ENGINES:
        require_engine(engine)  # both installed here


@pytest.mark.parametrize("engine", ENGINES)
def test_halting_one_leaf_of_an_action_does_not_cancel_the_goal_another_leaf_of_it_just_started(engine: str) -> None:
    """Backchaining puts an achiever under every condition it achieves, so one action has several leaves.
    Here the low-priority leaf runs Reach; once ``x`` holds, the high-priority leaf of Reach starts it (a new
    goal, replacing the running one) and the parent halts the old leaf in the same tick. The halt must not
    cancel the new leaf's goal: the skill runs on and its success is the tree's."""
    from recording_skills import RecordingSkills

    features = {"x": 0.0}
    skills = RecordingSkills()
    tree = rf(rs(Condition("x", 0.5, 1.5), Action("Reach")), Action("Reach"))
    ticker = make_ticker(engine, tree, lambda name: features[name], skills)
    assert ticker.tick() == RUNNING  # x fails: the second leaf starts Reach
    assert skills.calls == [("start", "Reach")]
    features["x"] = 1.0
    assert ticker.tick() == RUNNING  # the first leaf starts Reach again; the second is halted
    assert skills.calls == [("start", "Reach"), ("start", "Reach")]  # no cancel of the new goal
    skills.finish("Reach")
    assert ticker.tick() == SUCCESS
