"""bt-learn evaluate: tables printed, files written, threshold options parsed, one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from bt_learner_ros.cli import main
from bt_learner_ros.commands.evaluate import parse_thresholds
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.evaluation.methods import THRESHOLDS
from bt_learner_ros.simulation.demonstrations import simulate_dataset


def test_evaluate_command_defaults_print_tables_and_write_files(stacking: Path, tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ev"
    # the default table, with 2 new scenes per participant instead of 10: what is checked here does not
    # depend on the count (test_evaluate_command_runs_with_no_options runs the default 10)
    assert main(["evaluate", str(stacking), "--out", str(out), "--no-progress", "--selector", "vad",
                 "--selector", "baseline", "--scenes", "2"]) == 0
    printed = capsys.readouterr().out
    assert "Table 2: stacking" in printed and "exec+p" in printed
    assert (out / "evaluation.json").is_file() and (out / "evaluation.md").is_file()
    assert main(["evaluate", str(stacking), "--out", str(out), "--sweep", "--selector", "ssd", "--no-progress"]) == 0
    assert "SSD threshold sweep" in capsys.readouterr().out


def test_evaluate_command_without_task_file_fails_with_one_line(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    simulate_dataset("trash", tmp_path / "ds", participants=1, demos=3)
    (tmp_path / "ds" / "task.yaml").unlink()
    assert main(["evaluate", str(tmp_path / "ds"), "--no-progress"]) == 2
    assert "no task.yaml" in capsys.readouterr().err


def test_evaluate_command_runs_with_no_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    simulate_dataset("trash", tmp_path / "t", participants=2, demos=3, seed=2)
    assert main(["evaluate", str(tmp_path / "t")]) == 0
    printed = capsys.readouterr().out
    assert "Table 1: trash" in printed and "Table 3: trash" in printed and "ILBERT" in printed
    assert (tmp_path / "t" / "evaluation" / "evaluation.json").is_file()


def test_thresholds_option_parses_restrictive_and_permissive_pairs() -> None:
    thresholds = parse_thresholds("vad=1e-5,1e-4; vca=-2e-4,-3e-3")
    assert thresholds["vad"] == (1e-5, 1e-4) and thresholds["vca"] == (-2e-4, -3e-3)
    assert thresholds["ssd"] == THRESHOLDS["ssd"]  # the others keep ours
    with pytest.raises(ConfigError, match="unknown selector 'xyz'"):
        parse_thresholds("xyz=1,2")
    with pytest.raises(ConfigError, match="expected vad=RESTRICTIVE,PERMISSIVE, got 'vad=1'"):
        parse_thresholds("vad=1")


def test_out_naming_a_file_fails_before_evaluating(stacking: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file").write_text("")
    assert main(["evaluate", str(stacking), "--out", str(tmp_path / "file"), "--no-progress"]) == 2
    assert capsys.readouterr().err == (f"bt-learn evaluate: error: {tmp_path / 'file'}: exists and is not a folder; "
                                       "expected an output folder\n")


def test_evaluate_without_behaviortreepy_stops_before_any_work_with_one_line(tmp_path: Path) -> None:
    simulate_dataset("trash", tmp_path / "ds", participants=1, demos=3)
    code = ("import sys\nsys.modules['behaviortreepy'] = None  # the import fails for real, as when not installed\n"
            "from bt_learner_ros import cli\nsys.exit(cli.main(sys.argv[1:]))\n")
    argv = [sys.executable, "-c", code, "evaluate", str(tmp_path / "ds"), "--no-progress", "--selector", "baseline",
            "--scenes", "1", "--out", str(tmp_path / "ev")]
    blocked = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert blocked.returncode == 2 and blocked.stdout == ""
    assert blocked.stderr == ("bt-learn evaluate: error: BehaviorTree.CPP engine needs the behaviortreepy package: "
                              "pip install behaviortreepy==0.1.4 (or --btcpp-scenes 0 to run py_trees only)\n")
    assert not (tmp_path / "ev").exists()
    without = subprocess.run([*argv, "--btcpp-scenes", "0"], capture_output=True, text=True, timeout=300)
    assert without.returncode == 0, without.stderr
    lines = without.stdout.splitlines()
    assert "Table 3: trash, feature pre-selection + condition selection" in lines and "ILBERT" in without.stdout
    assert any(line.startswith("exec+p ") for line in lines)  # executed, in py_trees only
    assert "BehaviorTree.CPP agree" not in without.stdout
    assert (tmp_path / "ev" / "evaluation.json").is_file()
