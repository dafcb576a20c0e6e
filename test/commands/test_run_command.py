"""``bt-learn run``: a learned tree in the simulated world; where it is stuck, the condition that blocks --
and after the correction, the goal."""

from __future__ import annotations

from pathlib import Path

from bt_learner_ros import cli
from bt_learner_ros.data.dataset import write_demonstration
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.tasks import get_task


def test_run_names_the_blocking_distractor_and_the_corrected_tree_reaches_the_goal(tmp_path: Path, capsys) -> None:
    task = get_task("trash")
    for d in range(3):
        demo = simulate_demonstration(task, 6, d)  # participant p07
        write_demonstration(demo, tmp_path / "data" / demo.participant / f"{demo.name}.csv")
    out = tmp_path / "learned"
    # VAD without the task pre-selection takes the lamp for a condition (the default does not)
    assert cli.main(["learn", str(tmp_path / "data" / "p07"), "--preselect", "none", "--threshold", "1e-3",
                     "--out", str(out)]) == 0
    capsys.readouterr()
    code = cli.main(["run", str(out), "--task", "trash"])
    lines = capsys.readouterr().out.splitlines()
    assert code == 1
    assert lines[0].startswith("stuck after ")
    assert lines[1].startswith("blocked: Move-to-Trashcan pre d_hand_lamp in [")
    assert cli.main(["edit", str(out), "--drop", "Move-to-Trashcan:pre:d_hand_lamp"]) == 0
    capsys.readouterr()
    code = cli.main(["run", str(out), "--task", "trash"])
    stdout = capsys.readouterr().out
    assert code == 0 and stdout.startswith("goal reached after ") and stdout.rstrip().endswith("> Drop-Trash"), stdout


def test_run_without_a_tree_is_bad_input(tmp_path: Path, capsys) -> None:
    assert cli.main(["run", str(tmp_path), "--task", "trash"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tree.xml: no such file" in err
