"""The whole chain over real DDS, as `make demo` runs it: the simulated world replays a person's
demonstrations through recorder_node, learner_node learns a tree, executor_node runs it on the
simulated robot, the trash slips out of the hand while it is carried, and the tree recovers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from bt_learner_ros.bt.tree import count_nodes, from_xml
from bt_learner_ros.data.dataset import read_dataset


@pytest.mark.timeout(300)
def test_demonstrate_learn_execute_perturb_recover(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = subprocess.run(
        [sys.executable, "-m", "bt_learner_ros.demo", "--out", str(out), "--features-only",
         "--replay-speed", "4",
         "--time-limit", "90"],
        capture_output=True, text=True, timeout=240)
    logs = "\n".join(f"--- {p.name}\n{p.read_text()[-3000:]}" for p in sorted((out / "logs").glob("*.log")))
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:] + logs
    lines = result.stdout.splitlines()
    assert lines[-1] == "goal reached"
    # the perturbation happened while the trash was carried, and the robot went back for it
    assert any("perturbation! drop: trash knocked out of the hand" in line for line in lines)
    ran = next(line for line in lines if line.strip().startswith("actions run:")).split(":", 1)[1]
    actions = [a.strip() for a in ran.split("->")]
    # each action once, then -- after the trash fell -- back to it, and on; no action started in between
    # (the executor waits for the frame that shows a finished skill's effect before it ticks again)
    assert actions == ["Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan",
                       "Move-to-Trash", "Grasp-Trash", "Move-to-Trashcan", "Drop-Trash"], actions
    # what the recorder wrote is a dataset of the contract; the tree is the one the learner wrote
    dataset = read_dataset(out / "demonstrations")
    assert [d.label for d in dataset.demonstrations] == ["p04/demo1", "p04/demo2", "p04/demo3"]
    assert all((out / "demonstrations" / "p04" / f"demo{i}.mcap" / "metadata.yaml").is_file() for i in (1, 2, 3))
    tree = from_xml((out / "learned" / "tree.xml").read_text())
    n_nodes = next(line for line in lines if "N_nbt = " in line).split("N_nbt = ")[1].split()[0]
    assert count_nodes(tree) == int(n_nodes)
    # the tree picture, drawn without Graphviz, with the executor's last statuses
    picture = out / "learned" / "tree.png"
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"tree picture:    {picture}" in result.stdout
