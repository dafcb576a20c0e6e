"""Evaluation: per-participant metrics, execution, the paper's table layout, JSON/Markdown, the command."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bt_learner_ros.cli import main
from bt_learner_ros.commands.evaluate import parse_thresholds
from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.errors import ConfigError, DatasetError
from bt_learner_ros.evaluation.methods import THRESHOLDS, Method, grid_methods, paper_methods
from bt_learner_ros.evaluation.runner import evaluate
from bt_learner_ros.evaluation.tables import format_table, write_evaluation
from bt_learner_ros.simulation.demonstrations import simulate_dataset


@pytest.fixture(scope="module")
def stacking(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("eval") / "stacking"
    simulate_dataset("stacking", root, participants=2, demos=6, seed=0)
    return root


def test_grid_has_the_papers_columns() -> None:
    grid = grid_methods()
    assert len(grid) == 3 * 2 * 3 + 1
    assert [m.label for m in paper_methods("dt")] == ["VAD+DT"] * 2 + ["SSD+DT"] * 2 + ["VCA+DT"] * 2
    assert grid[-1].label == "ILBERT" and grid[-1].threshold is None
    restrictive, permissive = THRESHOLDS["vad"]
    assert restrictive < permissive
    assert THRESHOLDS["vca"][0] > THRESHOLDS["vca"][1]  # VCA: a more negative M admits more


def test_evaluation_scores_each_participant_and_runs_the_trees(stacking: Path) -> None:
    dataset = read_dataset(stacking)
    methods = [Method("vad", THRESHOLDS["vad"][1]), Method("vad", 1e-7), Method("baseline")]
    evaluation = evaluate(dataset, methods, workers=1, progress=False)
    assert evaluation.participants == ["p01", "p02"]
    permissive, tiny, baseline = evaluation.methods
    for result in evaluation.methods:
        assert len(result.participants) == 2
        assert 0.0 <= result.n_cs <= 1.0
        for p in result.participants:
            assert p.executed and (p.success is not None)
            if not p.built:
                assert p.success is False and p.n_nodes == 0
    assert permissive.n_cs > tiny.n_cs  # a permissive threshold finds more necessary conditions
    assert baseline.n_sbb == 1.0 and baseline.n_nbt > 0
    assert baseline.n_cs == pytest.approx(0.77, abs=0.1)  # the 11 baseline features cover 34 of 44
    text = format_table(evaluation.methods)
    lines = text.splitlines()
    assert lines[1].split()[0] == "threshold" and [line.split()[0] for line in lines[2:5]] == ["N_cs", "N_sbb",
                                                                                                 "N_nbt"]
    assert "ILBERT" in lines[0] and "multiple" in lines[1]


def test_evaluation_files_and_parallel_workers_agree(stacking: Path, tmp_path: Path) -> None:
    dataset = read_dataset(stacking)
    methods = [Method("ssd", THRESHOLDS["ssd"][0]), Method("vca", THRESHOLDS["vca"][1], "dt")]
    serial = evaluate(dataset, methods, execute=False, workers=1, progress=False)
    parallel = evaluate(dataset, methods, execute=False, workers=2, progress=False)
    assert [m.summary()["N_cs"] for m in serial.methods] == [m.summary()["N_cs"] for m in parallel.methods]
    assert [m.summary()["N_nbt"] for m in serial.methods] == [m.summary()["N_nbt"] for m in parallel.methods]
    json_path, md_path = write_evaluation(serial, tmp_path)
    data = json.loads(json_path.read_text())
    assert [m["label"] for m in data["methods"]] == ["SSD", "VCA+DT"]
    assert {"N_cs", "N_sbb", "N_nbt", "exec", "per_participant"} <= set(data["methods"][0])
    assert data["methods"][0]["exec"] is None  # not executed
    markdown = md_path.read_text()
    assert "| N_cs |" in markdown and "Table 2" in markdown and "Table 4" in markdown


def test_bad_inputs_are_typed_errors(stacking: Path, tmp_path: Path) -> None:
    dataset = read_dataset(stacking)
    with pytest.raises(DatasetError, match="no participants"):
        evaluate(dataset, [Method("vad", 1e-3)], participants=["p99"], progress=False)
    with pytest.raises(ConfigError, match="unknown scene"):
        evaluate(dataset, [Method("vad", 1e-3)], scene="moon", progress=False)
    assert dataset.task is not None
    dataset.task.necessary_conditions = []
    with pytest.raises(DatasetError, match="necessary_conditions"):
        evaluate(dataset, [Method("vad", 1e-3)], progress=False)
    assert parse_thresholds("vad=1e-5,1e-4")["vad"] == (1e-5, 1e-4)
    with pytest.raises(ConfigError, match="unknown selector"):
        parse_thresholds("xyz=1,2")
    with pytest.raises(ConfigError, match="RESTRICTIVE,PERMISSIVE"):
        parse_thresholds("vad=1")


def test_evaluate_command_defaults_print_tables_and_write_files(stacking: Path, tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ev"
    assert main(["evaluate", str(stacking), "--out", str(out), "--no-progress", "--selector", "vad",
                 "--selector", "baseline"]) == 0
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
