"""evaluation/tables.py and the summary numbers of evaluation/runner.py, on hand-made per-participant results."""

from __future__ import annotations

import json
import math
from pathlib import Path

from bt_learner_ros.evaluation.methods import Method
from bt_learner_ros.evaluation.runner import Evaluation, MethodResult, ParticipantResult
from bt_learner_ros.evaluation.tables import (
    evaluation_markdown,
    format_evaluation,
    format_table,
    markdown_table,
    paper_tables,
    write_evaluation,
)


def _p(name: str, built: bool, n_cs: float, n_nodes: int, success: bool | None = None,
       perturbed: bool | None = None) -> ParticipantResult:
    return ParticipantResult(name, built, "" if built else "empty goal", n_cs, n_nodes, 4, 0.01,
                             executed=success is not None, success=success, success_perturbed=perturbed)


def _evaluation() -> Evaluation:
    vad = MethodResult(Method("vad", 1e-4, role="restrictive"),
                       [_p("p01", True, 0.5, 10, True, False), _p("p02", False, 1.0, 0, False, False)])
    vad_dt = MethodResult(Method("vad", 1e-3, "dt", "permissive"),
                          [_p("p01", True, 0.75, 21, True, True), _p("p02", True, 0.25, 30, True, False)])
    baseline = MethodResult(Method("baseline"), [_p("p01", True, 0.5, 40, False, False),
                                                 _p("p02", True, math.nan, 40, False, False)])
    return Evaluation("trash", "/data/trash", ["p01", "p02"], [vad, vad_dt, baseline], 1.25, {"seed": 0})


def test_summary_numbers_average_over_participants_as_the_paper_does() -> None:
    vad, vad_dt, baseline = _evaluation().methods
    assert (vad.n_cs, vad.n_sbb, vad.n_nbt) == (0.75, 0.5, 10.0)  # N_nbt over built trees only
    assert (vad.exec_success, vad.exec_success_perturbed) == (0.5, 0.0)
    assert (vad_dt.n_cs, vad_dt.n_nbt, vad_dt.exec_success_perturbed) == (0.5, 25.5, 0.5)
    assert baseline.n_cs == 0.5  # a participant where learning raised (NaN) is left out
    assert vad_dt.summary() == {"label": "VAD+DT", "key": "vad+dt@0.001", "selector": "vad", "threshold": 1e-3,
                                "preselect": "dt", "role": "permissive", "N_cs": 0.5, "N_sbb": 1.0, "N_nbt": 25.5,
                                "N_cs_tree": None, "distractors": None,
                                "exec": 1.0, "exec_perturbed": 0.5, "livelocks": 0.0, "livelocks_perturbed": 0.0,
                                "exec_demo": None, "exec_perturbed_demo": None,
                                "engine_agreement": None, "replay_agreement_loo": None,
                                "actions_skipped_loo": None, "learn_seconds": 0.01}


def test_the_default_shows_the_replay_leaving_one_out_as_two_rows() -> None:
    """Pooled over participants: A 19 of 20 samples, B 15 of 20 -> the lowest action 0.75; 1 + 2 skipped."""
    one, two = _p("p01", True, 0.5, 10), _p("p02", True, 0.5, 10)
    one.replay_counts, one.actions_skipped = {"A": [9, 10], "B": [10, 10]}, 1
    two.replay_counts, two.actions_skipped = {"A": [10, 10], "B": [5, 10]}, 2
    default = MethodResult(Method("vad", None, "task", "default"), [one, two])
    assert default.replay_agreement == 0.75 and default.actions_skipped == 3.0
    assert default.summary()["replay_agreement_loo"] == 0.75 and default.summary()["actions_skipped_loo"] == 3.0
    vad = _evaluation().methods[0]
    rows = {line.split()[0] + " " + line.split()[1]: line.split()[2:]
            for line in format_table([default, vad]).splitlines()[2:]}
    assert rows["replay loo"] == ["0.75", "-"] and rows["skipped loo"] == ["3", "-"]
    assert "replay loo" not in format_table([vad])  # nothing to show without the default


def test_text_table_has_the_papers_rows_and_columns() -> None:
    lines = format_table(_evaluation().methods, "T").splitlines()
    assert lines[0] == "T"
    assert lines[1].split() == ["VAD", "VAD+DT", "ILBERT"]
    assert lines[2].split() == ["threshold", "0.0001", "0.001", "multiple"]
    assert lines[3].split() == ["N_cs", "0.75", "0.50", "0.50"]
    assert lines[4].split() == ["N_sbb", "0.50", "1.00", "1.00"]
    assert lines[5].split() == ["N_nbt", "10", "26", "40"]  # 25.5 rounds half to even
    assert lines[6].split() == ["exec", "0.50", "1.00", "0.00"]
    assert lines[7].split() == ["exec+p", "0.00", "0.50", "0.00"]
    assert lines[8].split() == ["livelocks", "0", "0", "0"]
    assert lines[9].split() == ["livelocks+p", "0", "0", "0"]


def test_livelocks_are_counted_apart_over_participants_and_a_lift_style_table_is_not_the_papers() -> None:
    evaluation = _evaluation()
    vad = evaluation.methods[1]  # both participants' trees built and run
    vad.participants[0].livelocks, vad.participants[0].livelocks_perturbed = 1, 3
    vad.participants[1].livelocks_perturbed = 2
    assert (vad.livelocks, vad.livelocks_perturbed) == (1.0, 5.0)
    assert vad.summary()["livelocks"] == 1.0 and vad.summary()["livelocks_perturbed"] == 5.0
    lines = format_table([vad]).splitlines()
    assert ["livelocks", "1"] in [line.split() for line in lines]
    assert ["livelocks+p", "5"] in [line.split() for line in lines]
    not_run = MethodResult(Method("ssd", 1e-5), [_p("p01", True, 1.0, 12)])
    assert math.isnan(not_run.livelocks)
    evaluation.settings["skill_style"] = "lift"
    titles = [title for title, _ in paper_tables(evaluation)]
    assert titles == ["Condition selection: trash (lift style), condition selection (no pre-selection)",
                      "Pre-selection: trash (lift style), feature pre-selection + condition selection"]


def test_markdown_table_and_the_papers_grouping() -> None:
    evaluation = _evaluation()
    table = markdown_table(evaluation.methods[:1]).splitlines()
    assert table[0] == "|  | VAD 0.0001 |" and table[1] == "|---|---:|"
    assert table[2] == "| N_cs | 0.75 |"
    titles = [(title, [m.method.label for m in methods]) for title, methods in paper_tables(evaluation)]
    assert titles == [("Table 1: trash, condition selection (no pre-selection)", ["VAD"]),
                      ("Table 3: trash, feature pre-selection + condition selection", ["VAD+DT", "ILBERT"])]
    text = format_evaluation(evaluation)
    assert text.endswith("2 participants, 1.2 s") and "exec / exec+p" in text
    assert evaluation_markdown(evaluation).startswith("# Evaluation: trash (/data/trash)\n")


def test_a_table_without_execution_leaves_out_the_execution_rows() -> None:
    methods = [MethodResult(Method("ssd", 1e-5), [_p("p01", True, 1.0, 12)])]
    assert [line.split()[0] for line in format_table(methods).splitlines()[1:]] == ["threshold", "N_cs", "N_sbb",
                                                                                    "N_nbt"]


def test_written_files_are_json_without_nan_and_markdown(tmp_path: Path) -> None:
    json_path, md_path = write_evaluation(_evaluation(), tmp_path / "out")
    data = json.loads(json_path.read_text())
    assert [m["label"] for m in data["methods"]] == ["VAD", "VAD+DT", "ILBERT"]
    assert data["methods"][2]["per_participant"][1]["n_cs"] is None  # NaN -> null
    assert data["settings"] == {"seed": 0} and data["seconds"] == 1.25
    assert md_path.read_text().count("| N_cs |") == 2
