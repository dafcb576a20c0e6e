"""data/dataset.py: the demonstration CSV contract, read and written; every bad file a DatasetError naming it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bt_learner_ros.data.dataset import (
    Demonstration,
    action_sequence,
    common_feature_names,
    csv_header,
    csv_row,
    demonstration_csv,
    demonstration_files,
    format_value,
    parse_demonstration,
    read_dataset,
    read_demonstration,
    write_demonstration,
)
from bt_learner_ros.data.task import NecessaryCondition, TaskSpec, write_task
from bt_learner_ros.errors import ConfigError, DatasetError

CSV = "t,action,d_a_b,dz_a_b\n0.0,Reach,0.5,\n0.1,Reach,0.25,0.125\n0.2,,nan,-0.001\n"


def _demo() -> Demonstration:
    return parse_demonstration(CSV, Path("p01/demo1.csv"), "p01", "demo1")


def test_parse_reads_times_labels_and_values_with_empty_and_nan_as_unobserved() -> None:
    demo = _demo()
    assert demo.label == "p01/demo1" and demo.n_samples == 3
    assert demo.t.tolist() == [0.0, 0.1, 0.2]
    assert demo.actions.tolist() == ["Reach", "Reach", ""]
    assert demo.feature_names == ["d_a_b", "dz_a_b"]
    assert demo.values.shape == (3, 2)
    assert demo.feature("d_a_b")[:2].tolist() == [0.5, 0.25] and math.isnan(demo.feature("d_a_b")[2])
    assert math.isnan(demo.values[0, 1]) and demo.values[2, 1] == -0.001


def test_write_then_read_gives_the_same_demonstration_bit_for_bit(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    values = rng.normal(0, 0.3, (50, 3))
    values[[3, 17], [0, 2]] = np.nan
    demo = Demonstration("p02", "demo7", np.cumsum(rng.uniform(0.01, 0.05, 50)), ["Grasp"] * 20 + ["Drop"] * 30,
                         ["d_x_y", "dx_x_y", "dy_x_y"], values)
    path = write_demonstration(demo, tmp_path / "p02" / "demo7.csv")
    back = read_demonstration(path)
    assert (back.participant, back.name, back.source) == ("p02", "demo7", str(path))
    assert np.array_equal(back.t, demo.t)  # repr round-trips floats exactly
    assert np.array_equal(back.values, demo.values, equal_nan=True)
    assert back.actions.tolist() == demo.actions.tolist()


def test_format_value_is_the_exact_repr_or_empty_for_nan() -> None:
    assert format_value(0.1) == "0.1"
    assert format_value(np.float64(-1e-05)) == "-1e-05"
    assert format_value(math.nan) == ""
    assert demonstration_csv(_demo()).splitlines()[1] == "0.0,Reach,0.5,"
    assert csv_header(["d_a_b"]) == ["t", "action", "d_a_b"]
    assert csv_row(np.float64(0.25), "Grasp", [1.0, math.nan, np.float64(-2e-3)]) == ["0.25", "Grasp", "1.0", "",
                                                                                      "-0.002"]


@pytest.mark.parametrize(("text", "expected"), [
    ("", "demo1.csv: empty file, expected a header with columns t, action, <features>"),
    ("time,action,d\n0,A,1\n", "demo1.csv: missing column 't' (header is time, action, d)"),
    ("t,action,d,d\n0,A,1,1\n", "demo1.csv: duplicate columns ['d']"),
    ("t,action,d\n0,A\n", "demo1.csv: row 2: expected 3 cells, got 2"),
    ("t,action,d\n,A,1\n", "demo1.csv: row 2: column 't' is empty"),
    ("t,action,d\n0,A,1\n0,A,2\n", "demo1.csv: column 't' must be strictly increasing; row 3 has t=0.0 after t=0.0"),
    ("t,action,d\n0,,1\n", "demo1.csv: no sample carries an action label"),
    ("t,action,d\n", "demo1.csv: no samples"),
    ("t,action,d\n0,A,one\n", "demo1.csv: row 2, column 'd': expected a number, got 'one'"),
    ("t,action,d\ninf,A,1\n", "demo1.csv: row 2, column 't': expected a finite number, got 'inf'"),
    ("t,action,d\n0,A,-Infinity\n", "demo1.csv: row 2, column 'd': expected a finite number of metres, at most 1e+06 "
                                   "in magnitude, got '-Infinity'"),
    ("t,action,d\n0,A,1e308\n", "column 'd': expected a finite number of metres, at most 1e+06 in magnitude, got "
                                "'1e308'"),
    ("t,action,d\n0,A," + "1" * 200_000 + "\n", "demo1.csv: line 2: not valid CSV (field larger than field limit"),
], ids=lambda value: repr(value[:24]))
def test_every_broken_file_is_a_dataset_error_naming_it(text: str, expected: str) -> None:
    with pytest.raises(DatasetError) as info:
        parse_demonstration(text, Path("p01/demo1.csv"))
    assert expected in str(info.value)
    assert "\n" not in str(info.value)


def test_feature_values_up_to_a_thousand_km_and_large_times_are_accepted() -> None:
    demo = parse_demonstration("t,action,d\n1.7e9,A,1e6\n1.8e9,A,-999999.5\n", Path("x.csv"))
    assert demo.values[:, 0].tolist() == [1e6, -999999.5] and demo.t.tolist() == [1.7e9, 1.8e9]


def test_a_file_that_is_not_utf8_names_the_file_and_the_byte(tmp_path: Path) -> None:
    path = tmp_path / "p01" / "bad.csv"
    path.parent.mkdir()
    path.write_bytes(b"t,action\n\x89PNG")
    with pytest.raises(DatasetError, match=r"bad\.csv: not a UTF-8 text file \(byte 0x89 at offset 9\)"):
        read_demonstration(path)


def test_read_dataset_finds_participants_skips_hidden_files_and_reads_task_yaml(tmp_path: Path) -> None:
    for participant in ("p02", "p01"):
        (tmp_path / participant).mkdir()
        (tmp_path / participant / "demo1.csv").write_text(CSV)
    (tmp_path / "p01" / ".partial.csv").write_text("garbage")
    (tmp_path / ".recording").mkdir()
    (tmp_path / ".recording" / "x.csv").write_text("garbage")
    write_task(TaskSpec("tiny", "cube placed", [NecessaryCondition("Reach", "pre", "d_a_b")],
                        {"baseline_features": ["d_a_b"]}), tmp_path / "task.yaml")
    dataset = read_dataset(tmp_path)
    assert dataset.participants() == ["p01", "p02"]
    assert [d.label for d in dataset.demonstrations] == ["p01/demo1", "p02/demo1"]
    assert [p.relative_to(tmp_path).as_posix() for p in demonstration_files(tmp_path)] == ["p01/demo1.csv",
                                                                                          "p02/demo1.csv"]
    assert dataset.task is not None and dataset.task.necessary_conditions == [NecessaryCondition("Reach", "pre",
                                                                                                 "d_a_b")]
    assert dataset.task.baseline_features() == ["d_a_b"]
    one = read_dataset(tmp_path / "p01")  # one participant's folder: task.yaml one level up
    assert one.participants() == ["p01"] and one.task is not None and one.task.name == "tiny"


def test_read_dataset_of_an_empty_or_missing_folder_is_a_dataset_error(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="no demonstration CSV files found"):
        read_dataset(tmp_path)
    with pytest.raises(DatasetError, match="not a folder of demonstrations"):
        read_dataset(tmp_path / "missing")


def test_malformed_baseline_features_of_task_yaml_name_the_file(tmp_path: Path) -> None:
    (tmp_path / "p01").mkdir()
    (tmp_path / "p01" / "demo1.csv").write_text(CSV)
    (tmp_path / "task.yaml").write_text("baseline_features: d_a_b\n")
    with pytest.raises(ConfigError, match=r"task\.yaml: baseline_features must be a list of feature names, got "
                                          r"'d_a_b'"):
        read_dataset(tmp_path).task.baseline_features()


def test_action_sequence_collapses_repeats_and_skips_unlabelled_samples() -> None:
    assert action_sequence(["", "A", "A", "", "B", "B", "A"]) == ["A", "B", "A"]
    assert action_sequence([]) == []


def test_common_feature_names_keep_the_first_demonstrations_order() -> None:
    first = parse_demonstration("t,action,c,a,b\n0,A,1,1,1\n", Path("1.csv"))
    second = parse_demonstration("t,action,b,c\n0,A,1,1\n", Path("2.csv"))
    assert common_feature_names([first, second]) == ["c", "b"]
    assert common_feature_names([]) == []
