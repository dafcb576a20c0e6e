"""``bt-learn check``: the printed table, exit 0 / 1 / 2, and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tiny_world import demonstrations

from bt_learner_ros import cli
from bt_learner_ros.data.dataset import write_demonstration


@pytest.fixture()
def learned(tmp_path: Path) -> Path:
    root = tmp_path / "dataset" / "p01"
    for demo in demonstrations(4, seed=0):
        write_demonstration(demo, root / f"{demo.name}.csv")
    out = tmp_path / "out"
    assert cli.main(["learn", str(root), "--out", str(out)]) == 0
    return out


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_learn_prints_and_records_the_replay(learned, capsys):
    report = json.loads((learned / "report.json").read_text())
    replay = report["replay"]
    assert replay["agreement"] == {a: 1.0 for a in ["Reach", "Lift", "Carry", "Place", "Release"]}
    assert replay["skipped"] == [] and replay["early_success"] == []
    assert replay["leave_one_out"]["demonstrations"] == [f"p01/demo{i}" for i in range(4)]
    assert replay["leave_one_out"]["skipped"] == []


def test_check_prints_the_table_and_passes(learned, capsys):
    code, out, err = _run(capsys, "check", str(learned))
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == f"the tree of {learned} ({json.loads((learned / 'report.json').read_text())['n_nodes']} " \
                       "nodes) replayed on its 4 demonstrations:"
    assert lines[1].split() == ["action", "agreement", "samples", "skipped"]
    reach = lines[2].split()
    assert reach[:2] == ["Reach", "1.000"] and reach[3:] == ["0", "of", "4", "demonstrations"]
    assert any(line.startswith("leave one out: each demonstration replayed on the tree learned from the other 3")
               for line in lines)
    assert lines[-1] == "check passed: no action skipped, every action's agreement >= 0.9"
    assert err == ""


def test_check_fails_with_one_line_when_an_action_is_skipped(learned, capsys):
    """The issue's "lifted" that also covers "lying on the table": Lift's post-condition and Carry's
    pre-condition on the cube's height widened down to the table, so they hold before the lift."""
    conditions = json.loads((learned / "conditions.json").read_text())
    assert "dz_table_cube" in conditions["Lift"]["post"] and "dz_table_cube" in conditions["Carry"]["pre"]
    code, _, err = _run(capsys, "edit", str(learned), "--add", "Lift:post:dz_table_cube:-0.01:0.2",
                        "--add", "Carry:pre:dz_table_cube:-0.01:0.2")
    assert code == 0, err
    code, out, err = _run(capsys, "check", str(learned), "--no-leave-one-out")
    assert code == 1
    assert "skipped: Lift in p01/demo0" in out
    assert len(err.splitlines()) == 1 and err.startswith("bt-learn check: Lift")
    assert "skipped" in err and "(replay)" in err


def test_check_errors_are_one_line_with_exit_2(tmp_path, learned, capsys):
    code, _, err = _run(capsys, "check", str(tmp_path / "nowhere"))
    assert code == 2 and err == f"bt-learn check: error: {tmp_path / 'nowhere'}: no such folder (check a folder " \
                                "written by bt-learn learn)\n"
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = _run(capsys, "check", str(empty))
    assert code == 2 and err.strip() == f"bt-learn check: error: {empty / 'report.json'}: no such file (check a " \
                                        "folder written by bt-learn learn)"
    (empty / "report.json").write_text("{not json")
    code, _, err = _run(capsys, "check", str(empty))
    assert code == 2 and len(err.splitlines()) == 1 and "not valid JSON" in err
    code, _, err = _run(capsys, "check", str(learned), "--bound", "1.5")
    assert code == 2 and "--bound: expected a share in [0, 1], got 1.5" in err
    for demo in (learned.parent / "dataset" / "p01").glob("*.csv"):
        demo.unlink()
    code, _, err = _run(capsys, "check", str(learned))
    assert code == 2 and len(err.splitlines()) == 1 and "is not there any more" in err and "--demos" in err


def test_check_without_a_tree_exits_1(learned, capsys):
    (learned / "tree.xml").unlink()
    report = json.loads((learned / "report.json").read_text())
    report["reason"] = "cycle"
    (learned / "report.json").write_text(json.dumps(report))
    code, out, err = _run(capsys, "check", str(learned))
    assert code == 1 and out == ""
    assert err == f"bt-learn check: {learned} has no tree to check (not built: cycle)\n"


def test_check_reads_the_demonstrations_from_demos(tmp_path, learned, capsys):
    moved = tmp_path / "moved"
    (learned.parent / "dataset").rename(moved)
    code, out, err = _run(capsys, "check", str(learned), "--demos", str(moved), "--no-leave-one-out")
    assert code == 0, err
    assert "replayed on its 4 demonstrations" in out and "leave one out" not in out
