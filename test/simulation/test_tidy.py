"""The tidy-up task end to end: demonstrations in both orders, learned with the defaults, run in new scenes."""

from __future__ import annotations

from bt_learner_ros.data.dataset import action_sequence
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.scenes import make_scenes, run_scene
from bt_learner_ros.simulation.tasks import get_task


def test_tidy_learned_from_mixed_orders_executes_in_new_scenes():
    task = get_task("tidy")
    demos = [simulate_demonstration(task, 3, d) for d in range(task.demos)]
    assert {action_sequence(d.actions)[0] for d in demos} == {"Move-to-Paper", "Move-to-Cup"}  # both orders
    result = learn(demos, LearnConfig())
    assert result.built, result.reason
    # the goal is both objects put away, whichever came last: each object's relation to its container
    goal = {g.feature for g in result.goal}
    assert {"d_paper_trashcan", "d_cup_bin"} <= goal
    # a relation of the two objects' heights is made true by whichever is put away last: not the goal
    assert "dz_paper_cup" not in goal
    runs = [run_scene(result.tree, task, scene) for scene in make_scenes(task, 3, 4)]
    assert sum(r.success for r in runs) >= 3, [r.reason for r in runs]
    done = next(r for r in runs if r.success)
    assert sorted(done.actions) == sorted(task.action_names)  # each action once, in the order the tree chose
