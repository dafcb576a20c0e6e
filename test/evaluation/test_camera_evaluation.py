"""The new-scene evaluation through the camera: real rendering, real OpenCV perception, the default learner."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bt_learner_ros.cli import main
from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.evaluation.camera import CameraView, load_setup
from bt_learner_ros.simulation.camera import replayed_scenes
from bt_learner_ros.simulation.demonstrations import simulate_dataset, simulate_trajectory
from bt_learner_ros.simulation.tasks import get_task

#: the trash task's object pairs whose features the default learner's conditions use
TRASH_PAIRS = ("hand_trash", "trash_trashcan", "table_trash", "hand_trashcan")


def test_a_rendered_frame_is_perceived_as_the_exact_features_to_millimetres() -> None:
    task = get_task("trash")
    view = CameraView(load_setup("trash"), task, seed=5)
    true, _, _ = simulate_trajectory(task, 0, 0, 2)
    result = view.perceive(true[0], 0.0)
    exact = task.layout.compute(true[0])
    for pair in TRASH_PAIRS:
        index = task.feature_names.index(f"d_{pair}")
        assert abs(result.values[index] - exact[index]) < 0.005, (pair, result.values[index], exact[index])
    assert result.seen.all()


def test_perceived_demonstrations_are_the_recorded_motion_to_millimetres(tmp_path: Path) -> None:
    simulate_dataset("trash", tmp_path / "ds", participants=1, demos=1, seed=2)
    dataset = read_dataset(tmp_path / "ds")
    view = CameraView(load_setup("trash"), get_task("trash"), 1)
    recorded = dataset.of_participant("p01")[0]
    scenes = replayed_scenes(get_task("trash"), 0, 0, 2)
    assert len(scenes.t) == recorded.n_samples and list(scenes.labels) == list(recorded.actions)
    frames = range(0, recorded.n_samples, 10)  # every tenth frame: the whole reach, grasp, carry and drop
    perceived = np.array([view.perceive(scenes.positions[k], float(scenes.t[k])).values for k in frames])
    for pair in TRASH_PAIRS:
        column = recorded.feature_names.index(f"d_{pair}")
        error = np.abs(perceived[:, column] - recorded.values[list(frames), column])
        assert np.nanmedian(error) < 0.005, (pair, np.nanmedian(error))  # the recording's noise and the camera's


def test_evaluate_camera_learns_from_perceived_demonstrations_and_writes_both_rows(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    simulate_dataset("trash", tmp_path / "ds", participants=1, demos=2, seed=2)
    out = tmp_path / "ev"
    assert main(["evaluate", str(tmp_path / "ds"), "--camera", "--scenes", "1", "--out", str(out),
                 "--no-progress", "--workers", "1"]) == 0
    assert "Through the camera: trash, the default learner on p01 x 1 new scenes" in capsys.readouterr().out
    written = json.loads((out / "evaluation.json").read_text())
    assert written["settings"]["camera"] and written["settings"]["camera_participants"] == ["p01"]
    rows = {m["key"]: m for m in written["methods"]}
    assert set(rows) == {"default", "default@camera"}
    for row in rows.values():
        assert len(row["per_participant"]) == 1 and row["N_sbb"] == 1.0
        assert row["exec"] in (0.0, 1.0) and row["exec_perturbed"] in (0.0, 1.0)  # one scene each


def test_evaluate_camera_on_a_dataset_not_simulated_fails_with_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    simulate_dataset("trash", tmp_path / "ds", participants=1, demos=2, seed=2)
    task_file = tmp_path / "ds" / "task.yaml"
    task_file.write_text(task_file.read_text().replace("simulation:", "recorded_by:"))
    assert main(["evaluate", str(tmp_path / "ds"), "--camera", "--no-progress", "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert "--camera needs a simulated dataset" in err and len(err.strip().splitlines()) == 1


def test_a_watched_world_is_sensed_through_the_camera_and_seen_at_once_where_a_disturbance_put_an_object() -> None:
    from bt_learner_ros.simulation.scenes import make_scenes, scene_world

    task = get_task("trash")
    scene = make_scenes(task, 7, 1)[0]
    world = scene_world(task, scene)
    view = CameraView(load_setup("trash"), task, seed=3)
    view.watch(world)
    column = task.feature_names.index("d_table_trash")
    before = world.feature("d_table_trash")
    assert abs(before - task.layout.compute(world.positions)[column]) < 0.005
    world.step(0.1)
    world.feature("d_table_trash")
    world.perturb("move", "trash")  # the trash put elsewhere in no time
    exact = task.layout.compute(world.positions)[column]
    assert abs(exact - before) > 0.05  # it did move
    assert abs(world.feature("d_table_trash") - exact) < 0.005  # seen there at once, not held where it was
