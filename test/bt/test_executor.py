"""The executor core: staleness gates skills, tree swap halts the old tree, snapshots, stop_on_success."""

from __future__ import annotations

import math

import pytest
from recording_skills import RecordingSkills

from bt_learner_ros.bt.executor import (
    STATE_FAILURE,
    STATE_NO_TREE,
    STATE_RUNNING,
    STATE_SUCCESS,
    STATUS_FAILURE,
    STATUS_INVALID,
    STATUS_RUNNING,
    STATUS_SUCCESS,
    FeatureCache,
    TreeExecutor,
    parse_tree,
)
from bt_learner_ros.bt.tree import Action, Condition, Control, to_xml
from bt_learner_ros.errors import ConfigError, InvalidTreeError


def grasp_tree(action: str = "Grasp") -> Control:
    """Fallback(hand near trash, Sequence(trash visible, Grasp))."""
    return Control("ReactiveFallback", [
        Condition("d_hand_trash", 0.0, 0.05),
        Control("ReactiveSequence", [Condition("d_trash_bin", 0.0, 2.0), Action(action)]),
    ])


def make(skills: RecordingSkills, **kwargs: object) -> tuple[TreeExecutor, list[float]]:
    clock = [0.0]
    executor = TreeExecutor(skills, feature_timeout_s=0.5, clock=lambda: clock[0], **kwargs)  # type: ignore[arg-type]
    executor.set_tree(grasp_tree())
    return executor, clock


def test_runs_the_action_and_halts_it_when_its_goal_holds() -> None:
    skills = RecordingSkills()
    executor, clock = make(skills)
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.0)
    report = executor.tick()
    assert (report.state, report.current_action, report.tick_count, report.stale) == (STATE_RUNNING, "Grasp", 1, False)
    assert skills.calls == [("start", "Grasp")]
    assert executor.statuses() == [STATUS_RUNNING, STATUS_FAILURE, STATUS_RUNNING, STATUS_SUCCESS, STATUS_RUNNING]
    assert [n.type for n in executor.nodes] == ["ReactiveFallback", "FeatureInRange", "ReactiveSequence",
                                                "FeatureInRange", "RunAction"]
    assert [n.parent_id for n in executor.nodes] == [0, 0, 0, 2, 2]
    assert not executor.tick().changed
    clock[0] = 0.1
    executor.features.update({"d_hand_trash": 0.01, "d_trash_bin": 1.0}, 0.1)
    report = executor.tick()
    assert (report.state, report.current_action, report.changed) == (STATE_SUCCESS, "", True)
    assert skills.calls == [("start", "Grasp"), ("cancel", "Grasp")]
    assert "SUCCESS: d_hand_trash = 0.01" in executor.snapshot_text()


def test_stale_features_fail_conditions_cancel_skills_and_start_none() -> None:
    skills = RecordingSkills()
    executor, clock = make(skills)
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.0)
    executor.tick()
    clock[0] = 0.6  # the frame is 0.6 s old: stale
    report = executor.tick()
    assert report.stale and report.state == STATE_FAILURE and report.current_action == ""
    assert skills.calls == [("start", "Grasp"), ("cancel", "Grasp")]
    assert executor.statuses()[1] == STATUS_FAILURE and "unknown" in executor.messages()[1]
    # an unguarded RunAction does not start blind either
    executor.set_tree(Action("Wave"))
    executor.tick()
    assert ("start", "Wave") not in skills.calls and executor.statuses() == [STATUS_FAILURE]
    executor.features.update({"d_hand_trash": 0.3}, 0.6)
    assert executor.tick().current_action == "Wave" and skills.calls[-1] == ("start", "Wave")


def test_swap_halts_the_old_tree_and_restarts_counting() -> None:
    skills = RecordingSkills()
    executor, _ = make(skills)
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.0)
    executor.tick()
    executor.tick()
    executor.set_tree(grasp_tree("Push"))
    assert skills.calls == [("start", "Grasp"), ("cancel", "Grasp")]
    assert executor.statuses() == [STATUS_INVALID] * 5
    report = executor.tick()
    assert report.tick_count == 1 and report.current_action == "Push"


def test_parse_tree_rejects_with_reason() -> None:
    assert parse_tree(to_xml(grasp_tree())) == grasp_tree()
    with pytest.raises(InvalidTreeError, match="did not build a tree: goal unreachable"):
        parse_tree("", built=False, reason="goal unreachable")
    with pytest.raises(InvalidTreeError, match="does not parse"):
        parse_tree("<root")
    with pytest.raises(InvalidTreeError, match="unknown node <Teleport>"):
        parse_tree(to_xml(grasp_tree()).replace("RunAction", "Teleport"))
    with pytest.raises(InvalidTreeError, match="no XML"):
        parse_tree("  ")


def test_after_success_keeps_ticking_unless_stop_on_success() -> None:
    for stop, expected in ((False, [("start", "Grasp")]), (True, [])):
        skills = RecordingSkills()
        executor, _ = make(skills, stop_on_success=stop)
        executor.features.update({"d_hand_trash": 0.01, "d_trash_bin": 1.0}, 0.0)
        assert executor.tick().state == STATE_SUCCESS
        executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.0)  # perturbation
        report = executor.tick()
        assert skills.calls == expected
        assert report.state == (STATE_SUCCESS if stop else STATE_RUNNING)


def test_finished_skill_succeeds_and_no_tree_reports_no_tree() -> None:
    skills = RecordingSkills()
    executor = TreeExecutor(skills)
    assert executor.tick().state == STATE_NO_TREE
    executor.set_tree(Action("Wave"))
    executor.features.update({}, executor.clock())
    executor.tick()
    skills.finish("Wave")
    assert executor.tick().state == STATE_SUCCESS


def test_feature_cache_staleness() -> None:
    cache = FeatureCache(0.5)
    assert cache.fresh_values(0.0) is None and math.isinf(cache.age(0.0))
    cache.update({"a": 1.0}, 10.0)
    assert cache.fresh_values(10.5) == {"a": 1.0} and cache.fresh_values(10.51) is None
    with pytest.raises(ConfigError, match="must be > 0"):
        FeatureCache(0.0)


class StampedSkills(RecordingSkills):
    """RecordingSkills whose results carry the time they came (ROS clock seconds), as the node's client's do."""

    def __init__(self) -> None:
        super().__init__()
        self.stamps: dict[str, float] = {}

    def finish_at(self, action: str, stamp: float, ok: bool = True) -> None:
        self.finish(action, ok)
        self.stamps[action] = stamp

    def result_stamp(self, action: str) -> float:
        return self.stamps.get(action, math.nan)


def test_a_finished_skill_counts_only_once_a_frame_stamped_after_its_result_came() -> None:
    skills = StampedSkills()
    executor, clock = make(skills)
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.0, stamp=9.9)
    assert executor.tick().current_action == "Grasp"
    skills.finish_at("Grasp", stamp=10.0)
    # an image taken before the skill ended arrives after its result: the hand not at the trash yet
    clock[0] = 0.05
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.05, stamp=9.98)
    report = executor.tick()
    assert (report.state, report.current_action) == (STATE_RUNNING, "Grasp")  # not judged on that frame
    assert skills.calls == [("start", "Grasp")]
    # the first frame stamped after the result shows the grasp's effect
    clock[0] = 0.08
    executor.features.update({"d_hand_trash": 0.01, "d_trash_bin": 1.0}, 0.08, stamp=10.02)
    assert executor.tick().state == STATE_SUCCESS
    assert [call for call in skills.calls if call[0] == "start"] == [("start", "Grasp")]


def test_a_failed_skill_seen_on_a_later_frame_is_restarted_there() -> None:
    skills = StampedSkills()
    executor, clock = make(skills)
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.0, stamp=5.0)
    executor.tick()
    skills.finish_at("Grasp", stamp=5.5, ok=False)
    clock[0] = 0.02
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.02, stamp=5.4)
    assert executor.tick().state == STATE_RUNNING  # still RUNNING: the failure is not seen yet
    clock[0] = 0.04
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.04, stamp=5.6)
    assert executor.tick().state == STATE_FAILURE  # now the failure counts: the sequence fails
    clock[0] = 0.06
    executor.tick()
    assert skills.calls.count(("start", "Grasp")) == 2  # and the next tick tries again


def test_frames_on_another_clock_let_a_result_count_after_the_feature_timeout() -> None:
    skills = StampedSkills()
    executor, clock = make(skills)
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, 0.0, stamp=1.0)  # a bag's old stamps
    executor.tick()
    skills.finish_at("Grasp", stamp=1000.0)
    for step in range(1, 10):  # 0.05 s apart: the result waits ...
        clock[0] = 0.05 * step
        executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, clock[0], stamp=1.0 + clock[0])
        assert executor.tick().state == STATE_RUNNING, clock[0]
    clock[0] = 0.56  # ... at most the feature timeout (0.5 s) after it was first polled
    executor.features.update({"d_hand_trash": 0.3, "d_trash_bin": 1.0}, clock[0], stamp=1.56)
    assert executor.tick().state == STATE_SUCCESS
