"""``bt-learn calibrate``: what it prints and writes, videos, and one-line errors for bad input."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from charuco_views import BOARD_ARGS, write_views

from bt_learner_ros.cli import main as bt_learn
from bt_learner_ros.perception.config import load_camera
from bt_learner_ros.perception.render import write_video


@pytest.fixture(scope="module")
def view_files(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return write_views(tmp_path_factory.mktemp("views"))


def test_calibrate_prints_corners_and_error_and_writes_the_camera(view_files: list[Path], tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cam" / "camera.yaml"
    assert bt_learn(["calibrate", *map(str, view_files), *BOARD_ARGS, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"{view_files[0]}: 24 corners, 17 markers; reprojection" in printed
    assert "8 views, 640x480: RMS reprojection error" in printed and f"wrote {out}" in printed
    camera = load_camera(out)
    assert (camera.width, camera.height, camera.distortion_model) == (640, 480, "plumb_bob")
    np.testing.assert_allclose(np.diag(camera.matrix)[:2], [600.0, 605.0], rtol=0.01)


def test_calibrate_from_a_video(view_files: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    video = write_video(tmp_path / "board.avi", [cv2.imread(str(p)) for p in view_files for _ in range(2)],
                        fourcc="FFV1")
    out = tmp_path / "camera.yaml"
    assert bt_learn(["calibrate", str(video), *BOARD_ARGS, "--every", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"{video}#0: 24 corners" in printed and f"{video}#14: " in printed and f"{video}#15" not in printed
    assert "8 views, 640x480" in printed
    np.testing.assert_allclose(np.diag(load_camera(out).matrix)[:2], [600.0, 605.0], rtol=0.01)


def _one_error_line(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert bt_learn(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("bt-learn calibrate: error: ")
    return lines[0]


def test_bad_inputs_end_with_one_line(view_files: list[Path], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "camera.yaml"
    garbage = tmp_path / "broken.jpg"
    garbage.write_bytes(b"not an image" * 50)
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640), 200, np.uint8))
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), cv2.resize(cv2.imread(str(view_files[0])), (320, 240)))
    good = list(map(str, view_files))
    cases = [
        ([str(garbage), *good], f"{garbage}: cannot decode as an image"),
        ([str(tmp_path / "missing.jpg")], f"{tmp_path / 'missing.jpg'}: no such image file"),
        ([str(blank), str(blank)], "no ChArUco board (5x7 squares, DICT_6X6_250) found in any of the 2 images"),
        ([*good[:2], str(blank)], "too few views: 2 of 3 images show at least 6 non-collinear board corners; "
                                  "need at least 3"),
        ([*good[:3], str(small)], f"{small}: 320x240 pixels but {good[0]} is 640x480"),
    ]
    for images, expected in cases:
        assert expected in _one_error_line(["calibrate", *images, *BOARD_ARGS, "--out", str(out)], capsys)
    board = BOARD_ARGS[:3] + ["5by7"] + BOARD_ARGS[4:]
    assert "--squares: expected COLUMNSxROWS such as 5x7, got '5by7'" in _one_error_line(
        ["calibrate", *good, *board, "--out", str(out)], capsys)
    board = BOARD_ARGS[:7] + ["0.05"] + BOARD_ARGS[8:]
    assert "expected 0 < marker length < square length" in _one_error_line(
        ["calibrate", *good, *board, "--out", str(out)], capsys)
    board = BOARD_ARGS[:-1] + ["DICT_4X4_10"]
    assert "unknown ArUco dictionary 'DICT_4X4_10'" in _one_error_line(
        ["calibrate", *good, *board, "--out", str(out)], capsys)
    assert "--every: expected a positive number of frames, got 0" in _one_error_line(
        ["calibrate", *good, *BOARD_ARGS, "--every", "0", "--out", str(out)], capsys)
    assert not out.exists()


def test_bad_input_has_no_traceback(tmp_path: Path) -> None:
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640), 200, np.uint8))
    result = subprocess.run([sys.executable, "-m", "bt_learner_ros.cli", "calibrate", str(blank), *BOARD_ARGS,
                             "--out", str(tmp_path / "c.yaml")], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "bt-learn calibrate: error: no ChArUco board (5x7 squares, DICT_6X6_250) found in any of the 1 images; "
        "check --squares and --dictionary"]
