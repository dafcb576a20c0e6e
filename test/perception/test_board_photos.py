"""Perception on real photos: four webcam photos of OpenCV's printed ChArUco board.

The photos are part of the repository, ``test/data/charuco_photos`` (source and licence in its README).
Ground truth: the board's layout (17 DICT_6X6_250 markers, square 34.3 mm +-1 %, marker 17.15 mm).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from bt_learner_ros.errors import ConfigError
from bt_learner_ros.perception.board_photos import load_board_photos, measure_distances
from bt_learner_ros.perception.detector import MarkerDetector

PHOTOS = Path(__file__).resolve().parents[1] / "data" / "charuco_photos"


@pytest.fixture(scope="module")
def photos():
    return load_board_photos(PHOTOS)


def test_the_photos_are_in_the_repository() -> None:
    names = sorted(p.name for p in PHOTOS.iterdir())
    assert names == ["README.md", "board.json", "camera_opencv.yml", "img_00.jpg", "img_01.jpg", "img_02.jpg",
                     "img_03.jpg"], names
    readme = (PHOTOS / "README.md").read_text(encoding="utf-8")
    assert "db16caf6ceee76b43b94c846be276e92a43e9700" in readme and "Apache License 2.0" in readme


def test_photos_and_ground_truth_load(photos) -> None:
    assert len(photos.photos) == 4 and photos.ids == list(range(17))
    assert photos.camera is not None and (photos.camera.width, photos.camera.height) == (640, 480)
    assert photos.camera.matrix[0, 0] == pytest.approx(452.51, abs=0.01)
    truth = photos.true_distances()
    assert truth.size == 136
    # markers 0 and 1 are two squares apart in one row; 0 and 16 are (2, 6) squares apart
    assert truth[0] == pytest.approx(2 * 0.0343)
    assert truth[15] == pytest.approx(0.0343 * np.hypot(2, 6))
    assert truth.min() == pytest.approx(0.0343 * np.sqrt(2)) and truth.max() == pytest.approx(0.0343 * np.hypot(2, 6))


def test_default_refinement_meets_the_real_photo_targets(photos) -> None:
    """Median <= 1.5 mm, p95 <= 5 mm over the 544 pair distances, every marker found."""
    result = measure_distances(photos, photos.markers())
    errors = result.errors * 1000.0
    assert result.found.tolist() == [17, 17, 17, 17] and result.pairs_missing == 0
    assert np.median(errors) <= 1.5 and np.percentile(errors, 95) <= 5.0
    # the remaining global scale is within the board's own +-1 % uncertainty
    assert abs(result.scale - 1.0) < 0.01


def test_default_refinement_gives_the_published_figures(photos) -> None:
    """The README's and docs/perception.md's real-photo figures: median 0.72 mm, p95 3.04 mm, 68/68 found.

    The measurement is deterministic (same photos, same calibration, no randomness: two runs agree to every
    digit), so the figures are asserted to the two decimals they are published with, i.e. within +-0.005 mm.
    A change of perception that moves them fails here: measure again with
    ``benchmarks/bench_perception.py --skip-rendered`` and update the published figures with it.
    """
    result = measure_distances(photos, photos.markers())
    errors = result.errors * 1000.0
    assert errors.shape == (4 * 136,) and int(result.found.sum()) == 68
    assert round(float(np.median(errors)), 2) == 0.72, np.median(errors)
    assert round(float(np.percentile(errors, 95)), 2) == 3.04, np.percentile(errors, 95)


def test_default_refinement_beats_opencvs_best_on_real_photos(photos) -> None:
    ours = measure_distances(photos, photos.markers()).errors
    apriltag = measure_distances(photos, photos.markers("apriltag")).errors
    plain_lines = measure_distances(photos, photos.markers(edge_bias_correction=False))
    assert np.median(ours) < np.median(apriltag) and np.percentile(ours, 95) < np.percentile(apriltag, 95)
    # without the edge-bias correction the markers look 2 % too far away: a scale error
    assert plain_lines.scale > 1.015


def test_missing_board_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="board.json: cannot read"):
        load_board_photos(tmp_path)


def test_the_threshold_cascade_finds_every_marker_of_the_board(photos) -> None:
    """The smallest adaptive-threshold window (3 px) alone finds all 17 markers of every photo, the cascade
    the same markers as every window at once; the larger windows alone miss marker 0 of img_02."""
    for name, image in photos.photos.items():
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        full_corners, full_ids = MarkerDetector(photos.markers(threshold_cascade=False)).detect_corners(gray)
        cascade_corners, cascade_ids = MarkerDetector(photos.markers()).detect_corners(gray)
        assert sorted(full_ids) == sorted(cascade_ids) == list(range(17)), name
        by_id = dict(zip(full_ids, full_corners))
        for corners, marker_id in zip(cascade_corners, cascade_ids):  # the same marker, to a fraction of a pixel
            assert np.abs(corners - by_id[marker_id]).max() < 0.5, (name, marker_id)
    gray = cv2.cvtColor(photos.photos["img_02.jpg"], cv2.COLOR_BGR2GRAY)
    larger_only = MarkerDetector(photos.markers(detector_parameters={"adaptiveThreshWinSizeMin": 13}))
    assert sorted(larger_only.detect_corners(gray)[1]) == list(range(1, 17))
