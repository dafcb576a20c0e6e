"""A world that runs actions by their STRIPS models, to tick built trees in (test helper).

A skill started while one of its action's pre-conditions does not hold fails (the robot cannot do
it); otherwise it runs for ``steps`` polls and then sets each post-condition feature to its effect
value. Implements :class:`bt_learner_ros.bt.behaviours.SkillRunner`; ``started`` lists the skills
started, in order.
"""

from __future__ import annotations

import py_trees

from bt_learner_ros.bt.behaviours import SkillState, build
from bt_learner_ros.bt.tree import Condition, Node
from bt_learner_ros.learning.backchain import ActionModel


class StripsWorld:
    def __init__(self, models: list[ActionModel], state: dict[str, float], steps: int = 2) -> None:
        self.models = {m.action: m for m in models}
        self.state = dict(state)
        self.steps = steps
        self.running: str | None = None
        self.polls = 0
        self.started: list[str] = []

    def feature(self, name: str) -> float:
        return self.state[name]

    def start(self, action: str) -> None:
        model = self.models[action]
        able = all(p.condition.holds(self.state[p.condition.feature]) for p in model.pre)
        self.running, self.polls = (action if able else None), 0
        self.started.append(action)

    def poll(self, action: str) -> SkillState:
        if self.running != action:
            return SkillState.FAILED
        self.polls += 1
        if self.polls < self.steps:
            return SkillState.RUNNING
        self.state.update(self.models[action].effects)
        self.running = None
        return SkillState.SUCCEEDED

    def cancel(self, action: str) -> None:
        if self.running == action:
            self.running = None


def reaches(tree: Node, world: StripsWorld, goal: list[Condition], ticks: int = 100) -> bool:
    """Tick ``tree`` in ``world`` until its root succeeds with ``goal`` holding (True) or ``ticks`` pass."""
    root = build(tree, world.feature, world)
    for _ in range(ticks):
        root.tick_once()
        if root.status == py_trees.common.Status.SUCCESS:
            return all(c.holds(world.state[c.feature]) for c in goal)
        if root.status == py_trees.common.Status.FAILURE:
            return False
    return False
