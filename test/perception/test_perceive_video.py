"""``bt-learn perceive`` on rendered videos: the features of every frame; bad inputs end with one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bt_learner_ros.cli import main as bt_learn
from bt_learner_ros.data.dataset import parse_demonstration
from bt_learner_ros.perception.errors import VideoError
from bt_learner_ros.perception.render import MarkerRenderer, facing_pose, write_video
from bt_learner_ros.perception.video import VideoSource
from perception_scenes import (
    CAMERA_YAML,
    MARKERS_WITH_REFERENCE_YAML,
    make_markers,
    reference_scene,
    true_positions,
    write,
)

REPO = Path(__file__).resolve().parents[2]
BT_LEARN = REPO / "install" / "bt_learner_ros" / "lib" / "bt_learner_ros" / "bt-learn"


def moving_hand_video(path: Path, renderer: MarkerRenderer, n: int = 8, fourcc: str = "MJPG") -> list[list]:
    """The reference scene with the hand moving 1 cm right per frame (the trash leaves after 5 frames)."""
    scenes = []
    for k in range(n):
        table, hand, trash = reference_scene()
        hand = facing_pose(0, hand.translation + [0.01 * k, 0.0, 0.0], 0.06, tilt_x=0.2)
        scenes.append([table, hand] + ([trash] if k < 5 else []))
    rng = np.random.default_rng(1)
    write_video(path, (renderer.render(s, 0.6, 2.0, rng) for s in scenes), fps=20.0, fourcc=fourcc)
    return scenes


@pytest.mark.parametrize("fourcc", ["MJPG", "FFV1"])
def test_perceive_writes_features_of_every_frame(tmp_path: Path, renderer: MarkerRenderer, fourcc: str,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    video = tmp_path / "demo.avi"
    scenes = moving_hand_video(video, renderer, fourcc=fourcc)
    camera, markers = write(tmp_path / "camera.yaml", CAMERA_YAML), write(tmp_path / "markers.yaml",
                                                                         MARKERS_WITH_REFERENCE_YAML)
    out = tmp_path / "out" / "features.csv"
    code = bt_learn(["perceive", str(video), "--camera", str(camera), "--markers", str(markers), "--out", str(out),
                     "--action", "Reach", "--debug-video", str(tmp_path / "debug.avi")])
    assert code == 0
    assert "8 frames" in capsys.readouterr().out
    demo = parse_demonstration(out.read_text(), out)
    assert demo.t.tolist() == pytest.approx([k / 20.0 for k in range(8)])
    assert set(demo.actions) == {"Reach"}
    assert demo.feature_names[:4] == ["d_hand_trash", "dx_hand_trash", "dy_hand_trash", "dz_hand_trash"]
    config = make_markers(marker_lengths={10: 0.10}, reference=10)
    truth = np.array([config.layout().compute(true_positions(s, config)) for s in scenes])
    d = demo.feature("d_hand_trash")
    assert np.all(np.abs(d[:5] - truth[:5, 0]) < 0.005)  # MJPG compression included
    assert np.isnan(d[5:]).all()  # the trash left (hold_time 0)
    assert np.isnan(demo.feature("d_hand_trashcan")).all()
    assert len(list(VideoSource(tmp_path / "debug.avi"))) == 8


def test_unreadable_video_ends_with_one_line(tmp_path: Path) -> None:
    garbage = tmp_path / "broken.avi"
    garbage.write_bytes(b"this is not a video" * 100)
    camera = write(tmp_path / "camera.yaml", CAMERA_YAML)
    markers = write(tmp_path / "markers.yaml", MARKERS_WITH_REFERENCE_YAML)
    for video in (garbage, tmp_path / "missing.avi"):
        result = subprocess.run([str(BT_LEARN), "perceive", str(video), "--camera", str(camera), "--markers",
                                 str(markers), "--out", str(tmp_path / "f.csv")], capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"bt-learn perceive: error: {video}: "), result.stderr
    assert not (tmp_path / "f.csv").exists()
    with pytest.raises(VideoError, match="cannot"):
        VideoSource(garbage)


def test_bad_config_files_end_with_one_line_naming_file_and_key(tmp_path: Path, renderer: MarkerRenderer) -> None:
    video = tmp_path / "demo.avi"
    moving_hand_video(video, renderer, n=2)
    good_camera = write(tmp_path / "camera.yaml", CAMERA_YAML)
    good_markers = write(tmp_path / "markers.yaml", MARKERS_WITH_REFERENCE_YAML)
    bad_markers = write(tmp_path / "bad_markers.yaml", MARKERS_WITH_REFERENCE_YAML.replace("DICT_4X4_50", "DICT_X"))
    bad_camera = write(tmp_path / "bad_camera.yaml", CAMERA_YAML.replace("image_width: 640", "image_width: wide"))
    small_camera = write(tmp_path / "small.yaml", CAMERA_YAML.replace("640", "320"))
    cases = [(good_camera, bad_markers, f"{bad_markers}: key 'dictionary'"),
             (bad_camera, good_markers, f"{bad_camera}: key 'image_width'"),
             (small_camera, good_markers, "image is 640x480 pixels but the camera is 320x480")]
    for camera, markers, expected in cases:
        argv = ["perceive", str(video), "--camera", str(camera), "--markers", str(markers), "--out",
                str(tmp_path / "f.csv")]
        result = subprocess.run([sys.executable, "-m", "bt_learner_ros.cli", *argv], capture_output=True, text=True,
                                timeout=60)
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], result.stderr


def test_write_video_refuses_nothing(tmp_path: Path) -> None:
    with pytest.raises(VideoError, match="no frames"):
        write_video(tmp_path / "empty.avi", [])
