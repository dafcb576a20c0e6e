"""``bt-learn learn``: outputs, exit codes, and one-line errors naming the file and the problem."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tiny_world import demonstrations

from bt_learner_ros import cli
from bt_learner_ros.data.dataset import write_demonstration
from bt_learner_ros.data.task import NecessaryCondition, TaskSpec, write_task


@pytest.fixture()
def demos_dir(tmp_path: Path) -> Path:
    root = tmp_path / "dataset" / "p01"
    for demo in demonstrations(6, seed=0):
        write_demonstration(demo, root / f"{demo.name}.csv")
    write_task(TaskSpec(name="tiny", necessary_conditions=[NecessaryCondition("Place", "pre", "dz_table_cube")],
                        extra={"baseline_features": ["d_hand_cube", "dz_table_cube", "dx_cube_target"]}),
               root.parent / "task.yaml")
    return root


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_learn_writes_tree_conditions_and_report(demos_dir, tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, _ = _run(capsys, "learn", str(demos_dir), "--selector", "vca", "--threshold", "-0.001",
                           "--preselect", "none", "--out", str(out))
    assert code == 0
    report = json.loads((out / "report.json").read_text())
    assert report["built"] and report["selector"] == "vca" and report["threshold"] == -0.001
    assert report["actions"] == ["Reach", "Lift", "Carry", "Place", "Release"]
    assert (out / "tree.xml").read_text().startswith('<root BTCPP_format="4" main_tree_to_execute="MainTree">')
    assert set(json.loads((out / "conditions.json").read_text())) == set(report["actions"])
    assert f"built a tree of {report['n_nodes']} nodes" in stdout


def test_baseline_takes_its_features_from_task_yaml_or_the_option(demos_dir, tmp_path, capsys):
    code, _, _ = _run(capsys, "learn", str(demos_dir), "--selector", "baseline", "--out", str(tmp_path / "a"))
    assert code == 0
    report = json.loads((tmp_path / "a" / "report.json").read_text())
    assert report["features_selected"] == ["d_hand_cube", "dz_table_cube", "dx_cube_target"]
    code, _, _ = _run(capsys, "learn", str(demos_dir), "--selector", "baseline", "--baseline-features",
                      "dz_table_cube", "--out", str(tmp_path / "b"))
    assert json.loads((tmp_path / "b" / "report.json").read_text())["features_selected"] == ["dz_table_cube"]


def test_not_built_exits_1_with_the_reason_and_still_writes_the_report(demos_dir, tmp_path, capsys):
    out = tmp_path / "out"
    # the paper's steps: nothing selected is nothing (by default each action would get its effect)
    code, _, stderr = _run(capsys, "learn", str(demos_dir), "--selector", "vad", "--threshold", "1e-12", "--paper",
                           "--out", str(out))
    assert code == 1
    assert stderr == "bt-learn learn: tree not built: empty goal: no post-condition was selected for the last action\n"
    assert json.loads((out / "report.json").read_text())["built"] is False
    assert not (out / "tree.xml").exists()


def _one_line_error(capsys, demos_dir: Path, tmp_path: Path, *extra: str) -> str:
    code, _, stderr = _run(capsys, "learn", str(demos_dir), "--out", str(tmp_path / "out"), *extra)
    assert code == 2
    assert stderr.count("\n") == 1 and stderr.startswith("bt-learn learn: error: ")
    return stderr


def _rewrite(path: Path, edit) -> None:
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")


@pytest.mark.parametrize(("edit", "expected"), [
    (lambda lines: [",".join(c for i, c in enumerate(line.split(",")) if i != 0) for line in lines],
     "demo2.csv: missing column 't'"),
    (lambda lines: [lines[0].replace("action", "label"), *lines[1:]], "demo2.csv: missing column 'action'"),
    (lambda lines: [*lines[:5], lines[5].rsplit(",", 1)[0] + ",abc", *lines[6:]],
     "demo2.csv: row 6, column 'dz_table_lamp': expected a number, got 'abc'"),
    (lambda lines: [*lines[:5], "0.0" + lines[5][lines[5].index(","):], *lines[6:]],
     "demo2.csv: column 't' must be strictly increasing"),
    (lambda lines: [lines[0], *(line.split(",", 1)[0] + ",," + line.split(",", 2)[2] for line in lines[1:])],
     "demo2.csv: no sample carries an action label"),
    (lambda lines: [lines[0], *(",".join(line.split(",")[:-1] + [""]) for line in lines[1:])],
     "p01/demo2.csv: feature(s) dz_table_lamp never observed"),
    (lambda lines: [lines[0], *(line.replace(",Release,", ",,") for line in lines[1:])],
     "p01/demo2.csv: the demonstrations do not end in a common goal: p01/demo2 ends with Place, "
     "without the effect of Release"),
])
def test_bad_input_exits_2_naming_file_and_problem(demos_dir, tmp_path, capsys, edit, expected):
    _rewrite(demos_dir / "demo2.csv", edit)
    assert expected in _one_line_error(capsys, demos_dir, tmp_path)


def test_a_single_demonstration_is_too_few_for_a_variance_method(demos_dir, tmp_path, capsys):
    for path in sorted(demos_dir.glob("*.csv"))[1:]:
        path.unlink()
    stderr = _one_line_error(capsys, demos_dir, tmp_path, "--selector", "ssd")
    expected = f"selector ssd compares demonstrations and needs at least 2, got 1 ({demos_dir / 'demo0.csv'})"
    assert expected in stderr


@pytest.mark.parametrize("cell", ["inf", "-inf", "1e308", "-2e6"])
def test_a_feature_value_that_is_not_a_finite_measurement_exits_2_naming_file_row_and_column(
        demos_dir, tmp_path, capsys, cell):
    _rewrite(demos_dir / "demo2.csv", lambda lines: [*lines[:5], lines[5].rsplit(",", 1)[0] + "," + cell, *lines[6:]])
    stderr = _one_line_error(capsys, demos_dir, tmp_path)
    assert (f"demo2.csv: row 6, column 'dz_table_lamp': expected a finite number of metres, at most 1e+06 in "
            f"magnitude, got '{cell}'") in stderr


def test_a_file_that_is_not_utf8_exits_2_naming_it(demos_dir, tmp_path, capsys):
    (demos_dir / "demo9.csv").write_bytes(b"t,action,d\n0.0,Reach,\xff\xfe\n")
    stderr = _one_line_error(capsys, demos_dir, tmp_path)
    # 11 + 10 bytes before the first bad one
    assert f"{demos_dir / 'demo9.csv'}: not a UTF-8 text file (byte 0xff at offset 21)" in stderr


def test_out_naming_an_existing_file_exits_2_naming_it(demos_dir, tmp_path, capsys):
    (tmp_path / "out").write_text("not a folder\n")
    stderr = _one_line_error(capsys, demos_dir, tmp_path)
    assert stderr == (f"bt-learn learn: error: {tmp_path / 'out'}: exists and is not a folder; expected an output "
                      "folder\n")
    assert (tmp_path / "out").read_text() == "not a folder\n"  # left as it was


def test_out_below_an_existing_file_exits_2_naming_the_file_in_the_way(demos_dir, tmp_path, capsys):
    (tmp_path / "file").write_text("")
    code, _, stderr = _run(capsys, "learn", str(demos_dir), "--out", str(tmp_path / "file" / "out"))
    assert code == 2
    assert stderr == (f"bt-learn learn: error: {tmp_path / 'file' / 'out'}: cannot be created: {tmp_path / 'file'} "
                      "is a file; expected an output folder\n")


def test_a_grasp_labelled_as_the_drop_is_a_one_line_error_naming_the_demonstration_and_nothing_is_written(
        tmp_path, capsys):
    # one simulated trash demonstration whose Grasp-Trash label was replaced by Drop-Trash: the "drop" that
    # is really a grasp changes nothing the way the real drops do (it used to give a tree of one condition
    # that already held at the start, which "succeeds" doing nothing)
    from bt_learner_ros.simulation.demonstrations import simulate_dataset

    simulate_dataset("trash", tmp_path / "dataset", participants=1, demos=3, seed=21)
    demo = tmp_path / "dataset" / "p01" / "demo1.csv"
    demo.write_text(demo.read_text().replace(",Grasp-Trash,", ",Drop-Trash,"))
    code, _, stderr = _run(capsys, "learn", str(demo.parent), "--out", str(tmp_path / "out"))
    assert code == 2
    assert stderr.count("\n") == 1
    assert stderr.startswith(f"bt-learn learn: error: {demo}: Drop-Trash has no consistent observable effect")
    assert "at its start in p01/demo1" in stderr
    assert not (tmp_path / "out").exists()
