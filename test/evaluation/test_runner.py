"""evaluation/runner.py: per-participant metrics and execution, serial and parallel runs, typed errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.errors import ConfigError, DatasetError
from bt_learner_ros.evaluation.methods import THRESHOLDS, Method, default_method
from bt_learner_ros.evaluation.runner import evaluate
from bt_learner_ros.evaluation.tables import format_table, write_evaluation
from bt_learner_ros.simulation.demonstrations import simulate_dataset


def test_evaluation_scores_each_participant_and_runs_the_trees(stacking: Path) -> None:
    dataset = read_dataset(stacking)
    methods = [Method("vad", THRESHOLDS["vad"][1]), Method("vad", 1e-7), Method("baseline")]
    evaluation = evaluate(dataset, methods, workers=1, n_scenes=2, progress=False)
    assert evaluation.participants == ["p01", "p02"]
    permissive, tiny, baseline = evaluation.methods
    for result in evaluation.methods:
        assert len(result.participants) == 2
        assert 0.0 <= result.n_cs <= 1.0
        for p in result.participants:
            assert p.executed and 0.0 <= p.success <= 1.0 and 0.0 <= p.success_perturbed <= 1.0
            assert p.demo_success is not None
            if not p.built:
                assert p.success == 0.0 and p.demo_success is False and p.n_nodes == 0
            else:  # the first scene ran in both engines, undisturbed and perturbed
                assert p.engine_runs == 2 and p.engine_agree == 2
    assert permissive.n_cs > tiny.n_cs  # a permissive threshold finds more necessary conditions
    assert baseline.n_sbb == 1.0 and baseline.n_nbt > 0
    assert baseline.n_cs == pytest.approx(0.77, abs=0.1)  # the 11 baseline features cover 34 of 44
    text = format_table(evaluation.methods)
    lines = text.splitlines()
    assert lines[1].split()[0] == "threshold" and [line.split()[0] for line in lines[2:5]] == ["N_cs", "N_sbb",
                                                                                                 "N_nbt"]
    assert "ILBERT" in lines[0] and "multiple" in lines[1]


def test_the_default_is_replayed_leaving_each_demonstration_out(stacking: Path) -> None:
    dataset = read_dataset(stacking)
    evaluation = evaluate(dataset, [default_method(), Method("vad", THRESHOLDS["vad"][1])], execute=False,
                          workers=1, progress=False)
    default, other = evaluation.methods
    for p in default.participants:
        assert p.built and p.actions_skipped is not None
        demos = dataset.of_participant(p.participant)
        assert set(p.replay_counts) == {a for d in demos for a in d.actions if a}
        # every sample of an action in one of the 6 demonstrations left out is counted once
        labelled = sum(int((d.actions != "").sum()) for d in demos)
        assert sum(total for _, total in p.replay_counts.values()) == labelled
    assert 0.0 <= default.replay_agreement <= 1.0 and default.actions_skipped >= 0
    assert all(p.replay_counts == {} and p.actions_skipped is None for p in other.participants)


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
    with pytest.raises(ConfigError, match="number of scenes must be >= 1"):
        evaluate(dataset, [Method("vad", 1e-3)], n_scenes=0, progress=False)
    assert dataset.task is not None
    dataset.task.necessary_conditions = []
    with pytest.raises(DatasetError, match="necessary_conditions"):
        evaluate(dataset, [Method("vad", 1e-3)], progress=False)


def test_evaluation_runs_the_datasets_skill_style_and_counts_livelocks_among_failures(tmp_path: Path) -> None:
    dataset = simulate_dataset("trash", tmp_path / "lift", participants=1, demos=3, seed=21, skill_style="lift")
    evaluation = evaluate(dataset, [default_method()], workers=1, n_scenes=2, btcpp_scenes=0, progress=False)
    assert evaluation.settings["skill_style"] == "lift" and evaluation.settings["disturbances"] == "random"
    (result,) = evaluation.methods
    (p,) = result.participants
    assert p.executed and p.built
    failed, failed_perturbed = round(2 * (1 - p.success)), round(2 * (1 - p.success_perturbed))
    assert 0 <= p.livelocks <= failed and 0 <= p.livelocks_perturbed <= failed_perturbed
    assert (result.livelocks, result.livelocks_perturbed) == (p.livelocks, p.livelocks_perturbed)
    livelocked = [f for f in p.failures if ": livelock: " in f]
    assert len(livelocked) <= p.livelocks + p.livelocks_perturbed  # the failures list shows the first three
    with pytest.raises(ConfigError, match="unknown disturbance protocol 'chaos'; expected one of random, fixed"):
        evaluate(dataset, [default_method()], disturbances="chaos", progress=False)
