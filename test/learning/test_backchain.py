"""Backchaining on small symbolic tasks: tree shape, failures with reasons, and the self-invalidation trap."""

from __future__ import annotations

from dataclasses import dataclass, field

import py_trees
import pytest

from bt_learner_ros.bt import behaviours
from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.bt.tree import Action, Condition, Control, Node, count_nodes
from bt_learner_ros.learning.achievers import achiever_options
from bt_learner_ros.learning.backchain import (
    ActionModel,
    GoalCondition,
    PreCondition,
    achievers,
    backchain,
    implicit_achievers,
)
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.tasks import get_task
from strips_world import StripsWorld, reaches


def test_chain_of_two_actions():
    at_cube = Condition("d_hand_cube", 0.0, 0.01)
    placed = Condition("d_cube_target", 0.0, 0.01)
    reach = ActionModel("Reach", post={"d_hand_cube": (0.0, 0.01)}, effects={"d_hand_cube": 0.005},
                        start={"d_hand_cube": 0.3})
    carry = ActionModel("Carry", pre=[PreCondition(at_cube)], post={"d_cube_target": (0.0, 0.01)},
                        effects={"d_cube_target": 0.005}, start={"d_cube_target": 0.4})
    result = backchain([placed], [reach, carry], {"d_hand_cube": 0.3, "d_cube_target": 0.4})
    assert result.built and result.reason == ""
    assert result.tree == Control("Fallback", [placed, Control("ReactiveSequence", [
        Control("Fallback", [at_cube, Action("Reach")]), Action("Carry")])])
    assert count_nodes(result.tree) == 7
    assert result.plan == ["Reach", "Carry"] and result.expansions == 2
    assert result.conflicts == []


def test_an_achiever_that_leaves_its_feature_outside_the_needed_range_is_reported_as_a_conflict():
    # Carry needs the hand within 1 cm of the cube; Reach's post-condition range overlaps that, but Reach leaves
    # the hand 1.5 cm away: the tree is built, and the conflict is found at build time
    at_cube = Condition("d_hand_cube", 0.0, 0.01)
    placed = Condition("d_cube_target", 0.0, 0.01)
    reach = ActionModel("Reach", post={"d_hand_cube": (0.005, 0.02)}, effects={"d_hand_cube": 0.015},
                        start={"d_hand_cube": 0.3})
    carry = ActionModel("Carry", pre=[PreCondition(at_cube)], post={"d_cube_target": (0.0, 0.01)},
                        effects={"d_cube_target": 0.005}, start={"d_cube_target": 0.4})
    result = backchain([placed], [reach, carry], {"d_hand_cube": 0.3, "d_cube_target": 0.4})
    assert result.built
    assert result.conflicts == [("Reach", at_cube, 0.015)]


def test_conditions_that_hold_are_not_expanded_and_scene_conditions_are_left_out():
    table = Condition("dz_table_cube", -0.01, 0.01)
    goal = Condition("d_cube_target", 0.0, 0.01)
    carry = ActionModel("Carry", pre=[PreCondition(table)], post={"d_cube_target": (0.0, 0.01)},
                        effects={"d_cube_target": 0.0}, start={"d_cube_target": 0.4})
    initial = {"dz_table_cube": 0.0, "d_cube_target": 0.4}
    # no action achieves "the cube stands on the table" and it holds initially: a scene condition,
    # reported and not checked (checking it could only stop the robot where it can act)
    result = backchain([goal], [carry], initial)
    assert result.tree == Control("Fallback", [goal, Action("Carry")])
    assert result.scene_conditions == [("Carry", table)]
    # on request it stays in the tree as a bare initial-state requirement
    checked = backchain([goal], [carry], initial, check_scene_conditions=True)
    assert checked.tree == Control("Fallback", [goal, Control("ReactiveSequence", [table, Action("Carry")])])
    assert checked.scene_conditions == []
    # the goal already holds: the tree is the bare condition
    assert backchain([goal], [carry], {"dz_table_cube": 0.0, "d_cube_target": 0.0}).tree == goal


def test_unachievable_precondition_fails_with_action_feature_and_range():
    table = Condition("dz_table_cube", -0.01, 0.01)
    goal = Condition("d_cube_target", 0.0, 0.01)
    carry = ActionModel("Carry", pre=[PreCondition(table)], post={"d_cube_target": (0.0, 0.01)},
                        effects={"d_cube_target": 0.0}, start={"d_cube_target": 0.4})
    result = backchain([goal], [carry], {"dz_table_cube": 0.2, "d_cube_target": 0.4})
    assert not result.built and result.tree is None
    assert result.reason == (
        "unachievable pre-condition of Carry: dz_table_cube in [-0.01, 0.01] -- no action's post-condition "
        "brings dz_table_cube into this range, no demonstrated action moved it there, and it does not hold in "
        "the demonstrations' initial state (dz_table_cube = 0.2)")


def test_empty_goal_and_cycle_end_with_a_reason():
    assert backchain([], [], {}).reason.startswith("empty goal")
    p, q, g = Condition("p", 1, 1), Condition("q", 1, 1), Condition("g", 1, 1)
    a = ActionModel("A", pre=[PreCondition(q)], post={"p": (1, 1), "g": (1, 1)}, effects={"p": 1, "g": 1},
                    start={"p": 0, "g": 0})
    b = ActionModel("B", pre=[PreCondition(p)], post={"q": (1, 1)}, effects={"q": 1}, start={"q": 0})
    result = backchain([g], [a, b], {"p": 0, "q": 0, "g": 0})
    assert not result.built
    assert result.reason == "cycle: achieving pre-condition of B p in [1, 1] needs A, already being expanded on " \
                            "this branch (A > B)"


def test_achievers_are_effects_ordered_by_demonstrated_proximity():
    c = Condition("f", 0.0, 0.1)
    moves = ActionModel("Moves", post={"f": (0.0, 0.05)}, effects={"f": 0.02}, start={"f": 0.5})
    stays = ActionModel("Stays", post={"f": (0.0, 0.05)}, effects={"f": 0.02}, start={"f": 0.03})  # no effect
    misses = ActionModel("Misses", post={"f": (0.2, 0.3)}, effects={"f": 0.25}, start={"f": 0.5})
    later = ActionModel("Later", post={"f": (0.05, 0.2)}, effects={"f": 0.12}, start={"f": 0.6})  # overlaps
    ordered = [moves, stays, misses, later]
    assert [m.action for m in achievers(c, ordered, needed_by="Misses")] == ["Moves", "Later"]
    assert [m.action for m in achievers(c, ordered, needed_by=None)] == ["Later", "Moves"]


def test_last_resort_achiever_is_the_action_after_which_the_condition_held() -> None:
    # Stacking's end: the hand is high over the table (d_hand_table) in the goal. Carry brought it up but
    # did not select it as a post-condition; Place lowers and raises it again, so it already held when
    # Place started: no action has it as an *effect*. Place's post-condition holds it, so Place is taken.
    on = Condition("d_cube_base", 0.0, 0.01)
    high = Condition("d_hand_table", 0.25, 0.33)
    above = Condition("d_cube_above", 0.0, 0.01)
    carry = ActionModel("Carry", post={"d_cube_above": (0.0, 0.01)}, effects={"d_cube_above": 0.005},
                        start={"d_cube_above": 0.4})
    place = ActionModel("Place", pre=[PreCondition(above)],
                        post={"d_cube_base": (0.0, 0.01), "d_hand_table": (0.27, 0.31)},
                        effects={"d_cube_base": 0.005, "d_hand_table": 0.29},
                        start={"d_cube_base": 0.05, "d_hand_table": 0.30})
    actions = [carry, place]
    assert achievers(high, actions, None) == []
    assert achievers(high, actions, None, held_at_start=True) == [place]
    initial = {"d_cube_base": 0.4, "d_hand_table": 0.1, "d_cube_above": 0.4}
    result = backchain([GoalCondition(on, 0.9), GoalCondition(high, 0.5)], actions, initial)
    assert result.built and result.plan == ["Carry", "Place"]
    ppa = Control("ReactiveSequence", [Control("Fallback", [above, Action("Carry")]), Action("Place")])
    assert result.tree == Control("Fallback", [Control("Sequence", [high, on]), ppa])
    # the last resort only builds; it does not make a condition that held initially part of the tree
    rest = backchain([GoalCondition(on, 0.9), GoalCondition(high, 0.5)], actions, {**initial, "d_hand_table": 0.3})
    assert rest.tree == Control("Fallback", [on, ppa]) and rest.scene_conditions == [("goal", high)]


def test_second_last_resort_is_the_action_that_moved_the_feature_into_range() -> None:
    # Trash with a restrictive threshold: the hand's offset to a static mug is a pre-condition of Drop
    # (selected in its pre phase), but not a post-condition of the carry just before it (not selected in
    # that phase). In the demonstrations the carry moved it into range: the carry is its achiever.
    over_can = Condition("d_trash_trashcan", 0.0, 0.05)
    mug = Condition("dy_hand_mug", 0.03, 0.07)
    dropped = Condition("dz_trash_trashcan", -0.05, 0.0)
    carry = ActionModel("Move-to-Trashcan", post={"d_trash_trashcan": (0.0, 0.05)},
                        effects={"d_trash_trashcan": 0.03}, start={"d_trash_trashcan": 0.5, "dy_hand_mug": 0.4},
                        end={"d_trash_trashcan": 0.03, "dy_hand_mug": 0.05})
    wander = ActionModel("Wander", start={"dy_hand_mug": 0.05}, end={"dy_hand_mug": 0.05})  # it stayed: no effect
    drop = ActionModel("Drop-Trash", pre=[PreCondition(over_can), PreCondition(mug)],
                       post={"dz_trash_trashcan": (-0.05, 0.0)}, effects={"dz_trash_trashcan": -0.02},
                       start={"dz_trash_trashcan": 0.3, "dy_hand_mug": 0.05}, end={"dy_hand_mug": 0.3})
    actions = [carry, wander, drop]
    assert achievers(mug, actions, "Drop-Trash") == [] and achievers(mug, actions, "Drop-Trash", True) == []
    assert implicit_achievers(mug, actions, "Drop-Trash") == [carry]
    initial = {"d_trash_trashcan": 0.5, "dy_hand_mug": 0.4, "dz_trash_trashcan": 0.3}
    result = backchain([dropped], actions, initial)
    # the model applies post-condition effects only, so it runs the carry once more for the mug offset;
    # in the world the first carry brings both, and the second fallback finds its condition holding
    assert result.built and result.plan == ["Move-to-Trashcan", "Move-to-Trashcan", "Drop-Trash"]
    assert result.tree == Control("Fallback", [dropped, Control("ReactiveSequence", [
        Control("Fallback", [over_can, Action("Move-to-Trashcan")]),
        Control("Fallback", [mug, Action("Move-to-Trashcan")]),
        Action("Drop-Trash")])])
    # the drop's own post-condition holds the offset too (it held when the drop started): the drop cannot
    # achieve its own pre-condition, so the search goes on to the carry instead of ending on a cycle
    own = ActionModel(drop.action, drop.pre, {**drop.post, "dy_hand_mug": (0.03, 0.2)},
                      {**drop.effects, "dy_hand_mug": 0.1}, drop.start, drop.end)
    assert achievers(mug, [carry, wander, own], "Drop-Trash", True) == [own]
    assert backchain([dropped], [carry, wander, own], initial).tree == result.tree
    # nothing moved it there: the build ends, saying so
    stuck = backchain([dropped], [ActionModel(carry.action, [], carry.post, carry.effects, carry.start,
                                              {"d_trash_trashcan": 0.03, "dy_hand_mug": 0.4}), drop], initial)
    assert not stuck.built and "dy_hand_mug in [0.03, 0.07]" in stuck.reason
    assert "no demonstrated action moved it there" in stuck.reason


@dataclass
class HeightWorld:
    """One cube height h (metres): Lift raises it to 0.10, Place lowers it to 0.05, 0.01 per step."""

    h: float = 0.0
    running: str | None = None
    done: bool = False
    starts: dict[str, int] = field(default_factory=dict)

    def feature(self, name: str) -> float:
        return self.h

    def start(self, action: str) -> None:
        self.running, self.done = action, False
        self.starts[action] = self.starts.get(action, 0) + 1

    def poll(self, action: str) -> SkillState:
        if self.running != action:
            return SkillState.FAILED
        return SkillState.SUCCEEDED if self.done else SkillState.RUNNING

    def cancel(self, action: str) -> None:
        self.running = None

    def step(self) -> None:
        if self.running is None or self.done:
            return
        target = 0.10 if self.running == "Lift" else 0.05
        self.h = round(self.h + max(-0.01, min(0.01, target - self.h)), 6)
        self.done = abs(self.h - target) < 1e-9


def _height_task(split_transient: bool):
    lifted = Condition("h", 0.095, 0.105)
    on_target = Condition("h", 0.045, 0.055)
    lift = ActionModel("Lift", post={"h": (0.095, 0.105)}, effects={"h": 0.10}, start={"h": 0.0})
    # Place lowers the cube: its pre-condition "lifted" leaves its range while it runs (transient)
    place = ActionModel("Place", pre=[PreCondition(lifted, stable=False)], post={"h": (0.045, 0.055)},
                        effects={"h": 0.05}, start={"h": 0.10})
    return backchain([GoalCondition(on_target)], [lift, place], {"h": 0.0}, split_transient=split_transient)


def _run(tree, world: HeightWorld, ticks: int) -> bool:
    root = behaviours.build(tree, world.feature, world)
    for _ in range(ticks):
        root.tick_once()
        if root.status == py_trees.common.Status.SUCCESS and abs(world.h - 0.05) < 1e-9:
            return True
        world.step()
    return False


def test_transient_precondition_is_checked_once_so_the_tree_does_not_oscillate():
    result = _height_task(split_transient=True)
    lifted = Condition("h", 0.095, 0.105)
    assert result.tree == Control("Fallback", [Condition("h", 0.045, 0.055), Control("Sequence", [
        Control("Fallback", [lifted, Action("Lift")]), Action("Place")])])
    world = HeightWorld()
    assert _run(result.tree, world, 100)
    assert world.starts == {"Lift": 1, "Place": 1}
    # a real change of the world: the cube is knocked back onto the table -> the tree recovers
    world.h, world.running = 0.0, None
    assert _run(result.tree, world, 100)
    assert world.starts == {"Lift": 2, "Place": 2}


def test_rechecking_the_transient_precondition_oscillates():
    result = _height_task(split_transient=False)
    world = HeightWorld()
    assert not _run(result.tree, world, 200)
    # Place halts as soon as the cube leaves "lifted", Lift re-lifts it, Place starts again, ...
    assert world.starts["Place"] > 10 and world.starts["Lift"] > 10


class ReachGraspWorld:
    """Reach brings the hand to the object (two ticks); Grasp holds it if the hand is there."""

    def __init__(self, **state: float) -> None:
        self.state = dict(state)
        self.running: str | None = None
        self.ticks = 0
        self.started: list[str] = []

    def feature(self, name: str) -> float:
        return self.state[name]

    def start(self, action: str) -> None:
        self.running, self.ticks = action, 0
        self.started.append(action)

    def poll(self, action: str) -> SkillState:
        self.ticks += 1
        if action == "Grasp":
            if self.state["d_hand_obj"] > 0.01:
                return SkillState.FAILED
            self.state["held"] = 1.0
            return SkillState.SUCCEEDED
        if self.ticks < 2:
            return SkillState.RUNNING
        self.state.update(d_hand_can=0.35, d_hand_obj=0.005)
        return SkillState.SUCCEEDED

    def cancel(self, action: str) -> None:
        self.running = None


def _ticked_near_the_can(tree: Node) -> ReachGraspWorld:
    """``tree`` ticked 10 times in a world whose hand is near the can but away from the object."""
    world = ReachGraspWorld(d_hand_can=0.35, d_hand_obj=0.2, held=0.0)
    root = behaviours.build(tree, world.feature, world)
    for _ in range(10):
        root.tick_once()
    return world


def _only_the_recovering_tree_acts(plan_only: Node, recovering: Node) -> None:
    """Near the can but away from the object: the plan-only tree does nothing, the recovering one reaches and grasps."""
    for tree, expected in ((plan_only, []), (recovering, ["Reach", "Grasp"])):
        world = _ticked_near_the_can(tree)
        assert world.started == expected and (world.state["held"] == 1.0) == bool(expected)


def _reach_grasp() -> tuple[list[ActionModel], Condition, Condition, Condition]:
    near_can, at_obj = Condition("d_hand_can", 0.3, 0.4), Condition("d_hand_obj", 0.0, 0.01)
    held = Condition("held", 1, 1)
    reach = ActionModel("Reach", post={"d_hand_can": (0.3, 0.4), "d_hand_obj": (0.0, 0.01)},
                        effects={"d_hand_can": 0.35, "d_hand_obj": 0.005}, start={"d_hand_can": 0.6, "d_hand_obj": 0.5})
    grasp = ActionModel("Grasp", pre=[PreCondition(near_can, order=0), PreCondition(at_obj, order=1)],
                        post={"held": (1, 1)}, effects={"held": 1.0}, start={"held": 0.0})
    return [reach, grasp], near_can, at_obj, held


def test_recovery_expansion_gives_every_achievable_condition_its_achiever_once():
    actions, near_can, at_obj, held = _reach_grasp()
    initial = {"d_hand_can": 0.6, "d_hand_obj": 0.5, "held": 0.0}
    # the plan alone: Reach is linked to the first failing condition; the second then holds in the
    # model and stays a bare leaf
    plan_only = backchain([held], actions, initial, recovery_budget=0)
    assert plan_only.tree == Control("Fallback", [held, Control("ReactiveSequence", [
        Control("Fallback", [near_can, Action("Reach")]), at_obj, Action("Grasp")])])
    # with recovery expansions both conditions Reach achieves guard one shared Reach
    result = backchain([held], actions, initial)
    assert result.tree == Control("Fallback", [held, Control("ReactiveSequence", [
        Control("Fallback", [Control("Sequence", [near_can, at_obj]), Action("Reach")]), Action("Grasp")])])
    # the world puts the hand near the can but away from the object: only the recovering tree acts
    _only_the_recovering_tree_acts(plan_only.tree, result.tree)


@pytest.mark.parametrize("budget", [0.3, 0.01])
def test_a_stable_condition_whose_achiever_guards_a_transient_one_is_checked_with_it_before_the_start(
        budget: float) -> None:
    # Grasp checks "near the can" once before it starts (transient) and "at the object" while it runs
    # (stable); Reach achieves both. With a budget too small for a second Reach, the stable condition
    # is still checked in the transient one's Fallback (one node), so a hand near the can by
    # coincidence but away from the object reaches first instead of failing the tree -- also where the budget
    # has run out (0.01 of the plan's nodes: none left; left out, a hand near the can by coincidence but away
    # from the object failed the tree after the stack's second cube, lift-style stacking, seed 21, p07)
    actions, near_can, at_obj, held = _reach_grasp()
    grasp = ActionModel("Grasp", pre=[PreCondition(near_can, stable=False, order=0), PreCondition(at_obj, order=1)],
                        post={"held": (1, 1)}, effects={"held": 1.0}, start={"held": 0.0})
    actions = [actions[0], grasp]
    initial = {"d_hand_can": 0.6, "d_hand_obj": 0.5, "held": 0.0}
    plan_only = backchain([held], actions, initial, recovery_budget=0)
    assert plan_only.tree == Control("Fallback", [held, Control("Sequence", [
        Control("Fallback", [near_can, Action("Reach")]), Control("ReactiveSequence", [at_obj, Action("Grasp")])])])
    result = backchain([held], actions, initial, recovery_budget=budget)
    assert result.tree == Control("Fallback", [held, Control("Sequence", [
        Control("Fallback", [Control("Sequence", [near_can, at_obj]), Action("Reach")]),
        Control("ReactiveSequence", [at_obj, Action("Grasp")])])])
    assert count_nodes(result.tree) == count_nodes(plan_only.tree) + 2  # the Sequence and the check
    _only_the_recovering_tree_acts(plan_only.tree, result.tree)


def test_a_transient_condition_whose_achiever_guards_a_stable_one_gets_its_achiever_whatever_the_budget():
    # the reverse case: Grasp re-checks "near the can" while it runs (stable) and checks "at the object" once
    # before it starts (transient); the plan expands the first with Reach and leaves the second bare. A budget
    # too small for a second Reach (0.1 of the plan's 9 nodes: none) used to leave it bare, and a hand near the can
    # by coincidence but away from the object failed the tree (stacking, the hand level with cube3 in y);
    # now it gets its Reach (two nodes), and the tree reaches first
    actions, near_can, at_obj, held = _reach_grasp()
    grasp = ActionModel("Grasp", pre=[PreCondition(near_can, order=0), PreCondition(at_obj, stable=False, order=1)],
                        post={"held": (1, 1)}, effects={"held": 1.0}, start={"held": 0.0})
    actions = [actions[0], grasp]
    initial = {"d_hand_can": 0.6, "d_hand_obj": 0.5, "held": 0.0}
    plan_only = backchain([held], actions, initial, recovery_budget=0)
    assert plan_only.tree == Control("Fallback", [held, Control("ReactiveSequence", [
        Control("Fallback", [near_can, Action("Reach")]), Control("Sequence", [at_obj, Action("Grasp")])])])
    assert count_nodes(plan_only.tree) == 9
    result = backchain([held], actions, initial, recovery_budget=0.1)
    assert result.tree == Control("Fallback", [held, Control("ReactiveSequence", [
        Control("Fallback", [near_can, Action("Reach")]),
        Control("Sequence", [Control("Fallback", [at_obj, Action("Reach")]), Action("Grasp")])])])
    _only_the_recovering_tree_acts(plan_only.tree, result.tree)


def _push_pick_place() -> tuple[list[ActionModel], dict[str, set[str]], Condition]:
    """PA-BT's textbook conflict: placing the cube needs it held and the way cleared; pushing the obstacle
    away needs the hand free, and only the placing frees it."""
    free, held = Condition("held", 0, 0), Condition("held", 1, 1)
    clear, placed = Condition("clear", 1, 1), Condition("placed", 1, 1)
    pick = ActionModel("Pick", pre=[PreCondition(free)], post={"held": (1, 1)}, effects={"held": 1.0},
                       start={"held": 0.0})
    push = ActionModel("Push", pre=[PreCondition(free)], post={"clear": (1, 1)}, effects={"clear": 1.0},
                       start={"clear": 0.0})
    # "held" became true before "clear" in the demonstrations: the placing checks it first
    place = ActionModel("Place", pre=[PreCondition(held, order=0.2), PreCondition(clear, order=0.5)],
                        post={"placed": (1, 1), "held": (0, 0)}, effects={"placed": 1.0, "held": 0.0},
                        start={"placed": 0.0, "held": 1.0})
    # the task was repeated: the placing came before the grasp and the push in some demonstration, so
    # "the hand is free" is something an earlier action achieves, not a scene condition
    preceding = {"Pick": {"Place"}, "Push": {"Place"}, "Place": {"Pick", "Push"}}
    return [pick, push, place], preceding, placed


def test_a_subtree_that_undoes_what_a_later_one_needs_is_moved_before_it() -> None:
    actions, preceding, placed = _push_pick_place()
    free, held, clear = Condition("held", 0, 0), Condition("held", 1, 1), Condition("clear", 1, 1)
    initial = {"held": 0.0, "clear": 0.0, "placed": 0.0}
    # in the demonstrated check order the grasp takes the hand that the push needs, and only the placing
    # that needs both frees it: before PA-BT's conflict handling this ended the build in a cycle
    result = backchain([placed], actions, initial, preceding=preceding)
    assert result.built, result.reason
    assert result.plan == ["Push", "Pick", "Place"]
    assert result.tree == Control("Fallback", [placed, Control("ReactiveSequence", [
        Control("Fallback", [clear, Control("ReactiveSequence", [free, Action("Push")])]),
        Control("Fallback", [held, Control("ReactiveSequence", [free, Action("Pick")])]),
        Action("Place")])])
    # run by the actions' own models (a skill whose pre-condition fails fails), the tree reaches the goal
    world = StripsWorld(actions, initial)
    assert reaches(result.tree, world, [placed])
    assert world.started == ["Push", "Pick", "Place"]


def test_a_cycle_that_no_order_resolves_still_ends_with_its_reason() -> None:
    # the push needs the hand free, which the placing gives, and the placing needs the push: no tree exists
    actions, preceding, placed = _push_pick_place()
    pick, push, place = actions
    needs_push = ActionModel("Place", pre=[PreCondition(Condition("clear", 1, 1))], post=place.post,
                             effects=place.effects, start=place.start)
    result = backchain([placed], [pick, push, needs_push], {"held": 1.0, "clear": 0.0, "placed": 0.0},
                       preceding=preceding)
    assert not result.built
    assert result.reason == ("cycle: achieving pre-condition of Push held in [0, 0] needs Place, already being "
                             "expanded on this branch (Place > Push)")


def _reach_grasp_carry(with_grasp: bool) -> tuple[list[ActionModel], Condition, Condition]:
    """The carry needs the hand within 1 cm of the cube. The reach ends, over its last samples, 1.05 cm away
    (its post-condition range overlaps the carry's, its effect misses it); the grasp closes the hand to
    0.5 cm, but it starts at 0.95 cm (the first sample after the reach), inside the range already."""
    near, at = Condition("d_hand_cube", 0.0, 0.03), Condition("d_hand_cube", 0.0, 0.01)
    placed = Condition("d_cube_target", 0.0, 0.01)
    reach = ActionModel("Reach", post={"d_hand_cube": (0.008, 0.02)}, effects={"d_hand_cube": 0.0105},
                        start={"d_hand_cube": 0.3})
    grasp = ActionModel("Grasp", pre=[PreCondition(near)], post={"d_hand_cube": (0.0, 0.008)},
                        effects={"d_hand_cube": 0.005}, start={"d_hand_cube": 0.0095})
    carry = ActionModel("Carry", pre=[PreCondition(at)], post={"d_cube_target": (0.0, 0.01)},
                        effects={"d_cube_target": 0.005}, start={"d_cube_target": 0.4})
    return ([reach, grasp, carry] if with_grasp else [reach, carry]), at, placed


def test_a_conflict_is_resolved_by_an_achiever_whose_effect_lies_in_the_range() -> None:
    initial = {"d_hand_cube": 0.3, "d_cube_target": 0.4}
    # the reach alone: built, with the conflict reported -- and, run by the actions' models, the tree
    # goes on to the carry with the hand 1.05 cm away, which fails
    actions, at, placed = _reach_grasp_carry(with_grasp=False)
    alone = backchain([placed], actions, initial)
    assert alone.built and alone.conflicts == [("Reach", at, 0.0105)]
    world = StripsWorld(actions, initial)
    assert not reaches(alone.tree, world, [placed], ticks=60)
    assert world.started == ["Reach", "Carry"] and world.state["d_hand_cube"] == 0.0105
    # with the grasp, whose effect really lies in the range: it achieves the carry's pre-condition, the reach
    # brings the hand near enough for the grasp; no conflict, and the tree reaches the goal
    actions, at, placed = _reach_grasp_carry(with_grasp=True)
    result = backchain([placed], actions, initial)
    assert result.built and result.conflicts == []
    assert result.plan == ["Reach", "Grasp", "Carry"]
    near = Condition("d_hand_cube", 0.0, 0.03)
    assert result.tree == Control("Fallback", [placed, Control("ReactiveSequence", [
        Control("Fallback", [at, Control("ReactiveSequence", [Control("Fallback", [near, Action("Reach")]),
                                                              Action("Grasp")])]),
        Action("Carry")])])
    world = StripsWorld(actions, initial)
    assert reaches(result.tree, world, [placed])
    assert world.started == ["Reach", "Grasp", "Carry"]


def test_tidy_up_shown_in_one_order_builds_for_the_participant_whose_plan_ran_into_a_cycle() -> None:
    # participant 6 of the simulated tidy-up task (seed 0, one order): the reach to the cup ends just outside
    # the carry's range of the hand's distance to the cup; the plan re-ran the reach and ended in a cycle
    # ("achieving pre-condition of Drop-Cup dy_cup_trashcan ... needs Move-Cup-to-Bin"). The grasp really
    # brings the hand there: the tree is built, and runs the demonstrated order without repeating an action
    task = get_task("tidy")
    demos = [simulate_demonstration(task, 5, d, seed=0, fixed_order=True) for d in range(task.demos)]
    result = learn(demos, LearnConfig())
    assert result.built, result.reason
    assert result.plan == ["Move-to-Paper", "Grasp-Paper", "Move-Paper-to-Trashcan", "Drop-Paper",
                           "Move-to-Cup", "Grasp-Cup", "Move-Cup-to-Bin", "Drop-Cup"]
    assert result.conflicts == []


def _cycling_best_achiever() -> tuple[list[ActionModel], Condition, dict[str, float]]:
    """The goal's best achiever (its effect lies in the goal: it really achieves it) needs a condition that
    only it brings about -- a cycle; an achiever of the goal's later kind (its post-condition already held
    when it started in the demonstrations, the plain ILBERT rule) needs nothing."""
    placed, ready = Condition("d_cube_target", 0.0, 0.01), Condition("ready", 1.0, 1.0)
    place = ActionModel("Place", pre=[PreCondition(ready)], post={"d_cube_target": (0.0, 0.01), "ready": (1.0, 1.0)},
                        effects={"d_cube_target": 0.005, "ready": 1.0}, start={"d_cube_target": 0.3, "ready": 0.0})
    settle = ActionModel("Settle", post={"d_cube_target": (0.0, 0.01)}, effects={"d_cube_target": 0.004},
                         start={"d_cube_target": 0.008})
    return [place, settle], placed, {"d_cube_target": 0.3, "ready": 0.0}


def test_a_cycle_is_left_for_an_achiever_of_another_kind_when_one_exists() -> None:
    actions, placed, initial = _cycling_best_achiever()
    # Place achieves the goal but needs "ready", which only Place itself brings about: before backtracking the
    # build ended with "cycle: achieving pre-condition of Place ready in [1, 1] needs Place, already being
    # expanded on this branch (Place)"
    result = backchain([placed], actions, initial)
    assert result.built, result.reason
    # the later kind's achievers (the plain ILBERT rule counts Place too), Settle first: it comes last
    assert result.tree == Control("Fallback", [placed, Action("Settle"), Control("ReactiveSequence", [
        Condition("ready", 1.0, 1.0), Action("Place")])])
    assert result.plan == ["Settle"] and result.conflicts == []
    world = StripsWorld(actions, initial)
    assert reaches(result.tree, world, [placed]) and world.started == ["Settle"]
    # without the other achiever the cycle still ends the build, with its reason
    alone = backchain([placed], actions[:1], initial)
    assert not alone.built
    assert alone.reason == ("cycle: achieving pre-condition of Place ready in [1, 1] needs Place, already being "
                            "expanded on this branch (Place)")


def test_an_achiever_that_needs_what_the_branch_is_achieving_is_left_out() -> None:
    # stacking's duplicated subtrees: carrying cube3 onto cube2 also brings the hand near cube2, but it needs
    # cube2 on cube1 -- the goal the branch is on its way to; under that goal's Fallback (ticked only while
    # cube2 is not on cube1) its subtree can never run its action
    on1 = Condition("d_cube1_cube2", 0.0, 0.01)
    near2 = Condition("d_hand_cube2", 0.0, 0.02)
    reach = ActionModel("Move-to-Cube2", post={"d_hand_cube2": (0.0, 0.02)}, effects={"d_hand_cube2": 0.01},
                        start={"d_hand_cube2": 0.3})
    carry = ActionModel("Move-Cube2-to-Cube1", pre=[PreCondition(near2)], post={"d_cube1_cube2": (0.0, 0.01)},
                        effects={"d_cube1_cube2": 0.005}, start={"d_cube1_cube2": 0.3})
    needs_on1 = Condition("d_cube1_cube2", 0.0, 0.012)
    carry3 = ActionModel("Move-Cube3-to-Cube2", pre=[PreCondition(needs_on1)], post={"d_hand_cube2": (0.0, 0.02)},
                         effects={"d_hand_cube2": 0.015}, start={"d_hand_cube2": 0.2})
    actions = [reach, carry, carry3]
    assert [m.action for m in achievers(near2, actions, "Move-Cube2-to-Cube1")] == ["Move-to-Cube2",
                                                                                   "Move-Cube3-to-Cube2"]
    initial = {"d_hand_cube2": 0.3, "d_cube1_cube2": 0.3}
    result = backchain([on1], actions, initial, recovery_budget=0.0)
    assert result.built and result.plan == ["Move-to-Cube2", "Move-Cube2-to-Cube1"]
    assert result.tree == Control("Fallback", [on1, Control("ReactiveSequence", [
        Control("Fallback", [near2, Action("Move-to-Cube2")]), Action("Move-Cube2-to-Cube1")])])
    world = StripsWorld(actions, initial)
    assert reaches(result.tree, world, [on1]) and world.started == ["Move-to-Cube2", "Move-Cube2-to-Cube1"]
    # the first achiever is kept even when it needs it: whether a tree is built does not change
    alone = backchain([on1], [carry, carry3], {"d_hand_cube2": 0.3, "d_cube1_cube2": 0.3}, recovery_budget=0.0)
    assert not alone.built and alone.reason.startswith("cycle: achieving pre-condition of Move-Cube3-to-Cube2")


def _reach_grasp_drop() -> tuple[list[ActionModel], Condition, Condition, Condition]:
    """The hand rests at the height over the object that the grasp needs, so "high enough" holds where the
    demonstrations start and the reach, whose post-condition it is, does not change it there; the drop
    leaves the hand 40 cm above the object (it undoes it)."""
    at, high = Condition("d_hand_obj", 0.0, 0.02), Condition("dz_hand_obj", -0.10, -0.05)
    held, inside = Condition("held", 1, 1), Condition("in_bin", 1, 1)
    reach = ActionModel("Reach", post={"d_hand_obj": (0.0, 0.02), "dz_hand_obj": (-0.10, -0.05)},
                        effects={"d_hand_obj": 0.01, "dz_hand_obj": -0.08},
                        start={"d_hand_obj": 0.3, "dz_hand_obj": -0.08}, end={"d_hand_obj": 0.01, "dz_hand_obj": -0.08})
    grasp = ActionModel("Grasp", pre=[PreCondition(at), PreCondition(high)], post={"held": (1, 1)},
                        effects={"held": 1.0}, start={"held": 0.0, "dz_hand_obj": -0.08},
                        end={"held": 1.0, "dz_hand_obj": -0.08})
    drop = ActionModel("Drop", pre=[PreCondition(held)], post={"in_bin": (1, 1)}, effects={"in_bin": 1.0},
                       start={"in_bin": 0.0}, end={"in_bin": 1.0, "dz_hand_obj": -0.4})
    return [reach, grasp, drop], at, high, inside


def test_a_precondition_that_holds_initially_but_an_action_undoes_stays_in_the_tree_with_its_restorer() -> None:
    actions, at, high, inside = _reach_grasp_drop()
    initial = {"d_hand_obj": 0.3, "dz_hand_obj": -0.08, "held": 0.0, "in_bin": 0.0}
    # the earlier rule: it holds initially and no action before the grasp changes it -> scenery, left out
    old = backchain([inside], actions, initial, check_undone_preconditions=False)
    assert old.scene_conditions == [("Grasp", high)]
    assert ("Grasp", "pre", "dz_hand_obj") not in old.in_tree
    # the drop undoes it and the reach holds it by its post-condition: checked, and restored by the reach,
    # sharing the reach that "at the object" needs (one Fallback, one Sequence more: 11 -> 13 nodes)
    new = backchain([inside], actions, initial, check_undone_preconditions=True)
    assert new.scene_conditions == []
    held = Condition("held", 1, 1)
    assert new.tree == Control("Fallback", [inside, Control("ReactiveSequence", [
        Control("Fallback", [held, Control("ReactiveSequence", [
            Control("Fallback", [Control("Sequence", [at, high]), Action("Reach")]), Action("Grasp")])]),
        Action("Drop")])])
    assert (count_nodes(old.tree), count_nodes(new.tree)) == (11, 13)
    assert {("Grasp", "pre", "dz_hand_obj"), ("Reach", "post", "dz_hand_obj")} <= new.in_tree
    assert new.plan == old.plan == ["Reach", "Grasp", "Drop"]
    # the robot's hand starts at the object but 30 cm above it: only the tree that checks the height reaches
    # first (the grasp would fail there), the other grasps at once and fails
    start = {**initial, "d_hand_obj": 0.01, "dz_hand_obj": -0.3}
    for tree, goal_reached in ((old.tree, False), (new.tree, True)):
        world = StripsWorld(actions, start)
        assert reaches(tree, world, [inside]) is goal_reached
    assert world.started == ["Reach", "Grasp", "Drop"]


def test_a_precondition_no_other_action_undoes_stays_a_scene_condition() -> None:
    actions, _, high, inside = _reach_grasp_drop()
    reach, grasp, drop = actions
    calm = ActionModel("Drop", pre=drop.pre, post=drop.post, effects=drop.effects, start=drop.start,
                       end={"in_bin": 1.0, "dz_hand_obj": -0.08})  # the drop leaves the hand where it was
    initial = {"d_hand_obj": 0.3, "dz_hand_obj": -0.08, "held": 0.0, "in_bin": 0.0}
    result = backchain([inside], [reach, grasp, calm], initial, check_undone_preconditions=True)
    assert result.scene_conditions == [("Grasp", high)]
    # the grasp's own motion leaving it (a transient pre-condition) is no undoing by another action either
    self_undone = ActionModel("Grasp", pre=grasp.pre, post=grasp.post, effects=grasp.effects, start=grasp.start,
                              end={"held": 1.0, "dz_hand_obj": -0.02})
    result = backchain([inside], [reach, self_undone, calm], initial, check_undone_preconditions=True)
    assert result.scene_conditions == [("Grasp", high)]


def test_a_bare_condition_shares_the_subtree_whose_first_achiever_is_its_achiever() -> None:
    # "at the object" is expanded in the plan with two achievers, the reach first; "at the height" holds in the
    # model's run (the reach set it) and its achiever is the reach too: it joins the check of that subtree,
    # Fallback(Sequence(at, height), Reach, Approach), instead of a second Fallback(height, Reach): 10 nodes, not 11
    near, level = Condition("d_hand_obj", 0.0, 0.02), Condition("dz_hand_obj", -0.10, -0.05)
    held = Condition("held", 1, 1)
    approach = ActionModel("Approach", post={"d_hand_obj": (0.0, 0.02)}, effects={"d_hand_obj": 0.01},
                           start={"d_hand_obj": 0.2})
    reach = ActionModel("Reach", post={"d_hand_obj": (0.0, 0.02), "dz_hand_obj": (-0.10, -0.05)},
                        effects={"d_hand_obj": 0.01, "dz_hand_obj": -0.08},
                        start={"d_hand_obj": 0.3, "dz_hand_obj": -0.3})
    grasp = ActionModel("Grasp", pre=[PreCondition(level, order=0.2), PreCondition(near, order=0.5)],
                        post={"held": (1, 1)}, effects={"held": 1.0}, start={"held": 0.0})
    result = backchain([held], [approach, reach, grasp], {"d_hand_obj": 0.3, "dz_hand_obj": -0.08, "held": 0.0})
    assert result.tree == Control("Fallback", [held, Control("ReactiveSequence", [
        Control("Fallback", [Control("Sequence", [near, level]), Action("Reach"), Action("Approach")]),
        Action("Grasp")])])
    assert count_nodes(result.tree) == 10
    assert ("Reach", "post", "dz_hand_obj") in result.in_tree


def test_an_undone_relation_between_two_objects_is_not_restored_by_an_action_that_merely_held_it() -> None:
    # "the object lies level with the bin" holds initially, the drop undoes it (the object ends 30 cm lower, in
    # the bin) and the reach's post-condition holds it (it stayed put while the hand moved): the reach does not
    # restore it -- only the actor's (the hand's) relations are restored -- so it stays a scene condition
    actions, _, _, inside = _reach_grasp_drop()
    reach, grasp, drop = actions
    level = Condition("dz_obj_bin", -0.05, 0.05)
    # (a reach that also changes the object's distance to the bin, so that only the actor rule tells)
    reach = ActionModel("Reach", post={**reach.post, "dz_obj_bin": (-0.05, 0.05), "d_obj_bin": (0.0, 0.1)},
                        effects={**reach.effects, "dz_obj_bin": 0.0, "d_obj_bin": 0.05},
                        start={**reach.start, "dz_obj_bin": 0.0, "d_obj_bin": 0.3},
                        end={**reach.end, "dz_obj_bin": 0.0, "d_obj_bin": 0.05})
    grasp = ActionModel("Grasp", pre=[*grasp.pre, PreCondition(level)], post=grasp.post, effects=grasp.effects,
                        start=grasp.start, end=grasp.end)
    drop = ActionModel("Drop", pre=drop.pre, post=drop.post, effects=drop.effects, start=drop.start,
                       end={**drop.end, "dz_obj_bin": -0.3})
    initial = {"d_hand_obj": 0.3, "dz_hand_obj": -0.08, "held": 0.0, "in_bin": 0.0, "dz_obj_bin": 0.0, "d_obj_bin": 0.3}
    result = backchain([inside], [reach, grasp, drop], initial, check_undone_preconditions=True)
    assert result.scene_conditions == [("Grasp", level)]
    # without an actor every relation counts, and the reach would be taken for its restorer
    anyone = backchain([inside], [reach, grasp, drop], initial, actor="", check_undone_preconditions=True)
    assert anyone.scene_conditions == [] and ("Reach", "post", "dz_obj_bin") in anyone.in_tree



def test_an_action_that_only_preserves_a_condition_is_not_preferred_as_its_real_achiever() -> None:
    # stacking through the camera (p03): the goal's "cube2 near cube1" (d in [0.02, 0.07]) is the carry's
    # effect, left 2 mm outside (0.072: a conflict); Place-Cube3's post-condition holds it with its end value
    # 0.051 inside -- but it was 0.052 when Place-Cube3 started: the placing of cube3 leaves it where it was.
    # Preferring it as the real achiever made it the goal's achiever, whose bare pre-condition "cube2 rests on
    # cube1" then failed the tree with cube2 still in the hand (4 of 4 new scenes stuck at root FAILURE)
    near = Condition("d_cube1_cube2", 0.02, 0.07)
    carry = ActionModel("Move-Cube2-to-Cube1", post={"d_cube1_cube2": (0.024, 0.116)},
                        effects={"d_cube1_cube2": 0.072}, start={"d_cube1_cube2": 0.379})
    place2 = ActionModel("Place-Cube2", start={"d_cube1_cube2": 0.072}, end={"d_cube1_cube2": 0.05})
    place3 = ActionModel("Place-Cube3", post={"d_cube1_cube2": (0.021, 0.083)},
                         effects={"d_cube1_cube2": 0.051}, start={"d_cube1_cube2": 0.052})
    options, _ = achiever_options(near, [carry, place2, place3], None, ())
    assert [[m.action for m in o] for o in options][0] == ["Move-Cube2-to-Cube1"]
    assert ["Place-Cube3", "Move-Cube2-to-Cube1"] in [[m.action for m in o] for o in options]  # still a last resort


def _carry_drop() -> tuple[list[ActionModel], list[GoalCondition], Condition, dict[str, float]]:
    """The trash carried over the can (dx, dy), then dropped in (d); the goal checks dy first, then d."""
    level_y, over_x = Condition("dy_trash_can", -0.02, 0.02), Condition("dx_trash_can", -0.02, 0.02)
    inside = Condition("d_trash_can", 0.0, 0.05)
    carry = ActionModel("Carry", post={"dx_trash_can": (-0.02, 0.02), "dy_trash_can": (-0.02, 0.02)},
                        effects={"dx_trash_can": 0.0, "dy_trash_can": 0.0},
                        start={"dx_trash_can": 0.4, "dy_trash_can": 0.1})
    drop = ActionModel("Drop", pre=[PreCondition(over_x)], post={"d_trash_can": (0.0, 0.05)},
                       effects={"d_trash_can": 0.03}, start={"d_trash_can": 0.45})
    goal = [GoalCondition(level_y, 0.0), GoalCondition(inside, 1.0)]
    return [carry, drop], goal, over_x, {"dx_trash_can": 0.4, "dy_trash_can": 0.1, "d_trash_can": 0.45}


def test_a_goal_check_on_one_offset_also_checks_the_other_where_a_later_achiever_needs_it() -> None:
    actions, goal, over_x, initial = _carry_drop()
    ends = [{"dx_trash_can": 0.0, "dy_trash_can": 0.002, "d_trash_can": 0.03},
            {"dx_trash_can": 0.004, "dy_trash_can": -0.003, "d_trash_can": 0.025}]
    plain = backchain(goal, actions, initial, recovery_budget=0)
    guarded = backchain(goal, actions, initial, recovery_budget=0, final_states=ends)
    assert plain.goal_guards == [] and guarded.goal_guards == [over_x]
    assert guarded.tree.children[0] == Control("Fallback", [Control("Sequence", [goal[0].condition, over_x]),
                                                            Action("Carry")])
    assert count_nodes(guarded.tree) == count_nodes(plain.tree) + 2  # the check and its Sequence
    # the trash starts level with the can in y but 40 cm away in x: the one-offset goal check holds by
    # coincidence; the plain tree skips the carry and fails at the drop's bare "over the can in x"
    start = {"dx_trash_can": 0.4, "dy_trash_can": 0.0, "d_trash_can": 0.4}
    assert not reaches(plain.tree, StripsWorld(actions, start), [c.condition for c in goal])
    world = StripsWorld(actions, start)
    assert reaches(guarded.tree, world, [c.condition for c in goal]) and world.started == ["Carry", "Drop"]


def test_no_check_is_added_where_the_task_does_not_end_in_it_or_both_offsets_are_checked() -> None:
    actions, goal, over_x, initial = _carry_drop()
    # a demonstration that ends with the trash 3 cm off in x (bounced off the rim): the task's end state
    # breaks "over the can", and the finished task would undo itself
    ends = [{"dx_trash_can": 0.0, "d_trash_can": 0.03}, {"dx_trash_can": 0.03, "d_trash_can": 0.04}]
    assert backchain(goal, actions, initial, recovery_budget=0, final_states=ends).goal_guards == []
    # the goal checks both offsets together (one Carry achieves both: the recovery expansions share its
    # check): the trash must be over the can already, nothing to add
    x_goal = Condition("dx_trash_can", -0.03, 0.03)
    both = [GoalCondition(goal[0].condition, 0.0), GoalCondition(x_goal, 0.1), goal[1]]
    ends = [{"dx_trash_can": 0.0, "dy_trash_can": 0.0, "d_trash_can": 0.03}]
    result = backchain(both, actions, initial, final_states=ends)
    assert result.tree.children[0] == Control("Fallback", [Control("Sequence", [goal[0].condition, x_goal]),
                                                           Action("Carry")])
    assert result.goal_guards == []


def _reach_grasp_carry_on_the_edge(reach_ends: float) -> list[ActionModel]:
    """Descend-style pick: the reach ends 7.4 cm from the object (``reach_ends`` for a robot's), 4 mm inside
    the carry's "held" (up to 7.76 cm, widened); the grasp starts there and ends at 4.2 cm."""
    level, held = Condition("dy_hand_obj", -0.02, 0.02), Condition("d_hand_obj", 0.008, 0.0776)
    near = Condition("d_hand_obj", 0.06, 0.1)
    reach = ActionModel("Reach", post={"dy_hand_obj": (-0.02, 0.02), "d_hand_obj": (0.0, 0.09)},
                        effects={"dy_hand_obj": 0.0, "d_hand_obj": reach_ends},
                        start={"dy_hand_obj": 0.2, "d_hand_obj": 0.38})
    grasp = ActionModel("Grasp", pre=[PreCondition(near)], post={"d_hand_obj": (0.009, 0.076)},
                        effects={"d_hand_obj": 0.042}, start={"d_hand_obj": 0.075})
    carry = ActionModel("Carry", pre=[PreCondition(level, order=0), PreCondition(held, order=1)],
                        post={"d_obj_bin": (0.0, 0.05)}, effects={"d_obj_bin": 0.02}, start={"d_obj_bin": 0.5})
    return [reach, grasp, carry]


def test_a_value_an_action_sets_on_the_edge_of_a_range_does_not_hold_it_in_the_model() -> None:
    learned = _reach_grasp_carry_on_the_edge(0.074)
    goal = [GoalCondition(Condition("d_obj_bin", 0.0, 0.05))]
    initial = {"dy_hand_obj": 0.2, "d_hand_obj": 0.38, "d_obj_bin": 0.5}
    plain = backchain(goal, learned, initial)
    margin = backchain(goal, learned, initial, model_margin=0.005)
    # without the margin, "held" holds in the model after the reach (7.4 cm) and shares the reach's check;
    # with it, the reach's 4 mm inside is no achievement: "held" is the grasp's to achieve
    level, held = learned[2].pre[0].condition, learned[2].pre[1].condition
    assert plain.tree.children[1].children[0] == Control("Fallback", [Control("Sequence", [level, held]),
                                                                      Action("Reach")])
    expanded = margin.tree.children[1].children[1]
    assert expanded.kind == "Fallback" and expanded.children[0] == held
    assert expanded.children[1].children[-1] == Action("Grasp")
    # a robot whose reach stops at 8 cm: the plain tree reaches again and again; the other grasps
    robot = _reach_grasp_carry_on_the_edge(0.08)
    assert not reaches(plain.tree, StripsWorld(robot, initial), [goal[0].condition], ticks=200)
    world = StripsWorld(robot, initial)
    assert reaches(margin.tree, world, [goal[0].condition]) and world.started == ["Reach", "Grasp", "Carry"]


def test_a_post_condition_the_tree_checks_bare_after_the_action_that_set_it_counts_as_in_the_tree() -> None:
    # the drop needs the object over the bin (dx) and near it (d); the carry, run for "over", also brings "near"
    # about, which the drop's PPA then checks bare: the tree checks the carry's post-condition on d there. A
    # feature the carry only moved (a side effect, not its post-condition) is not credited to it.
    over, near = Condition("dx_obj_bin", -0.02, 0.02), Condition("d_obj_bin", 0.1, 0.3)
    inside = Condition("in_bin", 1, 1)
    carry = ActionModel("Carry", post={"dx_obj_bin": (-0.02, 0.02), "d_obj_bin": (0.1, 0.3)},
                        effects={"dx_obj_bin": 0.0, "d_obj_bin": 0.2}, start={"dx_obj_bin": 0.4, "d_obj_bin": 0.5})
    drop = ActionModel("Drop", pre=[PreCondition(over, order=0.1), PreCondition(near, order=0.5)],
                       post={"in_bin": (1, 1)}, effects={"in_bin": 1.0}, start={"in_bin": 0.0})
    initial = {"dx_obj_bin": 0.4, "d_obj_bin": 0.5, "in_bin": 0.0}
    result = backchain([inside], [carry, drop], initial, recovery_budget=0)
    assert result.tree == Control("Fallback", [inside, Control("ReactiveSequence", [
        Control("Fallback", [over, Action("Carry")]), near, Action("Drop")])])
    assert result.in_tree == {("goal", "goal", "in_bin"), ("Drop", "post", "in_bin"), ("Drop", "pre", "dx_obj_bin"),
                              ("Drop", "pre", "d_obj_bin"), ("Carry", "post", "dx_obj_bin"),
                              ("Carry", "post", "d_obj_bin")}
    moved = ActionModel("Carry", post={"dx_obj_bin": (-0.02, 0.02)}, effects={"dx_obj_bin": 0.0},
                        start={"dx_obj_bin": 0.4}, side_effects={"d_obj_bin": 0.2})
    result = backchain([inside], [moved, drop], initial, recovery_budget=0)
    assert result.built and ("Carry", "post", "d_obj_bin") not in result.in_tree


def test_a_goal_condition_re_checked_after_the_last_action_that_set_it_counts_as_its_post_condition() -> None:
    # "over the stack" is achieved by the carry; the place, run for "on the stack", leaves it where it was (its
    # post-condition holds it): the root ReactiveSequence re-checks "over" on the value the place left
    over, low = Condition("dx_a_b", -0.02, 0.02), Condition("dz_a_b", 0.0, 0.05)
    carry = ActionModel("Carry", post={"dx_a_b": (-0.02, 0.02)}, effects={"dx_a_b": 0.0},
                        start={"dx_a_b": 0.4})
    place = ActionModel("Place", pre=[PreCondition(over)], post={"dx_a_b": (-0.02, 0.02), "dz_a_b": (0.0, 0.05)},
                        effects={"dx_a_b": 0.0, "dz_a_b": 0.03}, start={"dx_a_b": 0.0, "dz_a_b": 0.2})
    goal = [GoalCondition(over, 0.1), GoalCondition(low, 0.9)]
    result = backchain(goal, [carry, place], {"dx_a_b": 0.4, "dz_a_b": 0.2}, recovery_budget=0)
    assert result.plan == ["Carry", "Place"]
    assert {("Carry", "post", "dx_a_b"), ("Place", "post", "dx_a_b"), ("Place", "post", "dz_a_b")} <= result.in_tree

