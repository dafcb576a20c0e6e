"""``bt-learn run``: a learned tree in the simulated world; where it is stuck, the condition that blocks --
and after the correction, the goal."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

from bt_learner_ros import cli
from bt_learner_ros.data.dataset import write_demonstration
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.tasks import get_task


def test_run_names_the_blocking_scene_condition_and_the_corrected_tree_reaches_the_goal(tmp_path: Path,
                                                                                        capsys) -> None:
    """The README's worked example: participant p08's tree without the task pre-selection, in the scene of
    seed 4, waits for the hand's distance to the table's reference marker, a relation of where the trash
    happened to lie."""
    task = get_task("trash")
    for d in range(3):
        demo = simulate_demonstration(task, 7, d)  # participant p08
        write_demonstration(demo, tmp_path / "data" / demo.participant / f"{demo.name}.csv")
    out = tmp_path / "learned"
    # VAD without the task pre-selection takes the scene for a condition (the default does not)
    assert cli.main(["learn", str(tmp_path / "data" / "p08"), "--preselect", "none", "--threshold", "1e-3",
                     "--out", str(out)]) == 0
    capsys.readouterr()
    code = cli.main(["run", str(out), "--task", "trash", "--seed", "4"])
    lines = capsys.readouterr().out.splitlines()
    assert code == 1
    assert lines[0].startswith("stuck after ")
    assert lines[1].startswith("blocked: Move-to-Trashcan pre d_hand_table in [")
    assert cli.main(["edit", str(out), "--drop", "Move-to-Trashcan:pre:d_hand_table"]) == 0
    capsys.readouterr()
    code = cli.main(["run", str(out), "--task", "trash", "--seed", "4"])
    stdout = capsys.readouterr().out
    assert code == 0 and stdout.startswith("goal reached after ") and stdout.rstrip().endswith("> Drop-Trash"), stdout


def test_run_without_a_tree_is_bad_input(tmp_path: Path, capsys) -> None:
    assert cli.main(["run", str(tmp_path), "--task", "trash"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tree.xml: no such file" in err


def _learned(tmp_path: Path) -> Path:
    task = get_task("trash")
    for d in range(3):
        demo = simulate_demonstration(task, 6, d)  # participant p07
        write_demonstration(demo, tmp_path / "data" / demo.participant / f"{demo.name}.csv")
    out = tmp_path / "learned"
    assert cli.main(["learn", str(tmp_path / "data" / "p07"), "--out", str(out)]) == 0
    return out


def test_run_in_behaviortree_cpp_reaches_the_goal_as_the_executor_does(tmp_path: Path, capsys) -> None:
    out = _learned(tmp_path)
    capsys.readouterr()
    assert cli.main(["run", str(out), "--task", "trash"]) == 0
    executor = capsys.readouterr().out
    assert cli.main(["run", str(out), "--task", "trash", "--engine", "btcpp"]) == 0
    btcpp = capsys.readouterr().out
    assert btcpp.startswith("goal reached after ")
    # the same world and skills: the same actions in the same order
    assert btcpp.split(": ", 1)[1] == executor.split(": ", 1)[1]
    assert btcpp.rstrip().endswith("Move-to-Trash > Grasp-Trash > Move-to-Trashcan > Drop-Trash"), btcpp


def test_run_in_behaviortree_cpp_without_behaviortreepy_is_one_line_exit_2(tmp_path: Path, capsys) -> None:
    out = _learned(tmp_path)
    code = ("import sys\nsys.modules['behaviortreepy'] = None  # the import fails for real, as when not installed\n"
            "from bt_learner_ros import cli\nsys.exit(cli.main(sys.argv[1:]))\n")
    argv = [sys.executable, "-c", code, "run", str(out), "--task", "trash"]
    blocked = subprocess.run([*argv, "--engine", "btcpp"], capture_output=True, text=True, timeout=300)
    assert blocked.returncode == 2 and blocked.stdout == ""
    assert blocked.stderr == ("bt-learn run: error: BehaviorTree.CPP engine needs the behaviortreepy package: "
                              "pip install behaviortreepy==0.1.4\n")
    default = subprocess.run(argv, capture_output=True, text=True, timeout=300)  # py_trees does not need it
    assert default.returncode == 0 and default.stdout.startswith("goal reached after "), default.stderr


def test_run_takes_the_skill_style_of_the_demonstrations(tmp_path: Path, capsys) -> None:
    """``--style``: the robot's skills of that style. A tree learned from descend-style demonstrations reaches
    the goal with descend skills (the default); with lift skills its reach stops above the trash, where a lift
    grasp cannot close, and the run is stuck. From lift-style demonstrations, the lift skills reach the goal."""
    out = _learned(tmp_path)  # descend style, participant p07
    capsys.readouterr()
    assert cli.main(["run", str(out), "--task", "trash"]) == 0
    assert capsys.readouterr().out.startswith("goal reached after ")
    assert cli.main(["run", str(out), "--task", "trash", "--style", "lift"]) == 1
    stuck = capsys.readouterr().out.splitlines()
    # blocked on the carry's pre-condition on where the hand holds the trash (its distance or its height)
    assert stuck[0].startswith("stuck after ") and re.match(r"blocked: Move-to-Trashcan pre dz?_hand_trash ", stuck[1])
    lift = get_task("trash", "lift")
    for d in range(3):
        demo = simulate_demonstration(lift, 6, d)
        write_demonstration(demo, tmp_path / "lift" / demo.participant / f"{demo.name}.csv")
    assert cli.main(["learn", str(tmp_path / "lift" / "p07"), "--out", str(tmp_path / "lift-learned")]) == 0
    capsys.readouterr()
    assert cli.main(["run", str(tmp_path / "lift-learned"), "--task", "trash", "--style", "lift"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("Move-to-Trash > Grasp-Trash > Move-to-Trashcan > Drop-Trash")
