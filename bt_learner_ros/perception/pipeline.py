"""One image in, one feature frame out: the code path shared by the perception node and ``bt-learn perceive``.

``image (any supported encoding) -> grey -> ArUco markers -> marker poses (camera frame) -> composed with
each marker's object frame (marker -> object static transform) -> object points in the reference object's
frame -> untrustworthy poses dropped (:mod:`.trust`) -> occlusion hold -> hidden objects that nothing
moved kept (:mod:`.permanence`) -> FeatureLayout.compute -> feature values``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from bt_learner_ros.data.features import FeatureLayout
from bt_learner_ros.perception.config import CameraModel, MarkerConfig
from bt_learner_ros.perception.detector import MarkerDetector, MarkerObservation, OcclusionHold, to_reference
from bt_learner_ros.perception.errors import ImageError, PerceptionError
from bt_learner_ros.perception.permanence import ObjectPermanence
from bt_learner_ros.perception.trust import AMBIGUITY_TOLERANCE, PoseScreen, jumps, sunken

#: Supported image encodings (ROS ``sensor_msgs/Image`` names) and their channel counts.
ENCODINGS: dict[str, int] = {"mono8": 1, "bgr8": 3, "rgb8": 3, "bgra8": 4, "rgba8": 4}
_TO_GRAY = {"bgr8": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY, "bgra8": cv2.COLOR_BGRA2GRAY,
            "rgba8": cv2.COLOR_RGBA2GRAY}
_TO_BGR = {"mono8": cv2.COLOR_GRAY2BGR, "rgb8": cv2.COLOR_RGB2BGR, "bgra8": cv2.COLOR_BGRA2BGR,
           "rgba8": cv2.COLOR_RGBA2BGR}


def _check_image(image: np.ndarray, encoding: str) -> np.ndarray:
    if encoding not in ENCODINGS:
        raise ImageError(f"unsupported image encoding {encoding!r} (expected one of {', '.join(ENCODINGS)})")
    image = np.asarray(image)
    channels = ENCODINGS[encoding]
    if image.dtype != np.uint8:
        raise ImageError(f"{encoding} image: expected 8-bit pixels, got dtype {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 1 and channels == 1:
        image = image[:, :, 0]
    expected = 2 if channels == 1 else 3
    if image.ndim != expected or (channels > 1 and image.shape[2] != channels) or min(image.shape[:2]) == 0:
        want = "H x W" if channels == 1 else f"H x W x {channels}"
        raise ImageError(f"{encoding} image: expected shape {want}, got {image.shape}")
    return image


def to_gray(image: np.ndarray, encoding: str) -> np.ndarray:
    """The grey (uint8, HxW) version of ``image`` given in ``encoding`` (one of :data:`ENCODINGS`)."""
    image = _check_image(image, encoding)
    return image if encoding == "mono8" else cv2.cvtColor(image, _TO_GRAY[encoding])


def to_bgr(image: np.ndarray, encoding: str) -> np.ndarray:
    """The BGR (uint8, HxWx3) version of ``image`` given in ``encoding`` (for drawing)."""
    image = _check_image(image, encoding)
    return image.copy() if encoding == "bgr8" else cv2.cvtColor(image, _TO_BGR[encoding])


@dataclass(frozen=True, eq=False)
class FeatureFrameResult:
    """What perception made of one image.

    Attributes:
        t: the image's time, seconds.
        values: feature values in :attr:`PerceptionPipeline.names` order, shape (F,), metres, NaN = unseen.
        positions: the objects' reference points in the reference object's frame after the hold, shape
            (n_objects, 3), metres.
        seen: whether each object's marker was detected in this image (not held), shape (n_objects,).
        observations: the detected configured markers (objects and reference), by id, camera frame.
        reference_known: whether the reference pose was known (seen or held); True without a reference.
        rejected: the detected markers not used as measurements, by id, with the reason
            (:class:`~bt_learner_ros.perception.trust.PoseScreen`); their objects count as unseen.
    """

    t: float
    values: np.ndarray
    positions: np.ndarray
    seen: np.ndarray
    observations: dict[int, MarkerObservation]
    reference_known: bool
    rejected: dict[int, str] = field(default_factory=dict)


class PerceptionPipeline:
    """Images to feature frames for one markers configuration.

    The camera may be given later (:meth:`set_camera`, e.g. from the first ``camera_info``); images
    must have the camera's size. The occlusion hold makes the pipeline stateful: feed images in time
    order (a time going backwards resets the hold).
    """

    def __init__(self, markers: MarkerConfig, camera: CameraModel | None = None) -> None:
        self.markers = markers
        self.layout: FeatureLayout = markers.layout()
        self.names: list[str] = self.layout.names
        self.camera = camera
        self.detector = MarkerDetector(markers)
        self._hold = OcclusionHold(len(markers.objects), markers.hold_time)
        self._reference_hold = OcclusionHold(2, markers.reference_hold_time)  # rows: rvec, tvec
        self.screen = PoseScreen(markers.pose_checks, bits=self.detector.bits)
        reference_row = markers.ids.index(markers.reference) if markers.reference in markers.ids else None
        self._permanence = ObjectPermanence(markers.objects, markers.object_permanence, reference_row)

    @property
    def frame_id(self) -> str:
        """The frame the features are expressed in (``""`` = the camera's)."""
        return self.markers.frame_id

    def set_camera(self, camera: CameraModel) -> None:
        """Use ``camera`` for the next images."""
        self.camera = camera

    def reset(self) -> None:
        """Forget the held positions and the measured edge bias (a new recording starts)."""
        self._hold.reset()
        self.detector.reset()
        self._reference_hold.reset()
        self.screen.reset()
        self._permanence.reset()

    def restart_tracking(self) -> None:
        """Objects may have moved in no time (a disturbance of a simulated world): the held positions are
        forgotten, so the next image's are not checked for jumps from them, and so are the hidden objects
        kept as untouched; a covered object follows its cover
        (:meth:`~bt_learner_ros.perception.permanence.ObjectPermanence.moved_in_no_time`). The camera's
        measured edge bias and typical straightness stay."""
        self._hold.reset()
        self._reference_hold.reset()
        self._permanence.moved_in_no_time()

    def _reference_pose(self, t: float, observations: dict[int, MarkerObservation]
                        ) -> tuple[np.ndarray, np.ndarray] | None:
        """The reference object's frame (rotation, origin) in the camera frame at ``t``, seen or held; None if
        unknown. The reference marker's pose composed with its object frame (:class:`ObjectFrame`)."""
        reference = self.markers.reference
        observation = observations.get(reference) if reference is not None else None
        rows = np.full((2, 3), np.nan)
        if observation is not None:
            rotation, origin = self.markers.object_frame(reference).in_camera(observation.rotation,
                                                                              observation.translation)
            rows[0], rows[1] = cv2.Rodrigues(rotation)[0].reshape(3), origin
        rows = self._reference_hold.update(t, rows)
        if np.isnan(rows).any():
            return None
        return cv2.Rodrigues(rows[0])[0], rows[1]

    def _alternative_points(self, observations: dict[int, MarkerObservation]
                            ) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Per object marker whose two IPPE poses are ambiguous (error ratio above ``pose_checks.ambiguity``),
        its object's point (camera frame, metres) under each."""
        points: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        limit = self.markers.pose_checks.ambiguity
        if limit is None:
            return points
        for marker_id in self.markers.ids:
            observation = observations.get(marker_id)
            if observation is None or observation.alternative_rotation is None \
                    or marker_id == self.markers.reference or not observation.ambiguity > limit:
                continue
            frame = self.markers.object_frame(marker_id)
            points[marker_id] = (frame.in_camera(observation.rotation, observation.translation)[1],
                                 frame.in_camera(observation.alternative_rotation,
                                                 observation.alternative_translation)[1])
        return points

    def _reference_ambiguous(self, observations: dict[int, MarkerObservation], camera_points: np.ndarray) -> str:
        """Why the reference's pose is too ambiguous for the features (``""`` when it is not): its two IPPE
        poses fit nearly equally well and put the objects seen (else its own origin) more than
        ``trust.AMBIGUITY_TOLERANCE`` apart in the features' frame."""
        reference = self.markers.reference
        observation = observations.get(reference) if reference is not None else None
        limit = self.markers.pose_checks.ambiguity
        if observation is None or limit is None or observation.alternative_rotation is None \
                or not observation.ambiguity > limit:
            return ""
        frame = self.markers.object_frame(reference)
        best = frame.in_camera(observation.rotation, observation.translation)
        other = frame.in_camera(observation.alternative_rotation, observation.alternative_translation)
        points = camera_points[~np.isnan(camera_points).any(axis=1)]
        if points.size == 0:
            points = best[1][None, :] + best[0][:, 2][None, :] * 0.5  # half a metre above its origin
        apart = float(np.max(np.linalg.norm(to_reference(points, *best) - to_reference(points, *other), axis=1)))
        if apart <= AMBIGUITY_TOLERANCE:
            return ""
        return (f"ambiguous reference pose (error ratio {observation.ambiguity:.2f}, features {1000 * apart:.0f} mm "
                "apart)")

    def object_points(self, observations: dict[int, MarkerObservation]) -> np.ndarray:
        """The objects' reference points in the camera frame, shape (n_objects, 3), metres (NaN = unseen):
        each marker's pose composed with its object frame (``object_frames``; the marker's centre without)."""
        points = np.full((len(self.markers.ids), 3), np.nan)
        frames = self.markers.object_frames
        for row, marker_id in enumerate(self.markers.ids):
            observation = observations.get(marker_id)
            if observation is None:
                continue
            frame = frames.get(marker_id)
            points[row] = observation.translation if frame is None else \
                frame.in_camera(observation.rotation, observation.translation)[1]
        return points

    def process(self, image: np.ndarray, encoding: str, t: float) -> FeatureFrameResult:
        """Features of one image.

        Args:
            image: the pixels, shape HxW or HxWxC, uint8, in ``encoding``.
            encoding: one of :data:`ENCODINGS`.
            t: the image's time stamp, seconds.

        Raises:
            ImageError: unsupported encoding, bad shape, or a size other than the camera's.
            PerceptionError: no camera intrinsics yet.
        """
        gray = to_gray(image, encoding)
        camera = self.camera
        if camera is None:
            raise PerceptionError("no camera intrinsics yet (waiting for camera_info or a camera file)")
        if gray.shape != (camera.height, camera.width):
            raise ImageError(f"image is {gray.shape[1]}x{gray.shape[0]} pixels but the camera is "
                             f"{camera.width}x{camera.height}")
        return self.process_gray(gray, t)

    def process_gray(self, gray: np.ndarray, t: float) -> FeatureFrameResult:
        """Features of one grey image (uint8, HxW, the camera's size) at time ``t`` (seconds)."""
        if self.camera is None:
            raise PerceptionError("no camera intrinsics yet (waiting for camera_info or a camera file)")
        observations = self.detector.detect(gray, self.camera)
        ids = self.markers.ids
        rejected = self.screen.screen(observations, self._alternative_points(observations))
        trusted = {i: o for i, o in observations.items() if i not in rejected}
        camera_positions = self.object_points(trusted)
        reason = self._reference_ambiguous(trusted, camera_positions)
        if reason:
            rejected[self.markers.reference] = reason
            trusted.pop(self.markers.reference)
            if self.markers.reference in ids:
                camera_positions[ids.index(self.markers.reference)] = np.nan
        reference_known = True
        if self.markers.reference is None:
            positions = camera_positions
        else:
            pose = self._reference_pose(t, trusted)
            reference_known = pose is not None
            if pose is None:
                positions = np.full_like(camera_positions, np.nan)
            else:
                positions = to_reference(camera_positions, *pose)
                self._drop_sunken(trusted, pose, positions, rejected)
                if self.markers.reference in self.markers.markers:  # the reference object is the origin
                    positions[ids.index(self.markers.reference)] = 0.0
        self._drop_jumps(t, positions, rejected)
        seen = ~np.isnan(positions).any(axis=1)
        positions = self._permanence.update(self._hold.update(t, positions), seen)
        values = self.layout.compute(positions)
        return FeatureFrameResult(float(t), values, positions, seen, observations, reference_known, rejected)

    def _drop_sunken(self, trusted: dict[int, MarkerObservation], pose: tuple[np.ndarray, np.ndarray],
                     positions: np.ndarray, rejected: dict[int, str]) -> None:
        """Set to NaN (and give the reason in ``rejected``) the rows of ``positions`` whose marker's centre lies
        lower in the reference's frame than its resting height by more than ``pose_checks.below_rest``
        (:func:`~bt_learner_ros.perception.trust.sunken`)."""
        tolerance = self.markers.pose_checks.below_rest
        if tolerance is None:
            return
        ids = [i for i in self.markers.ids if i in trusted and i != self.markers.reference]
        if not ids:
            return
        heights = to_reference(np.array([trusted[i].translation for i in ids]), *pose)[:, 2]
        rest = np.array([self.markers.resting_heights.get(i, 0.0) for i in ids])
        for k in np.flatnonzero(sunken(heights, rest, tolerance)):
            rejected[ids[k]] = (f"marker {1000 * heights[k]:.0f} mm over the table, under its resting height "
                                f"{1000 * rest[k]:.0f} mm")
            positions[self.markers.ids.index(ids[k])] = np.nan

    def _drop_jumps(self, t: float, positions: np.ndarray, rejected: dict[int, str]) -> None:
        """Set to NaN (and give the reason in ``rejected``) the rows of ``positions`` (reference frame, metres)
        that moved farther since their last accepted measurement than ``pose_checks.max_speed`` allows."""
        if t < self._hold.previous_time:
            return  # time went back: the hold starts afresh
        if self.markers.pose_checks.max_speed is None:
            return
        last, when = self._hold.last_seen
        for row in np.flatnonzero(jumps(positions, last, t - when, self.markers.pose_checks.max_speed)):
            marker_id = self.markers.ids[row]
            if marker_id != self.markers.reference:
                moved = float(np.linalg.norm(positions[row] - last[row]))
                rejected[marker_id] = f"jumped {1000 * moved:.0f} mm in {t - when[row]:.3f} s"
                positions[row] = np.nan

    def draw(self, image: np.ndarray, encoding: str, result: FeatureFrameResult) -> np.ndarray:
        """A BGR copy of ``image`` with the detected markers outlined and their axes drawn (half a side long)."""
        canvas = to_bgr(image, encoding)
        if not result.observations:
            return canvas
        observations = list(result.observations.values())
        corners = [o.corners.reshape(1, 4, 2).astype(np.float32) for o in observations]
        ids = np.array([[o.marker_id] for o in observations], dtype=np.int32)
        cv2.aruco.drawDetectedMarkers(canvas, corners, ids)
        if self.camera is not None:
            for o in observations:
                cv2.drawFrameAxes(canvas, self.camera.matrix, self.camera.distortion, o.rvec, o.translation,
                                  self.markers.length_of(o.marker_id) / 2.0, 2)
        return canvas
