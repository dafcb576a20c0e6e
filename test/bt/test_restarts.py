"""One rule for a tree that cycles: the executor's blocked status and the evaluation's livelock count the
same starts against the same bound."""

from __future__ import annotations

import pytest

from bt_learner_ros.bt.executor import TreeExecutor
from bt_learner_ros.bt.restarts import MAX_STARTS, RestartCounter
from bt_learner_ros.bt.tree import Action, Control
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.simulation.harness import LIVELOCK_STARTS, run_simulated
from bt_learner_ros.simulation.tasks import get_task
from bt_learner_ros.simulation.world import World


def test_every_start_counts_until_the_root_succeeds() -> None:
    counter = RestartCounter(3)
    assert counter.observe(["Reach", "Carry"], False) == ""
    assert counter.observe(["Reach"], False) == ""
    assert counter.observe(["Carry"], True) == "" and counter.cycling == ""  # SUCCESS: the counts start over
    assert counter.observe(["Reach", "Carry", "Reach", "Carry"], False) == ""
    assert counter.observe(["Reach"], False) == "Reach started 3 times without SUCCESS (Carry -> Reach -> Carry -> ...)"
    assert counter.cycling == "Reach"
    assert counter.observe([], True) == "" and counter.cycling == ""
    off = RestartCounter(0)
    assert off.observe(["Reach"] * 100, False) == "" and off.cycling == ""
    with pytest.raises(ConfigError, match="bound on restarts must be >= 0 starts"):
        RestartCounter(-1)


def _loop() -> Control:
    """A tree that never grasps: the reach succeeds, the carry fails at once (nothing held), the memory
    sequence starts over -- reach, carry, reach, carry, ..."""
    return Control("Sequence", [Action("Move-to-Trash"), Action("Move-to-Trashcan")])


def test_the_executor_calls_a_cycle_blocked_at_the_start_the_evaluation_calls_it_a_livelock() -> None:
    assert LIVELOCK_STARTS == MAX_STARTS
    task = get_task("trash")
    harness = run_simulated(_loop(), World(task, seed=0))
    assert harness.livelock and harness.actions.count("Move-to-Trash") == MAX_STARTS
    # the executor's core, ticking the same tree against the same world at the same rate
    world = World(task, seed=0)
    clock = [0.0]
    executor = TreeExecutor(world, feature_timeout_s=1.0, clock=lambda: clock[0], stuck_timeout_s=1000.0)
    executor.set_tree(_loop())
    reason = ""
    for _ in range(2000):
        executor.features.update({name: world.feature(name) for name in world.feature_names}, clock[0])
        report = executor.tick()
        if report.stuck_reason:
            reason = report.stuck_reason
            break
        world.step(0.1)
        clock[0] += 0.1
    assert world.started.count("Move-to-Trash") == MAX_STARTS, world.started
    assert world.started == harness.actions
    assert reason == harness.reason.removeprefix("livelock: ")
    assert reason == (f"Move-to-Trash started {MAX_STARTS} times without SUCCESS (Move-to-Trashcan -> Move-to-Trash "
                      "-> Move-to-Trashcan -> ...)")
    # the bound is the node's default too: a cycle is reported within the seconds the evaluation measures
    assert clock[0] == pytest.approx(harness.time, abs=0.2)
