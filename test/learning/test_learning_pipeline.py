"""The learning pipeline on the tiny pick-and-place world: conditions, tree, execution, outputs, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tiny_world import PickPlaceWorld, demonstrations, tick_until

from bt_learner_ros.bt import behaviours
from bt_learner_ros.bt.tree import count_nodes, from_xml
from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.data.task import NecessaryCondition, TaskSpec
from bt_learner_ros.errors import DatasetError, LearningError
from bt_learner_ros.evaluation.metrics import missing_conditions, necessary_condition_score
from bt_learner_ros.bt.tree import to_xml
from bt_learner_ros.learning.action_models import action_models
from bt_learner_ros.learning.goal import goal_conditions
from bt_learner_ros.learning.backchain import backchain
from bt_learner_ros.learning.config import DEFAULT_N_P, MIN_DEMONSTRATIONS, LearnConfig
from bt_learner_ros.learning.goal_guards import final_states
from bt_learner_ros.learning.pipeline import LearnResult, learn, scope_to_task, write_outputs
from bt_learner_ros.learning.preprocessing import align_actions
from bt_learner_ros.learning.ranges import condition_ranges
from bt_learner_ros.learning.retries import enabler_retries
from bt_learner_ros.learning.relevance import TaskRelevancePreselector
from bt_learner_ros.learning.selection import VADSelector

TASK_FEATURES = ["d_hand_cube", "dz_table_cube", "dx_cube_target"]


@pytest.fixture(scope="module")
def demos() -> list[Demonstration]:
    return demonstrations(6, seed=0)


@pytest.mark.parametrize("selector", ["vad", "ssd", "vca"])
def test_selectors_find_the_task_features_and_the_tree_reaches_the_goal(demos, selector):
    """The paper's method (its steps only, no pre-selection, fixed thresholds)."""
    result = learn(demos, LearnConfig(selector=selector, preselect="none").as_in_paper())
    assert result.built, result.reason
    assert result.actions == ["Reach", "Lift", "Carry", "Place", "Release"]
    # the wandering lamp is never a condition; the three task features are
    assert result.features_selected == TASK_FEATURES
    conditions = result.conditions
    low, high = conditions["Lift"].post["dz_table_cube"]
    assert low < 0.10 < high and high - low < 0.03  # lifted to 0.10 m
    low, high = conditions["Place"].post["dz_table_cube"]
    assert low < 0.05 < high and high - low < 0.03  # on the platform
    # Lift and Place move the very height their pre-condition was learned at; Release moves the hand away
    assert result.transient == {"Reach": [], "Lift": ["dz_table_cube"], "Carry": [], "Place": ["dz_table_cube"],
                                "Release": ["d_hand_cube"]}
    assert result.plan == ["Reach", "Lift", "Carry", "Place", "Release"]
    assert result.n_nodes == count_nodes(result.tree)
    assert {g.feature for g in result.goal} == {"d_hand_cube", "dz_table_cube", "dx_cube_target"}

    world = PickPlaceWorld()
    root = behaviours.build(result.tree, world.feature, world)
    assert tick_until(root, world) < 2000
    assert world.starts == {a: 1 for a in result.actions}  # no oscillation: every action started once
    # perturbation: the cube is put back on the table far from the target -> the tree does it again
    world.cube_x, world.cube_z, world.holding = 0.05, 0.0, False
    assert tick_until(root, world) < 2000
    assert world.starts == {a: 2 for a in result.actions}


def test_the_steps_called_with_their_defaults_give_what_learn_gives(demos):
    """One set of defaults: every step of figure 1 called directly, with no option given, learns the
    conditions and the tree that learn() learns with LearnConfig() (backchaining given, as learn() gives it,
    the demonstrations' end states and retries)."""
    result = learn(demos)
    recorded = align_actions(demos, min_instances=MIN_DEMONSTRATIONS)
    relevance = TaskRelevancePreselector().fit([(d.values, d.actions) for d in demos], recorded.feature_names)
    selector = VADSelector().fit(recorded, relevance.selected_)
    pre, post = scope_to_task(selector.pre_, selector.post_, recorded, relevance)
    conditions = condition_ranges(recorded, pre, post)
    models = action_models(recorded, conditions)
    goal = goal_conditions(recorded, conditions)
    initial = dict(zip(recorded.feature_names, recorded.initial_values().tolist()))
    # what backchaining takes from the demonstrations beyond the models: the end states (goal guards), the retries
    chained = backchain(goal, models, initial, preceding=recorded.preceding(),
                        final_states=final_states(recorded, DEFAULT_N_P), retries=enabler_retries(recorded))
    assert result.built and chained.built
    assert result.features_preselected == relevance.selected_
    assert result.conditions == conditions
    assert result.goal == [g.condition for g in goal]
    assert to_xml(chained.tree) == to_xml(result.tree)
    assert result.threshold == selector.threshold_ and result.scores == selector.scores_
    # and the comparison can fail: the paper's steps (another set of values) learn other ranges and tree
    paper = learn(demos, LearnConfig().as_in_paper())
    assert paper.conditions != result.conditions and to_xml(paper.tree) != to_xml(result.tree)


def test_scoping_leaves_the_fitted_selector_as_it_was(demos):
    """scope_to_task is a pure function: the selector's own pre_ / post_ stay as fitted."""
    recorded = align_actions(demos)
    relevance = TaskRelevancePreselector().fit([(d.values, d.actions) for d in demos], recorded.feature_names)
    selector = VADSelector(threshold=10.0).fit(recorded)  # every feature selected: something to scope
    fitted = ({a: list(f) for a, f in selector.pre_.items()}, {a: list(f) for a, f in selector.post_.items()})
    pre, post = scope_to_task(selector.pre_, selector.post_, recorded, relevance)
    assert (selector.pre_, selector.post_) == fitted
    assert (pre, post) != fitted  # the lamp the hand never touches is scoped out
    assert all(set(pre[a]) <= set(fitted[0][a]) and set(post[a]) <= set(fitted[1][a]) for a in pre)


def test_reactivity_recovers_from_a_dropped_cube(demos):
    result = learn(demos, LearnConfig(selector="vad"))
    world = PickPlaceWorld()
    root = behaviours.build(result.tree, world.feature, world)
    dropped = False
    for _ in range(2000):
        root.tick_once()
        if world.running == "Carry" and world.cube_x > 0.2 and not dropped:
            world.holding, world.cube_z, dropped = False, 0.0, True  # the cube slips out of the hand
        if root.status.name == "SUCCESS" and world.goal_reached():
            break
        world.step()
    assert dropped and world.goal_reached()
    # Carry was halted by its re-checked pre-condition "cube at lift height"; Reach and Lift re-ran once
    assert world.history == ["Reach", "Lift", "Carry", "Reach", "Lift", "Carry", "Place", "Release"]


def test_rechecking_every_precondition_gets_stuck(demos):
    # the naive layout, with Lift's scene condition "the cube stands on the table" checked as well
    result = learn(demos, LearnConfig(selector="vad", split_transient=False, check_scene_conditions=True))
    world = PickPlaceWorld()
    root = behaviours.build(result.tree, world.feature, world)
    assert tick_until(root, world, max_ticks=400) == 400
    # Lift halts itself as soon as the cube leaves the table: its pre-condition no longer holds
    assert world.history == ["Reach", "Lift"] and 0.0 < world.cube_z < 0.05


def test_preselection_narrows_the_candidates(demos):
    # a shallow decision tree separates the actions with the task features only
    shallow = learn(demos, LearnConfig(selector="vad", preselect="dt", dt_max_depth=3))
    assert shallow.features_preselected == TASK_FEATURES == shallow.features_selected and shallow.built
    # grown until pure, it also splits on the lamp's noise
    full = learn(demos, LearnConfig(selector="vad", preselect="dt"))
    assert full.features_preselected == demos[0].feature_names and full.features_selected == TASK_FEATURES
    # correlation: d_hand_cube, dx_cube_target and dz_table_cube move together (one representative), the
    # lamp's two features are another cluster
    corr = learn(demos, LearnConfig(selector="vad", preselect="corr"))
    assert corr.features_preselected == ["dz_table_cube", "d_hand_lamp"]
    assert corr.report()["preselect"] == "corr"
    # selection keeps dz_table_cube only, which neither the reach, the carry nor the release changes: each gets
    # the feature it changes most consistently (from outside F-hat, which has none) as its effect
    assert corr.effects_added == {"Reach": ["d_hand_cube"], "Carry": ["dx_cube_target"], "Release": ["d_hand_cube"]}
    assert corr.features_selected == TASK_FEATURES and corr.built
    paper_steps = learn(demos, LearnConfig(selector="vad", preselect="corr").as_in_paper())
    assert paper_steps.features_selected == ["dz_table_cube"] and paper_steps.effects_added == {}


def test_baseline_uses_the_given_features_and_one_demonstration_suffices(demos):
    result = learn(demos[:1], LearnConfig(selector="baseline", baseline_features=["dz_table_cube", "d_hand_cube"]))
    assert result.built, result.reason
    for conditions in result.conditions.values():
        assert list(conditions.pre) == ["d_hand_cube", "dz_table_cube"] == list(conditions.post)
    assert result.report()["threshold"] is None


def test_restrictive_threshold_leaves_no_goal(demos):
    # with the paper's steps, nothing selected is nothing
    result = learn(demos, LearnConfig(selector="vad", threshold=1e-12).as_in_paper())
    assert not result.built and result.tree is None and result.n_nodes == 0
    assert result.reason == "empty goal: no post-condition was selected for the last action"
    # by default every action gets the feature it changes most consistently as its post-condition
    ours = learn(demos, LearnConfig(selector="vad", threshold=1e-12))
    assert ours.effects_added == {"Reach": ["d_hand_cube"], "Lift": ["dz_table_cube"], "Carry": ["dx_cube_target"],
                                  "Place": ["dz_table_cube"], "Release": ["d_hand_cube"]}
    assert ours.built


def test_bad_input_is_a_one_line_error(demos):
    with pytest.raises(LearningError, match=r"selector vad compares demonstrations and needs at least 2, got 1"):
        learn(demos[:1], LearnConfig(selector="vad"))
    broken = demonstrations(2, seed=1)
    broken[1].actions[broken[1].actions == "Carry"] = ""
    with pytest.raises(LearningError, match=r"p01/demo0: action Carry has 1 instance\(s\) \(in p01/demo0\)"):
        learn(broken, LearnConfig())
    unseen = demonstrations(2, seed=2)
    unseen[1].values[:, 3] = np.nan
    with pytest.raises(DatasetError, match=r"p01/demo1: feature\(s\) d_hand_lamp never observed"):
        learn(unseen, LearnConfig())
    with pytest.raises(LearningError, match="unknown selector 'nope'"):
        learn(demos, LearnConfig(selector="nope"))


def test_the_default_learns_the_task_and_leaves_the_lamp_out(demos):
    """Ours (``LearnConfig()``): task pre-selection, automatic threshold, tolerant ranges."""
    result = learn(demos, LearnConfig())
    assert result.built, result.reason
    assert result.threshold_automatic and 1e-6 < result.threshold < 1e-2
    assert not [f for f in result.features_selected if "lamp" in f]
    assert result.plan == ["Reach", "Lift", "Carry", "Place", "Release"]
    world = PickPlaceWorld()
    root = behaviours.build(result.tree, world.feature, world)
    assert tick_until(root, world) < 2000
    # the goal keeps the hand's release (Release only moves the hand): the cube is let go
    assert not world.holding and world.starts == {a: 1 for a in result.actions}


def test_jittering_adds_demonstrations(demos):
    result = learn(demos[:3], LearnConfig(selector="vad", jitter_copies=2, jitter_sigma=0.002))
    assert result.n_demonstrations == 9 and result.built, result.reason


def test_write_outputs_follow_the_contract(demos, tmp_path):
    result = learn(demos, LearnConfig(selector="ssd"))
    write_outputs(result, tmp_path)
    tree = from_xml((tmp_path / "tree.xml").read_text())
    assert count_nodes(tree) == result.n_nodes
    conditions = json.loads((tmp_path / "conditions.json").read_text())
    assert list(conditions) == result.actions
    assert conditions["Place"]["post"]["dz_table_cube"] == list(result.conditions["Place"].post["dz_table_cube"])
    report = json.loads((tmp_path / "report.json").read_text())
    for key in ("built", "n_nodes", "selector", "threshold", "preselect", "features_selected", "actions", "seconds"):
        assert key in report
    assert report["built"] is True and report["selector"] == "ssd" and report["preselect"] == "task"
    assert report["threshold"] == result.threshold and report["threshold_automatic"] is result.threshold_automatic
    assert report["task_objects"] == ["hand", "cube"]  # the lamp is scenery; table/target are not tracked pairs
    assert {"action": "Place", "kind": "pre", "feature": "dz_table_cube"} in report["conditions_in_tree"]
    # a later failed build removes the stale tree
    write_outputs(learn(demos, LearnConfig(threshold=1e-12).as_in_paper()), tmp_path)
    assert not (tmp_path / "tree.xml").exists()
    assert json.loads((tmp_path / "report.json").read_text())["built"] is False


def test_necessary_condition_score(demos):
    result: LearnResult = learn(demos, LearnConfig(selector="vad"))
    task = TaskSpec(necessary_conditions=[
        NecessaryCondition("Place", "pre", "dz_table_cube"),
        NecessaryCondition("Carry", "post", "dx_cube_target"),
        NecessaryCondition("Carry", "pre", "d_hand_lamp"),  # not a real condition: never found
    ])
    assert necessary_condition_score(result, task) == pytest.approx(2 / 3)
    assert missing_conditions(result, task) == [("Carry", "pre", "d_hand_lamp")]
    with pytest.raises(LearningError, match="no necessary_conditions"):
        necessary_condition_score(result, TaskSpec())
