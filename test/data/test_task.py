"""data/task.py: task.yaml written and read back; every malformed entry a ConfigError naming the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_learner_ros.data.task import NecessaryCondition, TaskSpec, read_task, write_task
from bt_learner_ros.errors import ConfigError


def test_task_yaml_round_trips_with_its_extra_keys(tmp_path: Path) -> None:
    task = TaskSpec("trash", "trash in the can", [NecessaryCondition("Grasp", "pre", "d_hand_trash"),
                                                  NecessaryCondition("Drop", "post", "d_trash_can")],
                    {"baseline_features": ["d_hand_trash"], "jitter": {"copies": 4, "sigma": 0.004}})
    path = write_task(task, tmp_path / "task.yaml")
    back = read_task(path)
    assert back == task and back.source == str(path)
    assert back.baseline_features() == ["d_hand_trash"] and back.extra["jitter"] == {"copies": 4, "sigma": 0.004}


def test_an_empty_file_is_an_empty_task(tmp_path: Path) -> None:
    (tmp_path / "task.yaml").write_text("")
    assert read_task(tmp_path / "task.yaml") == TaskSpec()
    assert TaskSpec().baseline_features() is None


@pytest.mark.parametrize(("text", "message"), [
    ("[1, 2]", "expected a mapping at top level, got list"),
    ("a: [", "cannot read task file"),
    ("necessary_conditions: [{action: A, kind: pre}]", r"necessary_conditions\[0\] needs action, kind and feature"),
    ("necessary_conditions: [{action: A, kind: during, feature: d}]",
     r"necessary_conditions\[0\]\.kind must be pre or post, got 'during'"),
])
def test_malformed_task_files_are_config_errors_naming_the_file(tmp_path: Path, text: str, message: str) -> None:
    (tmp_path / "task.yaml").write_text(text)
    with pytest.raises(ConfigError, match=rf"task\.yaml: {message}"):
        read_task(tmp_path / "task.yaml")


def test_a_missing_task_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read task file"):
        read_task(tmp_path / "none.yaml")
