"""learning/from_folder.py: which demonstrations a learn request names, and learning from a recorder's folder."""

from __future__ import annotations

from pathlib import Path

import pytest
from tiny_world import demonstrations

from bt_learner_ros.data.dataset import write_demonstration
from bt_learner_ros.data.task import TaskSpec, write_task
from bt_learner_ros.errors import LearnRequestError
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.from_folder import learn_from_folder, select_demonstrations


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    demos = demonstrations(4, seed=1)
    for participant, group in (("alice", demos[:2]), ("bob", demos[2:])):
        for index, demo in enumerate(group):
            write_demonstration(demo, tmp_path / participant / f"demo_00{index + 1}.csv")
    return tmp_path


def test_a_selection_names_demonstrations_or_whole_participants(folder: Path) -> None:
    def labels(selection: list[str]) -> list[str]:
        return [d.label for d in select_demonstrations(folder, selection)]

    assert labels([]) == ["alice/demo_001", "alice/demo_002", "bob/demo_001", "bob/demo_002"]
    assert labels(["bob"]) == ["bob/demo_001", "bob/demo_002"]
    assert labels(["/alice/demo_002/", "bob/demo_001"]) == ["alice/demo_002", "bob/demo_001"]
    assert labels(["alice", "alice/demo_001"]) == ["alice/demo_001", "alice/demo_002"]  # each once


def test_a_request_naming_nothing_usable_is_a_learn_request_error(folder: Path, tmp_path: Path) -> None:
    with pytest.raises(LearnRequestError, match=r"unknown demonstration 'carol'; .* has alice/demo_001, "):
        select_demonstrations(folder, ["carol"])
    with pytest.raises(LearnRequestError, match="folder .* does not exist"):
        select_demonstrations(tmp_path / "missing", [])
    (tmp_path / "empty").mkdir()
    with pytest.raises(LearnRequestError, match="no demonstrations in"):
        select_demonstrations(tmp_path / "empty", [])


def test_the_baseline_takes_its_features_from_the_folders_task_yaml(folder: Path) -> None:
    write_task(TaskSpec(extra={"baseline_features": ["dz_table_cube", "d_hand_cube"]}), folder / "task.yaml")
    result, labels = learn_from_folder(folder, ["alice"], LearnConfig(selector="baseline"))
    assert labels == ["alice/demo_001", "alice/demo_002"]
    assert result.features_selected == ["d_hand_cube", "dz_table_cube"]  # in column order
    given, _ = learn_from_folder(folder, ["alice"], LearnConfig(selector="baseline", baseline_features=["d_hand_cube"]))
    assert given.features_selected == ["d_hand_cube"]
