"""ChArUco calibration (perception/calibration.py): synthetic views of known intrinsics, and the real photos."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from charuco_views import SPEC, VIEWS, board_view, write_views

from bt_learner_ros.errors import ConfigError
from bt_learner_ros.perception.board_photos import load_board_photos, measure_distances
from bt_learner_ros.perception.calibration import (
    CharucoSpec,
    calibrate_views,
    detect_views,
    parse_squares,
    read_images,
    write_camera_yaml,
)
from bt_learner_ros.perception.config import load_camera
from bt_learner_ros.perception.errors import CalibrationError, ImageError

PHOTOS = Path(__file__).resolve().parents[1] / "data" / "charuco_photos"


def test_known_intrinsics_are_recovered_and_written_as_camera_info(tmp_path: Path) -> None:
    views, size = detect_views(read_images(write_views(tmp_path)), SPEC)
    assert size == (640, 480) and views[0].n_corners == 24 and views[0].markers == 17
    calibration = calibrate_views(views, size, SPEC, name="webcam")
    assert calibration.used.all() and calibration.rms < 0.3
    camera = load_camera(write_camera_yaml(calibration.camera, tmp_path / "out" / "camera.yaml"))
    np.testing.assert_allclose(np.diag(camera.matrix)[:2], [600.0, 605.0], rtol=0.01)
    np.testing.assert_allclose(camera.matrix[:2, 2], [330.0, 235.0], atol=3.0)
    # no lens distortion was rendered: where the views saw the board, undistorting moves points < 0.5 pixel
    seen = np.array([[[120.0, 90.0]], [[520.0, 100.0]], [[320.0, 240.0]], [[500.0, 400.0]]])
    undistorted = cv2.undistortPoints(seen, camera.matrix, camera.distortion, P=camera.matrix)
    assert np.abs(undistorted - seen).max() < 0.5
    written = yaml.safe_load((tmp_path / "out" / "camera.yaml").read_text())
    assert written["camera_name"] == "webcam" and written["distortion_model"] == "plumb_bob"
    assert written["projection_matrix"]["data"][:3] == pytest.approx(camera.matrix[0].tolist())


def test_views_without_enough_corners_are_not_used(tmp_path: Path) -> None:
    blank = np.full((480, 640), 200, np.uint8)
    images = [(f"view_{k}", cv2.cvtColor(board_view(*angles), cv2.COLOR_BGR2GRAY)) for k, angles in enumerate(VIEWS)]
    views, size = detect_views([*images[:4], ("blank", blank)], SPEC)
    calibration = calibrate_views(views, size, SPEC)
    assert calibration.used.tolist() == [True, True, True, True, False]
    assert views[-1].n_corners == 0 and calibration.per_view_rms.shape == (4,)
    with pytest.raises(CalibrationError, match="too few views: 2 of 3 images"):
        calibrate_views(views[:2] + views[-1:], size, SPEC)
    with pytest.raises(CalibrationError, match="no ChArUco board .* found in any of the 1 images"):
        calibrate_views(views[-1:], size, SPEC)
    with pytest.raises(ImageError, match="small: 320x240 pixels but view_0 is 640x480"):
        detect_views([images[0], ("small", cv2.resize(blank, (320, 240)))], SPEC)


def test_board_parameters_are_checked() -> None:
    assert parse_squares("5x7") == (5, 7)
    with pytest.raises(ConfigError, match="--squares: expected COLUMNSxROWS"):
        parse_squares("5 by 7")
    assert CharucoSpec((5, 7), 0.04, 0.02, "DICT_4X4_50").board().getChessboardSize() == (5, 7)
    with pytest.raises(ConfigError, match="12x12 squares need 72 markers but DICT_4X4_50 has 50"):
        CharucoSpec((12, 12), 0.04, 0.02, "DICT_4X4_50")
    with pytest.raises(ConfigError, match="0 < marker length < square length"):
        CharucoSpec((5, 7), 0.04, 0.04, "DICT_6X6_250")


def test_real_photos_reproduce_the_published_calibration() -> None:
    photos = load_board_photos(PHOTOS)
    spec = CharucoSpec(photos.squares, photos.square_length, photos.marker_length, photos.dictionary)
    views, size = detect_views(read_images(sorted(PHOTOS.glob("img_*.jpg"))), spec)
    calibration = calibrate_views(views, size, spec)
    ours, published = calibration.camera, photos.camera
    assert [v.n_corners for v in views] == [24, 24, 24, 24]
    np.testing.assert_allclose(np.diag(ours.matrix)[:2], np.diag(published.matrix)[:2], rtol=0.02)
    np.testing.assert_allclose(ours.matrix[:2, 2], published.matrix[:2, 2], atol=5.0)
    # the published figures of docs/perception.md (deterministic: asserted to the digits they are given with)
    assert round(calibration.rms, 3) == 0.188, calibration.rms
    assert [round(v, 1) for v in (*np.diag(ours.matrix)[:2], *ours.matrix[:2, 2])] == [457.3, 461.3, 317.2, 275.6]
    # distances measured through our calibration are as accurate as through the published one
    with_ours = measure_distances(photos, photos.markers(), ours).errors * 1000.0
    with_published = measure_distances(photos, photos.markers(), published).errors * 1000.0
    assert np.median(with_ours) <= np.median(with_published) + 0.1
    assert np.percentile(with_ours, 95) <= np.percentile(with_published, 95) + 0.2
    assert np.median(with_ours) <= 1.5 and np.percentile(with_ours, 95) <= 5.0
