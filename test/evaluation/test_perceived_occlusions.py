"""The exact-feature protocol senses hidden markers as the perception node does: the occlusion hold, then
object permanence -- here, a hidden hand carrying a cube is where the cube says (the rules themselves:
test/perception/test_permanence.py)."""

from __future__ import annotations

import numpy as np

from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.evaluation.runner import perceived_occlusions
from bt_learner_ros.simulation.tasks import get_task
from bt_learner_ros.simulation.world import World

TICK = 0.1  # s, the evaluation's tick (10 Hz): one sensing frame a tick


def _run(world: World, action: str) -> None:
    world.start(action)
    for _ in range(200):
        world.features()  # a frame every tick, as the tree's conditions read them
        if world.poll(action) is not SkillState.RUNNING:
            break
        world.step(TICK)
    assert world.poll(action) is SkillState.SUCCEEDED


def _carry_with_hidden(row_name: str, tracked: bool) -> tuple[float, float]:
    """Carry cube2 half-way, ``row_name``'s marker hidden for its last 0.3 s: (sensed d_hand_cube2 minus
    the true one, metres; how far the hand moved while hidden)."""
    task = get_task("stacking")
    world = World(task, seed=3, occlusion_rate=1e-12)  # no random occlusions: the one below only
    if tracked:
        perceived_occlusions(task)(world)
    _run(world, "Move-to-Cube2")
    _run(world, "Grasp-Cube2")
    world.start("Move-Cube2-to-Cube1")
    for _ in range(4):
        world.features()
        world.step(TICK)
    row = task.index(row_name)
    world.sensing.occluded_until[row] = world.time + 1.0  # an occlusion from this moment on
    start = world.positions[0].copy()
    for _ in range(3):
        world.features()
        world.step(TICK)
    truth = float(np.linalg.norm(world.positions[0] - world.positions[task.index("cube2")]))
    return world.feature("d_hand_cube2") - truth, float(np.linalg.norm(world.positions[0] - start))


def test_a_hidden_hand_carrying_a_cube_is_sensed_where_it_is_not_where_it_was_last_seen() -> None:
    error, moved = _carry_with_hidden("hand", tracked=True)
    assert moved > 0.05  # the hand went on more than 5 cm while the marker was hidden
    assert abs(error) < 1e-6  # the carried pair's offset as it was measured (exact positions here)
    # the hold alone: the hidden one stays where it was last seen, and the pair reads centimetres apart
    error, _ = _carry_with_hidden("hand", tracked=False)
    assert abs(error) > 0.03
