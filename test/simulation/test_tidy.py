"""The tidy-up task end to end: demonstrations in both orders, learned with the defaults, run in new scenes."""

from __future__ import annotations

import math

import numpy as np

from bt_learner_ros.data.dataset import action_sequence
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.scenes import make_scenes, scene_world
from bt_learner_ros.simulation.tasks import get_task
from bt_learner_ros.simulation.harness import run_simulated

# The task's geometry as the task text gives it (simulation/tasks.py): both containers are desk bins of
# radius 10 cm with the rim 22 cm above the table; paper and cup are balls of radius 3 cm.
BIN_RADIUS, RIM, BALL = 0.10, 0.22, 0.03


def lies_in(ball: np.ndarray, container: np.ndarray) -> bool:
    """A ball (its centre, metres) lies in a bin standing on the table (its marker on the floor, at the
    centre): within the bin's radius, its bottom between the floor and the rim."""
    return bool(math.hypot(*(ball[:2] - container[:2])) <= BIN_RADIUS
                and container[2] - 1e-3 <= ball[2] - BALL <= container[2] + RIM)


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
    succeeded = []
    for scene in make_scenes(task, 3, 4):
        world = scene_world(task, scene)
        assert not lies_in(world.positions[task.index("paper")], world.positions[task.index("trashcan")])
        run = run_simulated(result.tree, world, success_rule="tree")
        # where the objects ended, checked by hand against the containers' geometry
        put_away = (lies_in(world.positions[task.index("paper")], world.positions[task.index("trashcan")])
                    and lies_in(world.positions[task.index("cup")], world.positions[task.index("bin")]))
        assert run.success == (put_away and world.held is None), (run.reason, world.positions)
        if run.success:
            # each action once, in the order the tree chose
            assert sorted(run.actions) == sorted(task.action_names), run.actions
        succeeded.append(run.success)
    # The target for tidy is exec >= 0.90 in new scenes. A learner at 0.90 puts away at least 3 of
    # 4 scenes with probability 0.9^4 + 4 * 0.9^3 * 0.1 = 0.95; one at 0.5, with probability 0.31.
    assert sum(succeeded) >= 3, succeeded
