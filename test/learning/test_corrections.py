"""learning/corrections.py: rebuilding from edited conditions, ``bt-learn build`` and ``bt-learn edit``
(outputs, the edit record, one-line errors with exit 2, nothing written on error). The edits themselves:
test_edits.py; the conditions file: test_learned_files.py."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest
from tiny_world import PickPlaceWorld, demonstrations, tick_until

from bt_learner_ros import cli
from bt_learner_ros.bt import behaviours
from bt_learner_ros.bt.tree import Condition, from_xml, iter_nodes
from bt_learner_ros.data.dataset import write_demonstration
from bt_learner_ros.learning.corrections import CorrectionError, correct


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture()
def learned(tmp_path: Path, capsys) -> Path:
    """A folder written by ``bt-learn learn`` from six tiny-world demonstrations in ``tmp_path/data/p01``."""
    root = tmp_path / "data" / "p01"
    for demo in demonstrations(6, seed=0):
        write_demonstration(demo, root / f"{demo.name}.csv")
    out = tmp_path / "learned"
    code, _, err = _run(capsys, "learn", str(root), "--selector", "vad", "--out", str(out))
    assert code == 0, err
    return out


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _conditions(tree_xml: str) -> set[tuple[str, float, float]]:
    return {(n.feature, n.min, n.max) for n in iter_nodes(from_xml(tree_xml)) if isinstance(n, Condition)}


# -- learn, build, edit ---------------------------------------------------------------------------------

def test_learn_records_its_demonstration_files_relative_to_the_out_dir(learned: Path) -> None:
    report = json.loads((learned / "report.json").read_text())
    assert report["demonstrations"] == [f"../data/p01/demo{i}.csv" for i in range(6)]
    assert all((learned / p).is_file() for p in report["demonstrations"])


def test_build_from_the_unedited_conditions_gives_the_learned_tree(learned: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "built"
    code, stdout, err = _run(capsys, "build", str(learned / "conditions.json"), "--out", str(out))
    assert code == 0, err
    assert (out / "tree.xml").read_text() == (learned / "tree.xml").read_text()
    assert json.loads((out / "conditions.json").read_text()) == json.loads((learned / "conditions.json").read_text())
    report = json.loads((out / "report.json").read_text())
    assert report["demonstrations"] == [f"../data/p01/demo{i}.csv" for i in range(6)]
    assert [e["edit"] for e in report["edits"]] == ["build conditions.json"]
    assert "built a tree of" in stdout


def test_build_an_edited_file_drops_the_condition_from_the_tree(learned: Path, tmp_path: Path, capsys) -> None:
    data = json.loads((learned / "conditions.json").read_text())
    low, high = data["Carry"]["pre"]["dz_table_cube"]
    del data["Carry"]["pre"]["dz_table_cube"]
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(data))
    shutil.copy(learned / "report.json", tmp_path / "report.json")  # report.json next to the file
    (tmp_path / "report.json").write_text((learned / "report.json").read_text().replace("../data", "data"))
    code, _, err = _run(capsys, "build", str(edited), "--out", str(tmp_path / "out"))
    assert code == 0, err
    assert ("dz_table_cube", low, high) in _conditions((learned / "tree.xml").read_text())
    assert ("dz_table_cube", low, high) not in _conditions((tmp_path / "out" / "tree.xml").read_text())


@pytest.mark.parametrize("change, expected", [
    (lambda d: d["Carry"]["pre"].update({"dz_table_cube": [0.2, 0.1]}), "Carry.pre.dz_table_cube: expected min <= max"),
    (lambda d: d["Carry"]["pre"].update({"dz_table_cube": "high"}), "Carry.pre.dz_table_cube: expected a range"),
    (lambda d: d.update({"Fly": {"pre": {}, "post": {}}}), "Fly: unknown action"),
    (lambda d: d["Carry"]["post"].update({"d_hand_unicorn": [0, 1]}), "Carry.post.d_hand_unicorn: unknown feature"),
    (lambda d: d["Release"].update({"post": {}}), "Release.post: the goal is the last action's post-conditions"),
    # a pre-condition nothing achieves and that does not hold at the start: the cube 5 m up
    (lambda d: d["Reach"]["pre"].update({"dz_table_cube": [5.0, 6.0]}), "no tree can be built from these conditions"),
])
def test_build_refuses_bad_edits_with_one_line_and_exit_2(learned: Path, tmp_path: Path, capsys, change,
                                                         expected: str) -> None:
    data = json.loads((learned / "conditions.json").read_text())
    change(data)
    (learned / "conditions.json").write_text(json.dumps(data))
    code, _, err = _run(capsys, "build", str(learned / "conditions.json"), "--out", str(tmp_path / "out"))
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("bt-learn build: error: ") and expected in err, err
    assert str(learned / "conditions.json") in err
    assert not (tmp_path / "out").exists()


def test_build_without_report_needs_the_demonstrations(learned: Path, tmp_path: Path, capsys) -> None:
    lonely = tmp_path / "lonely.json"
    shutil.copy(learned / "conditions.json", lonely)
    code, _, err = _run(capsys, "build", str(lonely), "--out", str(tmp_path / "out"))
    assert code == 2 and "no report.json next to it" in err and "--demos" in err
    code, _, err = _run(capsys, "build", str(lonely), "--out", str(tmp_path / "out"), "--demos",
                        str(tmp_path / "data" / "p01"))
    assert code == 0, err
    assert (tmp_path / "out" / "tree.xml").read_text() == (learned / "tree.xml").read_text()


def test_moved_demonstrations_are_named_and_found_with_demos(learned: Path, tmp_path: Path, capsys) -> None:
    (tmp_path / "data").rename(tmp_path / "elsewhere")
    code, _, err = _run(capsys, "edit", str(learned), "--widen", "Carry:pre:dz_table_cube:1")
    assert code == 2 and "demonstration ../data/p01/demo0.csv is not there any more" in err and "--demos" in err
    code, _, err = _run(capsys, "edit", str(learned), "--widen", "Carry:pre:dz_table_cube:1", "--demos",
                        str(tmp_path / "elsewhere"))
    assert code == 0, err


def test_edit_rebuilds_records_each_edit_and_the_tree_still_runs(learned: Path, capsys) -> None:
    before = json.loads((learned / "conditions.json").read_text())
    low, high = before["Lift"]["pre"]["d_hand_cube"]
    code, stdout, err = _run(capsys, "edit", str(learned), "--widen", "Lift:pre:d_hand_cube:3",
                             "--drop", "Carry:pre:dz_table_cube", "--forbid-object", "lamp")
    assert code == 0, err
    after = json.loads((learned / "conditions.json").read_text())
    assert math.isclose(after["Lift"]["pre"]["d_hand_cube"][0], low - 0.003)
    assert math.isclose(after["Lift"]["pre"]["d_hand_cube"][1], high + 0.003)
    assert "dz_table_cube" not in after["Carry"]["pre"]
    report = json.loads((learned / "report.json").read_text())
    assert [e["edit"] for e in report["edits"]] == ["widen Lift:pre:d_hand_cube:3", "drop Carry:pre:dz_table_cube",
                                                   "forbid-object lamp"]
    assert report["edits"][1]["changes"][0].startswith("Carry pre dz_table_cube [")
    assert report["built"] and report["n_nodes"] == len(list(iter_nodes(from_xml((learned / "tree.xml").read_text()))))
    assert "drop Carry:pre:dz_table_cube: Carry pre dz_table_cube" in stdout
    tree = from_xml((learned / "tree.xml").read_text())
    world = PickPlaceWorld()
    assert tick_until(behaviours.build(tree, world.feature, world), world) < 2000
    # a second edit appends to the record
    code, _, _ = _run(capsys, "edit", str(learned), "--add", "Carry:pre:dz_table_cube:0.08:0.12")
    assert code == 0
    report = json.loads((learned / "report.json").read_text())
    assert [e["edit"] for e in report["edits"]][-1] == "add Carry:pre:dz_table_cube:0.08:0.12"
    assert json.loads((learned / "conditions.json").read_text())["Carry"]["pre"]["dz_table_cube"] == [0.08, 0.12]


@pytest.mark.parametrize("argv, expected", [
    (["--drop", "Carry:pre:d_hand_unicorn"], "Carry has no pre-condition on 'd_hand_unicorn'"),
    (["--add", "Reach:pre:dz_table_cube:5:6"], "no tree can be built"),
    (["--widen", "Carry:pre:dz_table_cube:x"], "MM must be a number"),
    ([], "no edit given"),
])
def test_a_refused_edit_writes_nothing(learned: Path, capsys, argv: list[str], expected: str) -> None:
    before = _files(learned)
    code, _, err = _run(capsys, "edit", str(learned), *argv)
    assert code == 2 and expected in err and err.count("\n") == 1, err
    assert _files(learned) == before


def test_correct_takes_edit_strings_as_the_service_does(learned: Path) -> None:
    rebuilt = correct(learned, ["drop Carry:pre:dz_table_cube"])
    assert rebuilt.result.built and "dz_table_cube" not in rebuilt.result.conditions["Carry"].pre
    assert [d.label for d in rebuilt.demonstrations] == [f"p01/demo{i}" for i in range(6)]
    with pytest.raises(CorrectionError, match="no edits given"):
        correct(learned, [])
