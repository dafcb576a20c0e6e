"""``bt-learn calibrate``: ChArUco calibration on synthetic views of known intrinsics and on real photos."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from bt_learner_ros.cli import main as bt_learn
from bt_learner_ros.perception.board_photos import load_board_photos, measure_distances
from bt_learner_ros.perception.calibration import CharucoSpec, calibrate_views, detect_views, read_images
from bt_learner_ros.perception.config import load_camera
from bt_learner_ros.perception.render import rotation_xyz, write_video

PHOTOS = Path(__file__).resolve().parents[2].parent / "shared" / "realdata" / "charuco_photos"
SPEC = CharucoSpec((5, 7), 0.04, 0.02, "DICT_6X6_250")
#: The synthetic camera: 640x480, fx 600, fy 605, principal point off-centre, no distortion.
K = np.array([[600.0, 0.0, 330.0], [0.0, 605.0, 235.0], [0.0, 0.0, 1.0]])
BOARD_ARGS = ["--board", "charuco", "--squares", "5x7", "--square-length", "0.04", "--marker-length", "0.02",
              "--dictionary", "DICT_6X6_250"]


def board_view(tilt_x: float, tilt_y: float, spin: float, offset: tuple[float, float] = (0.0, 0.0),
               depth: float = 0.45) -> np.ndarray:
    """The 5x7 board (0.2 x 0.28 m) seen by camera K at ``depth`` metres, tilted (radians), as a BGR image."""
    pixels_per_metre = 2500.0
    width, height = 0.2, 0.28
    picture = SPEC.board().generateImage((int(width * pixels_per_metre), int(height * pixels_per_metre)), marginSize=0)
    picture = cv2.copyMakeBorder(picture, 60, 60, 60, 60, cv2.BORDER_CONSTANT, value=255)  # white paper around
    margin = 60 / pixels_per_metre
    corners = np.array([[-margin, -margin], [width + margin, -margin], [width + margin, height + margin],
                        [-margin, height + margin]])
    # board frame: x right, y down on the paper, z into it; centred, rotated, pushed to depth
    rotation = rotation_xyz(tilt_x, tilt_y, spin)
    points = np.column_stack([corners - [width / 2, height / 2], np.zeros(4)]) @ rotation.T + [*offset, depth]
    projected = points @ K.T
    destination = (projected[:, :2] / projected[:, 2:]).astype(np.float32)
    n_y, n_x = picture.shape
    source = np.array([[0, 0], [n_x, 0], [n_x, n_y], [0, n_y]], dtype=np.float32) - 0.5
    homography = cv2.getPerspectiveTransform(source, destination)
    image = cv2.warpPerspective(picture, homography, (640, 480), flags=cv2.INTER_AREA, borderValue=128)
    image = cv2.GaussianBlur(image, (0, 0), 0.6)
    return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)


VIEWS = [(0.0, 0.0, 0.0), (0.5, 0.0, 0.1, (0.08, 0.05)), (-0.5, 0.1, -0.1, (-0.08, -0.05)),
         (0.0, 0.5, 0.2, (0.08, -0.05)), (0.1, -0.5, 0.0, (-0.08, 0.05)), (0.4, 0.4, 1.57),
         (-0.4, -0.3, 0.3, (0.0, 0.06)), (0.3, -0.4, -0.2, (0.0, -0.06))]


@pytest.fixture(scope="module")
def view_files(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("views")
    paths = []
    for k, angles in enumerate(VIEWS):
        path = folder / f"view_{k}.png"
        cv2.imwrite(str(path), board_view(*angles))
        paths.append(path)
    return paths


def test_calibration_recovers_known_intrinsics(view_files: list[Path], tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cam" / "camera.yaml"
    assert bt_learn(["calibrate", *map(str, view_files), *BOARD_ARGS, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"{view_files[0]}: 24 corners, 17 markers; reprojection" in printed
    assert "8 views, 640x480: RMS reprojection error" in printed
    camera = load_camera(out)
    assert (camera.width, camera.height, camera.distortion_model) == (640, 480, "plumb_bob")
    np.testing.assert_allclose(np.diag(camera.matrix)[:2], [600.0, 605.0], rtol=0.01)
    np.testing.assert_allclose(camera.matrix[:2, 2], [330.0, 235.0], atol=3.0)
    # no lens distortion was rendered: where the views saw the board, undistorting moves points < 0.5 pixel
    seen = np.array([[[120.0, 90.0]], [[520.0, 100.0]], [[320.0, 240.0]], [[500.0, 400.0]]])
    undistorted = cv2.undistortPoints(seen, camera.matrix, camera.distortion, P=camera.matrix)
    assert np.abs(undistorted - seen).max() < 0.5


def test_calibration_from_a_video(view_files: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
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


@pytest.mark.skipif(not (PHOTOS / "board.json").is_file(),
                    reason=f"real board photos absent: {PHOTOS} (shared/realdata beside the repository)")
def test_real_photos_reproduce_the_published_calibration(tmp_path: Path) -> None:
    photos = load_board_photos(PHOTOS)
    spec = CharucoSpec(photos.squares, photos.square_length, photos.marker_length, photos.dictionary)
    views, size = detect_views(read_images(sorted(PHOTOS.glob("img_*.jpg"))), spec)
    calibration = calibrate_views(views, size, spec)
    ours, published = calibration.camera, photos.camera
    assert [v.n_corners for v in views] == [24, 24, 24, 24]
    np.testing.assert_allclose(np.diag(ours.matrix)[:2], np.diag(published.matrix)[:2], rtol=0.02)
    np.testing.assert_allclose(ours.matrix[:2, 2], published.matrix[:2, 2], atol=5.0)
    assert calibration.rms == pytest.approx(0.182, abs=0.1)
    # distances measured through our calibration are as accurate as through the published one
    with_ours = measure_distances(photos, photos.markers(), ours).errors * 1000.0
    with_published = measure_distances(photos, photos.markers(), published).errors * 1000.0
    assert np.median(with_ours) <= np.median(with_published) + 0.1
    assert np.percentile(with_ours, 95) <= np.percentile(with_published, 95) + 0.2
    assert np.median(with_ours) <= 1.5 and np.percentile(with_ours, 95) <= 5.0
