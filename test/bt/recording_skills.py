"""A SkillRunner for tests of the tree behaviours and the executor: skills run until told, calls are recorded."""

from __future__ import annotations

from bt_learner_ros.bt.behaviours import SkillState


class RecordingSkills:
    """A SkillRunner that records calls; skills run until ``finish`` is called."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, str]] = []
        self.states: dict[str, SkillState] = {}

    def start(self, action: str) -> None:
        self.calls.append(("start", action))
        self.states[action] = SkillState.RUNNING

    def poll(self, action: str) -> SkillState:
        return self.states.get(action, SkillState.FAILED)

    def cancel(self, action: str) -> None:
        self.calls.append(("cancel", action))
        self.states[action] = SkillState.FAILED

    def finish(self, action: str, ok: bool = True) -> None:
        self.states[action] = SkillState.SUCCEEDED if ok else SkillState.FAILED
