"""The edge-bias correction of the ``lines`` refinement: measured on the markers' borders, pooled, applied."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bt_learner_ros.errors import ConfigError
from bt_learner_ros.perception.config import CameraModel
from bt_learner_ros.perception.detector import (
    EdgeBiasEstimate,
    MarkerDetector,
    _fit_corners,
    _fit_lines,
    _square_homographies,
    marker_code_bits,
    marker_side_bits,
    measure_edge_bias,
    move_edges_out,
    refine_corners_lines,
)
from bt_learner_ros.perception.pipeline import PerceptionPipeline
from bt_learner_ros.perception.render import MarkerRenderer, facing_pose, random_pose
from perception_scenes import make_markers, true_positions

#: A webcam's output encoding: grey = 255 (irradiance / 255) ^ (1 / 2.2) (sRGB-like gamma).
GAMMA_LUT = np.round(255.0 * (np.arange(256) / 255.0) ** (1 / 2.2)).astype(np.uint8)


def test_side_bits_follow_the_sides_clockwise() -> None:
    bits = np.array([[1, 0, 0], [0, 0, 1], [1, 1, 0]])
    sides = marker_side_bits(bits)
    # top left to right, right top to bottom, bottom right to left, left bottom to top
    assert sides.astype(int).tolist() == [[1, 0, 0], [0, 1, 0], [0, 1, 1], [1, 0, 1]]


def test_code_bits_are_the_printed_pattern() -> None:
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    printed = cv2.aruco.generateImageMarker(dictionary, 7, 6)  # one pixel per bit, with the border
    assert marker_code_bits(dictionary, 7).tolist() == (printed[1:-1, 1:-1] > 127).astype(int).tolist()


def test_line_fits_meet_at_the_corners_and_measure_the_scatter() -> None:
    """Edge points scattered 0.1 px either side of a square's sides, in pairs: each fitted line is the side, the
    corners are the square's, and the side's RMS distance from its line is 0.1 px."""
    square = np.array([[10.0, 10.0], [40.0, 10.0], [40.0, 40.0], [10.0, 40.0]])
    along = np.repeat(np.linspace(0.2, 0.8, 5), 2)  # (10,): each position twice
    offset = np.tile([0.1, -0.1], 5)
    start, end = square, np.roll(square, -1, axis=0)
    direction = (end - start) / 30.0
    normal = np.stack([-direction[:, 1], direction[:, 0]], axis=-1)
    points = start[:, None] + along[None, :, None] * (end - start)[:, None] + offset[None, :, None] * normal[:, None]
    corners, residual = _fit_lines(points[None, ..., 0], points[None, ..., 1])
    np.testing.assert_allclose(corners[0], square, atol=1e-9)
    np.testing.assert_allclose(residual[0], [0.1] * 4, atol=1e-12)
    np.testing.assert_allclose(_fit_corners(points[None]), corners, atol=1e-12)


def test_homographies_of_many_markers_at_once_take_the_square_to_each_marker() -> None:
    rng = np.random.default_rng(3)
    square = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]])
    quads = square[None] * rng.uniform(4, 12, (20, 1, 1)) + rng.uniform(0, 400, (20, 1, 2)) \
        + rng.normal(0, 3, (20, 4, 2))
    homographies = _square_homographies(square, quads)
    for quad, homography in zip(quads, homographies):
        np.testing.assert_allclose(cv2.perspectiveTransform(square[None], homography)[0], quad, atol=1e-9)
        opencv = cv2.getPerspectiveTransform(square.astype(np.float32), quad.astype(np.float32))
        inside = np.array([[[1.5, 4.5], [3.0, 3.0]]])  # OpenCV's solve (float32 corners in) maps them alike
        np.testing.assert_allclose(cv2.perspectiveTransform(inside, homography),
                                   cv2.perspectiveTransform(inside, opencv), atol=1e-3)


def test_move_edges_out_of_a_square() -> None:
    square = np.array([[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]])
    np.testing.assert_allclose(move_edges_out(square, 1.0), [[[-1, -1], [11, -1], [11, 11], [-1, 11]]], atol=1e-12)
    np.testing.assert_allclose(move_edges_out(square, -2.0), [[[2, 2], [8, 2], [8, 8], [2, 8]]], atol=1e-12)


def test_pooled_estimate_weights_and_forgets() -> None:
    estimate = EdgeBiasEstimate(decay=0.5)
    assert estimate.value == 0.0
    assert estimate.update(np.array([0.2, np.nan, 0.4]), np.array([10, 5, 30])) == pytest.approx(0.35)
    # the first image's weight halves: (0.5 * 14 + 0.1 * 40) / (0.5 * 40 + 40)
    assert estimate.update(np.array([0.1]), np.array([40])) == pytest.approx((7.0 + 4.0) / 60.0)
    estimate.reset()
    assert estimate.value == 0.0


def _scenes(camera: CameraModel, renderer: MarkerRenderer, n: int, seed: int, gamma: bool):
    rng = np.random.default_rng(seed)
    while n:
        poses = [random_pose(rng, camera, i, 0.06) for i in range(3)]
        centres = np.array([(camera.matrix @ p.translation)[:2] / p.translation[2] for p in poses])
        if min(np.linalg.norm(centres[i] - centres[j]) for i in range(3) for j in range(i)) > 90:
            image = renderer.render(poses, blur_sigma=1.0, noise_sigma=2.0, rng=rng)
            yield poses, GAMMA_LUT[image] if gamma else image
            n -= 1


def _bias(renderer: MarkerRenderer, gamma: bool) -> float:
    detector = MarkerDetector(make_markers(edge_bias_correction=False))
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    poses = [facing_pose(0, [-0.1, 0.0, 0.8], 0.06, tilt_x=0.4), facing_pose(1, [0.12, 0.05, 0.9], 0.06, spin=0.7)]
    image = renderer.render(poses, blur_sigma=1.0)
    gray = cv2.cvtColor(GAMMA_LUT[image] if gamma else image, cv2.COLOR_BGR2GRAY)
    corners, ids = detector.detect_corners(gray)
    assert sorted(ids) == [0, 1]
    bias, weight = measure_edge_bias(gray, np.stack(corners), np.stack([marker_code_bits(dictionary, i) for i in ids]))
    assert np.all(weight > 0)
    return float(np.average(bias, weights=weight))


def test_bias_is_zero_on_linear_images_and_positive_through_a_gamma(renderer: MarkerRenderer) -> None:
    """A gamma response makes the black square look smaller: its edges move inward by a fraction of the blur."""
    assert abs(_bias(renderer, gamma=False)) < 0.02
    assert 0.15 < _bias(renderer, gamma=True) < 0.4  # pixels, blur sigma 1 pixel


def test_correction_removes_most_of_a_gamma_camera_distance_error(camera: CameraModel,
                                                                   renderer: MarkerRenderer) -> None:
    errors = {}
    for correction in (False, True):
        markers = make_markers(hold_time=0.0, edge_bias_correction=correction)
        pipeline = PerceptionPipeline(markers, camera)
        columns = [k for k, name in enumerate(pipeline.names) if name.startswith("d_")]
        signed = []
        for k, (poses, image) in enumerate(_scenes(camera, renderer, 8, seed=5, gamma=True)):
            result = pipeline.process(image, "bgr8", float(k))
            error = (result.values - pipeline.layout.compute(true_positions(poses, markers)))[columns]
            signed.extend(error[~np.isnan(error)])
        errors[correction] = np.asarray(signed)
    # uncorrected: every distance too long by about 1 % (the markers look too far away)
    assert np.mean(errors[False]) > 0.005 and np.median(np.abs(errors[False])) > 0.005
    assert np.median(np.abs(errors[True])) < 0.4 * np.median(np.abs(errors[False]))


def test_correction_leaves_linear_images_alone(camera: CameraModel, renderer: MarkerRenderer) -> None:
    scenes = list(_scenes(camera, renderer, 4, seed=9, gamma=False))
    corrected = PerceptionPipeline(make_markers(hold_time=0.0), camera)
    plain = PerceptionPipeline(make_markers(hold_time=0.0, edge_bias_correction=False), camera)
    for k, (_poses, image) in enumerate(scenes):
        expected = plain.process(image, "bgr8", k).values
        np.testing.assert_array_equal(corrected.process(image, "bgr8", k).values, expected)
    assert abs(corrected.detector.edge_bias.value) < 0.02


def test_refinement_keeps_initial_corners_of_a_flat_image() -> None:
    corners = np.array([[[10.0, 10.0], [40.0, 10.0], [40.0, 40.0], [10.0, 40.0]]])
    refined = refine_corners_lines(np.full((60, 60), 128, np.uint8), corners, 6)
    np.testing.assert_array_equal(refined, corners)


def test_edge_bias_correction_must_be_a_boolean() -> None:
    with pytest.raises(ConfigError, match="'edge_bias_correction': expected true or false, got 'yes'"):
        make_markers(edge_bias_correction="yes")


def test_refinement_of_many_markers_at_once(renderer: MarkerRenderer) -> None:
    """cv2.remap takes maps of fewer than 32767 columns: 60 markers at once refine like one."""
    image = cv2.cvtColor(renderer.render([facing_pose(0, [0.0, 0.0, 0.8], 0.06, tilt_x=0.3)], 0.7), cv2.COLOR_BGR2GRAY)
    markers = make_markers(edge_bias_correction=False, threshold_cascade=False)  # OpenCV's own start corners
    corners, _ids = MarkerDetector(markers).detect_corners(image)
    initial = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)).detectMarkers(image)[0]
    one = refine_corners_lines(image, initial[0].reshape(1, 4, 2), 6)
    many = refine_corners_lines(image, np.repeat(initial[0].reshape(1, 4, 2), 60, axis=0), 6)
    np.testing.assert_allclose(many, np.repeat(one, 60, axis=0))
    np.testing.assert_allclose(one[0], corners[0])
