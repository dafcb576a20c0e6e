"""evaluation/runner.py: per-participant metrics and execution, serial and parallel runs, typed errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bt_learner_ros.bt.tree import count_nodes
from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.errors import ConfigError, DatasetError
from bt_learner_ros.evaluation.methods import THRESHOLDS, Method, default_method
from bt_learner_ros.evaluation.runner import evaluate
from bt_learner_ros.evaluation.tables import format_table, write_evaluation
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn
from bt_learner_ros.simulation.demonstrations import simulate_dataset


def reference_n_cs(conditions: dict, needed: list[tuple[str, str, str]]) -> float:
    """N_cs by its definition (paper, section 3): found necessary conditions / all of them."""
    found = [c for c in needed if c[2] in getattr(conditions.get(c[0]), c[1], ())]
    return len(found) / len(needed)


def test_evaluation_scores_each_participant_and_runs_the_trees(stacking: Path) -> None:
    dataset = read_dataset(stacking)
    spec = dataset.task
    needed = [(c.action, c.kind, c.feature) for c in spec.necessary_conditions]
    n_scenes = 2
    methods = [Method("vad", THRESHOLDS["vad"][1]), Method("vad", 1e-7), Method("baseline")]
    evaluation = evaluate(dataset, methods, workers=1, n_scenes=n_scenes, progress=False)
    assert evaluation.participants == ["p01", "p02"]
    permissive, tiny, baseline = evaluation.methods
    # the baseline checks every one of its pre-defined features before and after every action (ILBERT), so
    # its N_cs is the share of the necessary conditions on those features, whoever demonstrated
    covered = sum(feature in set(spec.baseline_features()) for _, _, feature in needed)
    assert (covered, len(needed)) == (34, 44)
    assert [p.n_cs for p in baseline.participants] == [34 / 44, 34 / 44] and baseline.n_cs == 34 / 44
    # 11 features as pre- and as post-conditions of each of the 8 actions (stacking: move, grasp, carry,
    # place; for two cubes)
    assert baseline.n_sbb == 1.0 and [p.n_conditions for p in baseline.participants] == [2 * 11 * 8] * 2
    for method, result in zip(methods, evaluation.methods):
        config = LearnConfig.from_options(task=spec, selector=method.selector, threshold=method.threshold,
                                          preselect=method.preselect, seed=0).as_in_paper()
        for p in result.participants:
            # N_cs and the tree, against a learning run of the test's own and N_cs counted by hand
            learned = learn(dataset.of_participant(p.participant), config)
            assert p.n_cs == reference_n_cs(learned.conditions, needed), (method, p.participant)
            assert p.built == learned.built and p.n_nodes == (count_nodes(learned.tree) if learned.built else 0)
            assert p.executed
            if not p.built:
                assert p.success == 0.0 and p.success_perturbed == 0.0 and p.demo_success is False
                continue
            # shares of 2 new scenes each; the failed runs are the ones the record lists (at most 3)
            failed = n_scenes * (1 - p.success) + n_scenes * (1 - p.success_perturbed)
            assert {p.success * n_scenes, p.success_perturbed * n_scenes} <= {0.0, 1.0, 2.0}
            assert len(p.failures) == min(3, round(failed)), p.failures
            assert p.demo_success in (True, False) and p.demo_success_perturbed in (True, False)
            # the first scene ran in both engines, undisturbed and perturbed, and they agreed
            assert p.engine_runs == 2 and p.engine_agree == 2
        # the summary is the mean over participants of their records (N_nbt over the built trees only)
        assert result.n_cs == pytest.approx(sum(p.n_cs for p in result.participants) / 2, abs=1e-12)
        assert result.n_sbb == sum(p.built for p in result.participants) / 2
        sizes = [p.n_nodes for p in result.participants if p.built]
        if sizes:
            assert result.n_nbt == pytest.approx(sum(sizes) / len(sizes))
        assert result.exec_success == pytest.approx(sum(p.success or 0.0 for p in result.participants) / 2)
    assert permissive.n_cs > tiny.n_cs  # a permissive threshold finds more necessary conditions
    text = format_table(evaluation.methods)
    lines = text.splitlines()
    assert lines[1].split()[0] == "threshold" and [line.split()[0] for line in lines[2:5]] == ["N_cs", "N_sbb",
                                                                                                 "N_nbt"]
    assert "ILBERT" in lines[0] and "multiple" in lines[1]
    assert lines[2].split()[-1] == f"{34 / 44:.2f}"  # the baseline's column is the last one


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
