"""learning/retries.py: a transport whose skill fails at once re-runs the enabler that took hold of the
object, in both engines, and only where the features cannot see the hold."""

from __future__ import annotations

from dataclasses import replace

import pytest

from bt_learner_ros.bt.tree import Action, Control, from_xml, iter_nodes, to_xml
from bt_learner_ros.evaluation.runner import _participant_seed
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn, select_conditions
from bt_learner_ros.learning.retries import enabler_retries
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.scenes import make_scenes, run_scene
from bt_learner_ros.simulation.tasks import get_task


def _demos(style: str, participant: int, seed: int):
    task = get_task("trash", style)
    return task, [simulate_demonstration(task, participant, d, seed=seed) for d in range(3)]


@pytest.mark.parametrize("style, retries", [
    # the descending grasp leaves the trash where it lay: only the carry moves it, so the carry retries through
    # the grasp; the lifting grasp moves the trash itself (off the table), so the grasp retries through the reach
    ("descend", {"Move-to-Trashcan": "Grasp-Trash"}),
    ("lift", {"Grasp-Trash": "Move-to-Trash"}),
])
def test_the_action_that_moves_an_object_its_enabler_only_reached_retries_through_that_enabler(style, retries):
    task, demos = _demos(style, 0, 0)
    config = LearnConfig(jitter_copies=task.jitter_copies, jitter_sigma=task.jitter_sigma)
    aligned = select_conditions(demos, config, None).recorded
    assert enabler_retries(aligned, "hand", config.n_p, config.margin) == retries
    assert enabler_retries(aligned, "", config.n_p, config.margin) == {}  # no actor, no hold to retry
    result = learn(demos, config, replay=False)
    (action, enabler), = retries.items()
    wrapped = [n for n in iter_nodes(result.tree) if isinstance(n, Control) and n.kind == "Fallback"
               and isinstance(n.children[0], Action) and n.children[0].action == action]
    assert wrapped, "no leaf of the transport got its retry"
    for node in wrapped:  # Fallback(RunAction(a), Sequence(RunAction(b), RunAction(a)))
        assert node.children[1] == Control("Sequence", [Action(enabler), Action(action)])
    leaves = [n for n in iter_nodes(result.tree) if isinstance(n, Action) and n.action == action]
    assert len(leaves) == 2 * len(wrapped)  # every leaf of the transport has one
    off = learn(demos, replace(config, retry_enablers=False), replay=False)
    assert off.n_nodes < result.n_nodes  # the retries' nodes (RETRY_NODES a leaf)
    assert not any(isinstance(n, Control) and n.kind == "Fallback" and isinstance(n.children[0], Action)
                   for n in iter_nodes(off.tree))
    assert not config.as_in_paper().retry_enablers  # the paper's columns: no retries
    assert from_xml(to_xml(result.tree)) == result.tree  # plain BT.CPP nodes, the XML contract


def test_a_carry_whose_trash_slipped_out_under_the_open_hand_grasps_again_instead_of_cycling():
    """Regression (trash descend, bt-learn simulate --seed 21, p05, new scene 2 of the random protocol): the
    trash knocked out of the hand at 8 % of the carry lands under the hand, at an offset that reads "held".
    Without the retry the tree starts the carry again, which fails at once (nothing is in the hand), on every
    tick, until the run is called a livelock."""
    task, demos = _demos("descend", 4, 21)
    config = LearnConfig(jitter_copies=task.jitter_copies, jitter_sigma=task.jitter_sigma)
    scene = make_scenes(task, _participant_seed(21, "p05"), 10, "random")[2]
    assert scene.disturbance.kind == "drop" and scene.disturbance.action == "Move-to-Trashcan"
    assert scene.disturbance.moment < 0.1
    without = run_scene(learn(demos, replace(config, retry_enablers=False)).tree, task, scene, perturbed=True)
    assert not without.success and without.reason.startswith("livelock: Move-to-Trashcan started 32 times")
    tree = learn(demos, config).tree
    for engine in ("py_trees", "btcpp"):
        run = run_scene(tree, task, scene, perturbed=True, engine=engine)
        assert run.success, (engine, run.reason)
        knocked = run.actions.index("Move-to-Trashcan")  # the carry the drop cut short
        # the knocked carry fails (its object is gone); its retry grasps where the hand is, and carries again
        assert run.actions[knocked + 1:knocked + 3] == ["Grasp-Trash", "Move-to-Trashcan"]
        assert run.actions[-1] == "Drop-Trash"
