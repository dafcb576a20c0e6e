"""The whole chain over real DDS, as `make demo` runs it: the simulated world replays a person's
demonstrations through recorder_node, learner_node learns a tree, executor_node runs it on the
simulated robot, the trash slips out of the hand while it is carried, and the tree recovers."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from demo_run import PROCESS_TIMEOUT_S, actions_run, check_recovered_run, demonstrated_actions, run_demo

from bt_learner_ros.bt.tree import count_nodes, from_xml
from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.demo import replay_summary

TRASH = ["Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan", "Drop-Trash"]


@pytest.mark.timeout(PROCESS_TIMEOUT_S + 60)
def test_demonstrate_learn_execute_perturb_recover(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result, logs = run_demo(out, "--features-only")
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:] + logs
    lines = result.stdout.splitlines()
    assert lines[-1] == "goal reached"
    # the perturbation happened while the trash was carried, and the robot went back for it
    assert any("perturbation! drop: trash knocked out of the hand" in line for line in lines)
    demonstrated = demonstrated_actions(out / "learned")
    assert demonstrated == TRASH
    actions = actions_run(lines)
    run = check_recovered_run(actions, demonstrated)
    # the trash fell out of the hand, so it was grasped again; and the drop that reached the goal was the
    # last action the executor started (it waits for the frame that shows a finished skill's effect)
    assert run.count("Grasp-Trash") >= 2 and run == actions, actions
    # what the recorder wrote is a dataset of the contract; the tree is the one the learner wrote
    dataset = read_dataset(out / "demonstrations")
    assert [d.label for d in dataset.demonstrations] == ["p04/demo1", "p04/demo2", "p04/demo3"]
    assert all((out / "demonstrations" / "p04" / f"demo{i}.mcap" / "metadata.yaml").is_file() for i in (1, 2, 3))
    # the summary gives the replay agreement of the learned tree, as report.json has it
    report = json.loads((out / "learned" / "report.json").read_text())
    assert f"   {replay_summary(report)}" in lines and report["replay"]["agreement"]["Drop-Trash"] is not None
    assert "trash task (descend style)" in result.stdout
    tree = from_xml((out / "learned" / "tree.xml").read_text())
    n_nodes = next(line for line in lines if "N_nbt = " in line).split("N_nbt = ")[1].split()[0]
    assert count_nodes(tree) == int(n_nodes)
    # the tree picture, drawn without Graphviz, with the executor's last statuses
    picture = out / "learned" / "tree.png"
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"tree picture:    {picture}" in result.stdout


@pytest.mark.parametrize("actions", [
    TRASH[:3] + TRASH,                                       # the nominal recovery
    TRASH[:3] + TRASH[:2] + TRASH[1:2] + TRASH[2:],           # the grasp restarted once more under load
    TRASH[:3] + TRASH[1:] + ["Move-to-Trash"],                # the part after the goal's achiever is not checked
    # back to the trash while still holding it (perceived features), then on: the grasp still holds
    TRASH[:2] + TRASH[:1] + TRASH[2:3] + TRASH[:2] + TRASH[:1] + TRASH[1:],
])
def test_a_recovered_run_is_accepted(actions: list[str]) -> None:
    assert check_recovered_run(actions, TRASH)[-1] == "Drop-Trash"


@pytest.mark.parametrize("actions, expected", [
    (TRASH, "no recovery"),
    (TRASH[:1] + TRASH[2:3] + TRASH[:4], "skipped ahead [('Move-to-Trash', 'Move-to-Trashcan')]"),
    (TRASH[1:3] + TRASH, "starts with Grasp-Trash"),
    (TRASH[:3] + TRASH[:1], "never ran"),
    (["Move-to-Trash", "Move-to-Trash", "Grasp-Trash", "Move-to-Trash", "Move-to-Trashcan"], "never ran"),
    (TRASH[:2] + ["Teleport"] + TRASH, "Teleport"),
])
def test_a_run_that_skips_or_does_not_recover_is_refused(actions: list[str], expected: str) -> None:
    with pytest.raises(AssertionError, match=re.escape(expected)):
        check_recovered_run(actions, TRASH)


def test_the_demo_summary_gives_the_replay_agreement_of_report_json() -> None:
    replay = {"agreement": {"Move-to-Trash": 0.9731, "Grasp-Trash": 0.875, "Unseen": None},
              "skipped": [{"demonstration": "p04/demo2", "action": "Grasp-Trash", "t": 3.1}],
              "demonstrations": ["p04/demo1", "p04/demo2", "p04/demo3"],
              "leave_one_out": {"agreement": {"Move-to-Trash": 0.91, "Grasp-Trash": 0.804}, "skipped": []}}
    assert replay_summary({"replay": replay}) == (
        "replay on its 3 demonstrations: agreement Move-to-Trash 0.97, Grasp-Trash 0.88; 1 actions skipped; "
        "leaving each out: agreement >= 0.80, 0 skipped")
    assert replay_summary({"replay": {**replay, "skipped": [], "leave_one_out": None}}).endswith(
        "Grasp-Trash 0.88; no action skipped")
    assert replay_summary({"replay": None}) == "replay on the demonstrations: not computed"


@pytest.mark.timeout(PROCESS_TIMEOUT_S + 60)
def test_the_demo_in_the_lift_style_demonstrates_and_runs_lift_skills(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result, logs = run_demo(out, "--features-only", "--style", "lift")
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:] + logs
    lines = result.stdout.splitlines()
    assert lines[-1] == "goal reached" and "trash task (lift style)" in result.stdout
    assert "simulated trash world (lift style)" in (out / "logs" / "sim_world_node.log").read_text()
    # lift-style demonstrations: the grasp lifts the trash off the table while the hand closes on it
    demos = read_dataset(out / "demonstrations").demonstrations
    dz = demos[0].values[:, demos[0].feature_names.index("dz_table_trash")]
    grasp = demos[0].actions == "Grasp-Trash"
    assert dz[grasp].max() - dz[grasp].min() > 0.035  # (descend: 0.015, marker noise; lift: 0.053, p04 demo1)
    check_recovered_run(actions_run(lines), demonstrated_actions(out / "learned"))
    report = json.loads((out / "learned" / "report.json").read_text())
    assert f"   {replay_summary(report)}" in lines
