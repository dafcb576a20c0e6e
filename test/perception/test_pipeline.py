"""Features from rendered images match the ground-truth distances of the rendered poses."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bt_learner_ros.perception.config import CameraModel
from bt_learner_ros.perception.detector import MarkerDetector, OcclusionHold, marker_object_points, threshold_windows
from bt_learner_ros.perception.errors import ImageError, PerceptionError
from bt_learner_ros.perception.pipeline import PerceptionPipeline, to_gray
from bt_learner_ros.perception.render import MarkerRenderer, distortion_maps, facing_pose, random_pose
from perception_scenes import make_markers, reference_scene, true_positions


def random_scenes(camera: CameraModel, renderer: MarkerRenderer, n: int, seed: int = 3):
    """``n`` images of the three 6 cm markers at 0.7-1.1 m, mild blur and noise, with their poses."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        while True:
            poses = [random_pose(rng, camera, i, 0.06) for i in range(3)]
            centres = np.array([(camera.matrix @ p.translation)[:2] / p.translation[2] for p in poses])
            gaps = [np.linalg.norm(centres[i] - centres[j]) for i in range(3) for j in range(i)]
            if min(gaps) > 90:  # markers apart, as on a table
                break
        yield poses, renderer.render(poses, blur_sigma=0.7, noise_sigma=3.0, rng=rng)


def test_features_of_rendered_images_match_ground_truth(camera: CameraModel, renderer: MarkerRenderer) -> None:
    markers = make_markers(hold_time=0.0)
    pipeline = PerceptionPipeline(markers, camera)
    distance_columns = [i for i, n in enumerate(pipeline.names) if n.startswith("d_")]
    errors, detected, rejected = [], 0, 0
    for k, (poses, image) in enumerate(random_scenes(camera, renderer, 12)):
        result = pipeline.process(image, "bgr8", float(k))
        truth = pipeline.layout.compute(true_positions(poses, markers))
        detected += len(result.observations)  # found, trusted or not
        rejected += len(result.rejected)
        error = np.abs(result.values - truth)[distance_columns]
        errors.extend(error[~np.isnan(error)])
    errors = np.asarray(errors)
    assert detected >= 0.9 * 36
    assert rejected <= 1  # one marker of 36 is rejected (its edges not straight: 5.5 mm off, the others 0.5 mm)
    assert np.median(errors) < 0.002  # metres: the accuracy target
    assert np.max(errors) < 0.01


def test_reference_frame_and_unseen_object(camera: CameraModel, renderer: MarkerRenderer) -> None:
    markers = make_markers(marker_lengths={10: 0.10}, reference=10, hold_time=0.0)
    pipeline = PerceptionPipeline(markers, camera)
    poses = reference_scene()
    result = pipeline.process(renderer.render(poses, 0.6, 2.0, np.random.default_rng(0)), "bgr8", 0.0)
    truth = pipeline.layout.compute(true_positions(poses, markers))
    features = dict(zip(pipeline.names, result.values))
    expected = dict(zip(pipeline.names, truth))
    for name in ("d_hand_trash", "dx_hand_trash", "dy_hand_trash", "dz_hand_trash"):
        assert features[name] == pytest.approx(expected[name], abs=0.004), name
    # the reference frame is not the camera's: dz in the camera frame would be -0.05
    assert abs(expected["dz_hand_trash"] - features["dz_hand_trash"]) < 0.004
    assert abs(features["dz_hand_trash"] - (-0.05)) > 0.02
    assert np.isnan(features["d_hand_trashcan"]) and np.isnan(features["dx_trash_trashcan"])
    assert pipeline.frame_id == "marker_10"
    assert result.seen.tolist() == [True, True, False]


def test_reference_object_is_the_origin(camera: CameraModel, renderer: MarkerRenderer) -> None:
    markers = make_markers(markers={10: "table", 0: "hand"}, marker_lengths={10: 0.10}, reference=10)
    pipeline = PerceptionPipeline(markers, camera)
    poses = reference_scene()
    result = pipeline.process(renderer.render(poses), "bgr8", 0.0)
    hand = true_positions(poses, markers)[1]
    assert pipeline.names == ["d_table_hand", "dx_table_hand", "dy_table_hand", "dz_table_hand"]
    np.testing.assert_allclose(result.values, [np.linalg.norm(hand), *hand], atol=0.004)
    assert pipeline.frame_id == "table"


def test_object_frames_move_the_points_to_the_objects(camera: CameraModel, renderer: MarkerRenderer) -> None:
    # the hand's marker is spun a quarter turn about its normal: its x axis points up in the image (camera -y),
    # its z (out of the print) towards the camera (camera -z); the object point is 5 cm along its x and 3 cm
    # out of the print, so at (0.10, -0.05, 0.87) in the camera frame, by hand
    frames = {"0": {"translation": [0.05, 0.0, 0.03]}, "1": {"translation": [0.0, 0.0, 0.0]}}
    markers = make_markers(markers={0: "hand", 1: "trash"}, hold_time=0.0,
                           object_frames={int(k): v for k, v in frames.items()})
    poses = [facing_pose(0, [0.10, 0.0, 0.90], 0.06, spin=np.pi / 2), facing_pose(1, [-0.10, 0.04, 0.85], 0.06)]
    result = PerceptionPipeline(markers, camera).process(renderer.render(poses, 0.6, 2.0, np.random.default_rng(1)),
                                                         "bgr8", 0.0)
    np.testing.assert_allclose(result.positions[0], [0.10, -0.05, 0.87], atol=0.003)
    np.testing.assert_allclose(result.positions[1], [-0.10, 0.04, 0.85], atol=0.003)
    plain = PerceptionPipeline(make_markers(markers={0: "hand", 1: "trash"}, hold_time=0.0), camera)
    np.testing.assert_allclose(plain.process(renderer.render(poses), "bgr8", 0.0).positions[0], [0.10, 0.0, 0.90],
                               atol=0.003)  # without an object frame: the marker's centre


def test_features_are_in_the_reference_objects_frame(camera: CameraModel, renderer: MarkerRenderer) -> None:
    # the table's frame is 30 cm along the reference marker's -x and turned a quarter about the marker's z
    # (rpy yaw 90 degrees): the table's x is the marker's y, its y the marker's -x
    table = {"translation": [-0.30, 0.0, 0.0], "rpy": [0.0, 0.0, np.pi / 2]}
    markers = make_markers(marker_lengths={10: 0.10}, reference=10, hold_time=0.0, object_frames={10: table})
    poses = reference_scene()
    result = PerceptionPipeline(markers, camera).process(renderer.render(poses, 0.6, 2.0, np.random.default_rng(0)),
                                                         "bgr8", 0.0)
    in_marker = true_positions(poses, markers)  # the objects in the reference marker's frame
    shifted = in_marker - [-0.30, 0.0, 0.0]
    expected = np.stack([shifted[:, 1], -shifted[:, 0], shifted[:, 2]], axis=1)  # into the table's axes
    np.testing.assert_allclose(result.positions[:2], expected[:2], atol=0.005)
    assert np.isnan(result.positions[2]).all()


def test_unseen_reference_makes_everything_unseen(camera: CameraModel, renderer: MarkerRenderer) -> None:
    markers = make_markers(marker_lengths={10: 0.10}, reference=10, hold_time=0.0, reference_hold_time=0.0)
    pipeline = PerceptionPipeline(markers, camera)
    result = pipeline.process(renderer.render(reference_scene()[1:]), "bgr8", 0.0)
    assert np.isnan(result.values).all() and not result.reference_known


def test_occlusion_hold_keeps_last_value_for_hold_time(camera: CameraModel, renderer: MarkerRenderer) -> None:
    markers = make_markers(hold_time=0.25)
    pipeline = PerceptionPipeline(markers, camera)
    both = [facing_pose(0, [-0.1, 0.0, 0.9], 0.06), facing_pose(1, [0.1, 0.05, 0.9], 0.06)]
    first = pipeline.process(renderer.render(both), "bgr8", 10.0).values[0]
    assert first == pytest.approx(np.hypot(0.2, 0.05), abs=0.003)
    hand_only = renderer.render(both[:1])
    assert pipeline.process(hand_only, "bgr8", 10.2).values[0] == first  # held
    assert np.isnan(pipeline.process(hand_only, "bgr8", 10.3).values[0])  # held too long
    # time going backwards (a restarted video) forgets what was held
    pipeline.process(renderer.render(both), "bgr8", 10.4)
    assert np.isnan(pipeline.process(hand_only, "bgr8", 0.0).values[0])


def test_occlusion_hold_rows() -> None:
    hold = OcclusionHold(2, 1.0)
    out = hold.update(0.0, np.array([[1.0, 2.0, 3.0], [np.nan, 0.0, 0.0]]))
    assert out[0].tolist() == [1, 2, 3] and np.isnan(out[1]).all()
    out = hold.update(0.5, np.full((2, 3), np.nan))
    assert out[0].tolist() == [1, 2, 3] and np.isnan(out[1]).all()
    assert np.isnan(hold.update(1.5, np.full((2, 3), np.nan))).all()


@pytest.mark.parametrize("encoding", ["bgr8", "rgb8", "mono8", "bgra8", "rgba8"])
def test_supported_encodings_give_the_same_features(camera: CameraModel, renderer: MarkerRenderer,
                                                    encoding: str) -> None:
    bgr = renderer.render([facing_pose(0, [-0.1, 0.0, 0.9], 0.06), facing_pose(1, [0.1, 0.05, 0.9], 0.06)])
    converted = {"bgr8": bgr, "rgb8": bgr[:, :, ::-1], "mono8": bgr[:, :, 0],
                 "bgra8": cv2.cvtColor(bgr, cv2.COLOR_BGR2BGRA), "rgba8": cv2.cvtColor(bgr, cv2.COLOR_BGR2RGBA)}
    reference = PerceptionPipeline(make_markers(), camera).process(bgr, "bgr8", 0.0).values
    values = PerceptionPipeline(make_markers(), camera).process(converted[encoding], encoding, 0.0).values
    np.testing.assert_array_equal(values, reference)
    assert values[0] == pytest.approx(np.hypot(0.2, 0.05), abs=0.003)


def test_bad_images_raise_image_errors(camera: CameraModel) -> None:
    pipeline = PerceptionPipeline(make_markers(), camera)
    with pytest.raises(ImageError, match="unsupported image encoding 'yuv422'"):
        pipeline.process(np.zeros((480, 640, 2), np.uint8), "yuv422", 0.0)
    with pytest.raises(ImageError, match="unsupported image encoding 'mono16'"):
        pipeline.process(np.zeros((480, 640), np.uint16), "mono16", 0.0)
    with pytest.raises(ImageError, match="expected shape H x W x 3"):
        to_gray(np.zeros((480, 640), np.uint8), "bgr8")
    with pytest.raises(ImageError, match="8-bit"):
        to_gray(np.zeros((480, 640), np.uint16), "mono8")
    with pytest.raises(ImageError, match="320x240 pixels but the camera is 640x480"):
        pipeline.process(np.zeros((240, 320), np.uint8), "mono8", 0.0)
    with pytest.raises(PerceptionError, match="no camera intrinsics"):
        PerceptionPipeline(make_markers()).process(np.zeros((480, 640), np.uint8), "mono8", 0.0)


def test_line_refinement_beats_unrefined_corners(camera: CameraModel, renderer: MarkerRenderer) -> None:
    """The default refinement (edge lines) puts corners within a tenth of a pixel of the truth."""
    errors = {}
    for method in ("none", "lines"):
        detector = MarkerDetector(make_markers(corner_refinement=method))
        per_corner = []
        for poses, image in random_scenes(camera, renderer, 6):
            corners, ids = detector.detect_corners(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
            for pose in poses:
                if pose.marker_id in ids:
                    truth = (marker_object_points(pose.length) @ pose.rotation.T + pose.translation) @ camera.matrix.T
                    truth = truth[:, :2] / truth[:, 2:]
                    per_corner.extend(np.linalg.norm(corners[ids.index(pose.marker_id)] - truth, axis=1))
        errors[method] = float(np.median(per_corner))
    assert errors["lines"] < 0.1 < errors["none"], errors


def test_debug_drawing_marks_the_markers(camera: CameraModel, renderer: MarkerRenderer) -> None:
    pipeline = PerceptionPipeline(make_markers(), camera)
    image = renderer.render([facing_pose(0, [0.0, 0.0, 0.8], 0.06)])
    drawn = pipeline.draw(image, "bgr8", pipeline.process(image, "bgr8", 0.0))
    assert drawn.shape == image.shape
    changed = np.any(drawn != image, axis=2)
    assert changed.sum() > 100 and changed[230:250, 310:330].any()  # outline and axes around the centre
    assert (image == renderer.render([facing_pose(0, [0.0, 0.0, 0.8], 0.06)])).all()  # input untouched


def lens_camera(camera: CameraModel) -> CameraModel:
    """``camera`` with a typical webcam's barrel distortion (k1 -0.28, k2 0.09, slight tangential terms)."""
    return CameraModel(camera.width, camera.height, camera.matrix, np.array([-0.28, 0.09, 5e-4, -3e-4, 0.0]),
                       "plumb_bob", "lens")


def test_distortion_maps_invert_the_lens_model(camera: CameraModel) -> None:
    lens = lens_camera(camera)
    map_x, map_y = distortion_maps(lens)
    v, u = np.mgrid[0:lens.height:37, 0:lens.width:41]
    pinhole = np.stack([map_x[v, u], map_y[v, u], np.ones(u.shape)], axis=-1).reshape(-1, 3).astype(np.float64)
    rays = np.linalg.solve(lens.matrix, pinhole.T).T  # the points the pinhole image shows there, at depth 1
    raw, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), lens.matrix, lens.distortion)
    assert np.max(np.abs(raw.reshape(-1, 2) - np.stack([u.ravel(), v.ravel()], axis=-1))) < 1e-3  # pixels
    # barrel distortion: the raw image's corner shows a point well outside the pinhole image's corner
    assert map_x[0, 0] < -40 and map_y[0, 0] < -30 and map_x[-1, -1] > lens.width + 40


def test_a_distorting_lens_is_measured_through_its_coefficients(camera: CameraModel) -> None:
    """Images rendered through a distorting lens: the camera_info coefficients give the accuracy of a
    pinhole camera; the same images read as if the lens were distortion-free are centimetres off."""
    lens = lens_camera(camera)
    markers = make_markers(hold_time=0.0)
    renderer = MarkerRenderer(lens)
    medians = {}
    for name, model in (("coefficients", lens), ("ignored", camera)):
        pipeline = PerceptionPipeline(markers, model)
        distance_columns = [i for i, n in enumerate(pipeline.names) if n.startswith("d_")]
        rng = np.random.default_rng(5)
        errors = []
        for k in range(10):
            poses = [random_pose(rng, camera, i, 0.06) for i in range(3)]
            result = pipeline.process(renderer.render(poses, 0.7, 3.0, rng), "bgr8", float(k))
            error = np.abs(result.values - pipeline.layout.compute(true_positions(poses, markers)))[distance_columns]
            errors.extend(error[~np.isnan(error)])
        assert len(errors) >= 0.8 * 30, name
        medians[name] = float(np.median(errors))
    assert medians["coefficients"] < 0.002 and medians["ignored"] > 0.005, medians


def test_threshold_windows_are_opencvs() -> None:
    parameters = cv2.aruco.DetectorParameters()  # OpenCV's defaults: 3 to 23 in steps of 10
    assert threshold_windows(parameters) == [3, 13, 23]
    parameters.adaptiveThreshWinSizeStep = 4
    assert threshold_windows(parameters) == [3, 7, 11, 15, 19, 23]  # (23 - 3) // 4 + 1 windows
    parameters.adaptiveThreshWinSizeMax = 3
    assert threshold_windows(parameters) == [3]


def _large_blurred_and_small_sharp() -> np.ndarray:
    """Marker 1 large (240 px) and blurred (sigma 3 px), marker 2 small (60 px) and sharp, on white."""
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    image = np.full((480, 640), 255, np.uint8)
    image[100:340, 60:300] = cv2.aruco.generateImageMarker(dictionary, 1, 240)
    image[:] = cv2.GaussianBlur(image, (0, 0), 3.0)
    image[200:260, 450:510] = cv2.aruco.generateImageMarker(dictionary, 2, 60)
    return image


def test_the_threshold_cascade_finds_what_every_window_finds() -> None:
    image = _large_blurred_and_small_sharp()
    # the smallest window (3 px) alone misses the blurred marker: its edges change too slowly over 3 pixels
    smallest_only = MarkerDetector(make_markers(detector_parameters={"adaptiveThreshWinSizeMax": 3}))
    assert smallest_only.detect_corners(image)[1] == [2]
    full_corners, full_ids = MarkerDetector(make_markers(threshold_cascade=False)).detect_corners(image)
    cascade_corners, cascade_ids = MarkerDetector(make_markers()).detect_corners(image)
    assert sorted(full_ids) == sorted(cascade_ids) == [1, 2]
    by_id = dict(zip(full_ids, full_corners))
    for corners, marker_id in zip(cascade_corners, cascade_ids):  # the same marker, to the refinement's precision
        assert np.abs(corners - by_id[marker_id]).max() < 0.05


def test_the_threshold_cascade_stops_when_every_marker_is_found() -> None:
    image = _large_blurred_and_small_sharp()
    sharp = MarkerDetector(make_markers(markers={2: "trashcan"}))
    assert sharp.detect_corners(image)[1] == [2]
    # the smallest window found it: the other windows are not run (without their detector nothing changes)
    sharp._rest = None
    assert sharp.detect_corners(image)[1] == [2]
    # the blurred marker 1 is configured too and the smallest window misses it: the other windows are run
    both = MarkerDetector(make_markers(markers={1: "trash", 2: "trashcan"}))
    both._rest = None
    with pytest.raises(AttributeError):
        both.detect_corners(image)
