"""executor_node over real DDS when the tree is stuck: the status names the blocking condition with its
range and live value, the node logs it once, and the block clears when the world lets the tree go on."""

from __future__ import annotations

from pathlib import Path

from bt_learner_msgs.msg import ExecutorStatus
from test_executor_node import ExecutorRig, grasp_xml


def test_blocked_status_names_the_condition_and_is_logged_once(tmp_path: Path) -> None:
    with ExecutorRig(tmp_path, "/exb", extra=("-p", "stuck_timeout_s:=0.5")) as rig:
        rig.ready()
        # the trash is out of sight range: Grasp-Trash's pre-condition fails, nothing can run
        rig.values.update({"d_hand_trash": 0.3, "d_trash_bin": 5.0})
        rig.publish_tree(grasp_xml())
        rig.publishing.set()
        rig.wait(lambda: rig.status.state == ExecutorStatus.STATE_FAILURE and rig.status.tick_count > 0)
        rig.wait(lambda: rig.status.blocked != "")
        assert rig.status.blocked == "blocked: Grasp-Trash pre d_trash_bin in [0, 2], is 5", rig.logs()
        assert rig.status.current_action == "" and rig.events == []
        rig.values["d_trash_bin"] = 4.0  # the live value follows; still logged only once
        rig.wait(lambda: rig.status.blocked == "blocked: Grasp-Trash pre d_trash_bin in [0, 2], is 4")
        rig.wait(lambda: rig.executor.output().count("blocked: Grasp-Trash pre d_trash_bin") >= 1)
        assert rig.executor.output().count("blocked: ") == 1, rig.executor.output()
        assert "(no action running for" in rig.executor.output()
        rig.values["d_trash_bin"] = 1.0  # the trash is back: the skill starts, nothing blocks
        rig.wait_event("goal Grasp-Trash")
        rig.wait(lambda: rig.status.blocked == "" and rig.status.current_action == "Grasp-Trash")
