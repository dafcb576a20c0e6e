"""The two configuration files of perception: camera intrinsics and markers.

**Camera** — the ROS ``camera_info`` YAML format (what ``camera_calibration`` writes)::

    image_width: 640                 # pixels
    image_height: 480
    camera_name: camera
    camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}   # pixels
    distortion_model: plumb_bob      # or rational_polynomial
    distortion_coefficients: {rows: 1, cols: 5, data: [k1, k2, p1, p2, k3]}

(``rectification_matrix`` and ``projection_matrix`` may be present; they are not used: poses are
estimated from the raw image with the camera matrix and the distortion coefficients.)

**Markers** — which ArUco markers to track and what they are (every key is documented in
``docs/perception.md``)::

    dictionary: DICT_4X4_50          # an OpenCV predefined dictionary
    marker_length: 0.06              # metres, side of the black square
    markers: {0: hand, 1: trash, 2: trashcan}   # id -> object name, in feature order
    marker_lengths: {10: 0.10}       # optional per-id side length, metres
    reference: 10                    # optional id of the marker whose frame the features are in
    hold_time: 0.3                   # seconds an occluded object keeps its last position
    reference_hold_time: 5.0         # seconds an occluded reference keeps its last pose
    features: [d_hand_trash, ...]    # optional subset of the feature names
    corner_refinement: lines         # lines | none | subpix | contour | apriltag
    threshold_cascade: true          # the smallest threshold window alone, the others only for a missing marker
    edge_bias_correction: true       # lines only: correct the camera's edge bias (measured on the markers)
    detector_parameters: {}          # optional cv2.aruco.DetectorParameters fields
    object_frames:                   # optional: where each marker sits on its object
      0: {translation: [0.02, 0.0, -0.06]}                    # marker -> object point, marker frame, metres
      10: {translation: [-0.30, 0.22, 0.0], rotation: [0, 0, 0, 1]}   # quaternion x, y, z, w (or rpy: [r, p, y])
    object_permanence:               # optional: an object at rest stays known while hidden, if nothing moved it
      movers: [hand]                 # what moves objects: never a cover
      footprint: 0.03                # metres: a cover's point at most this far sideways from the hidden one's
      height: 0.08                   # metres: and above it by at most this much (the reference's z)
    resting_heights: {1: 0.03}       # optional: a marker's centre over the table when its object rests on it

Every problem raises :class:`~bt_learner_ros.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import cv2
import numpy as np
import yaml

from bt_learner_ros.data.features import FeatureLayout
from bt_learner_ros.errors import ConfigError

#: ``corner_refinement`` values and the OpenCV ``cornerRefinementMethod`` the ArUco detector runs with.
#: ``lines`` is ours: the detector's unrefined corners, then each side's edge located to sub-pixel
#: precision along its length and fitted with a line; corners are where adjacent lines meet
#: (see :func:`bt_learner_ros.perception.detector.refine_corners_lines`); then the lines are moved by the
#: camera's edge bias measured on the markers' black borders (``edge_bias_correction``).
CORNER_REFINEMENTS: dict[str, int] = {
    "none": cv2.aruco.CORNER_REFINE_NONE,
    "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
    "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
    "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
    "lines": cv2.aruco.CORNER_REFINE_NONE,
}
#: The default corner refinement: the most accurate one at the required speed in
#: ``benchmarks/bench_perception.py`` (see docs/perception.md for the figures).
DEFAULT_CORNER_REFINEMENT = "lines"
DEFAULT_HOLD_TIME = 0.3
#: Distortion models ``cv2.solvePnP`` understands, with the coefficient counts it accepts.
DISTORTION_MODELS: dict[str, tuple[int, ...]] = {
    "plumb_bob": (0, 4, 5),
    "rational_polynomial": (0, 4, 5, 8, 12, 14),
}
MARKER_KEYS = (
    "dictionary", "marker_length", "markers", "marker_lengths", "reference", "hold_time",
    "reference_hold_time", "features", "corner_refinement", "edge_bias_correction", "detector_parameters",
    "object_frames", "pose_checks", "object_permanence", "resting_heights", "threshold_cascade",
)
#: Keys of one ``object_frames`` entry.
OBJECT_FRAME_KEYS = ("translation", "rotation", "rpy")


def dictionary_names() -> list[str]:
    """The names of OpenCV's predefined ArUco dictionaries (``DICT_4X4_50``, ...)."""
    return sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))


def dictionary_size(name: str) -> int:
    """How many marker ids dictionary ``name`` has (ids are 0 .. size-1)."""
    return int(cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)).bytesList.shape[0])


@dataclass(frozen=True, eq=False)
class CameraModel:
    """Pinhole camera intrinsics.

    Attributes:
        width, height: image size, pixels.
        matrix: camera matrix K, shape (3, 3), pixels.
        distortion: distortion coefficients, shape (n,) (OpenCV order k1, k2, p1, p2[, k3, ...]).
        distortion_model: ``plumb_bob`` or ``rational_polynomial``.
        name: the camera's name.
    """

    width: int
    height: int
    matrix: np.ndarray
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(5))
    distortion_model: str = "plumb_bob"
    name: str = ""

    @classmethod
    def pinhole(cls, width: int, height: int, focal: float, name: str = "") -> "CameraModel":
        """A distortion-free camera with focal length ``focal`` (pixels) and the principal point centred."""
        matrix = np.array([[focal, 0.0, (width - 1) / 2.0], [0.0, focal, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
        return cls(width, height, matrix, np.zeros(5), "plumb_bob", name)

    def same_as(self, other: "CameraModel | None") -> bool:
        """Whether ``other`` has the same size and intrinsics."""
        return (other is not None and (self.width, self.height) == (other.width, other.height)
                and np.array_equal(self.matrix, other.matrix) and np.array_equal(self.distortion, other.distortion))


def make_camera(width: Any, height: Any, matrix: Any, distortion: Any, distortion_model: str = "plumb_bob",
                name: str = "", source: str = "camera") -> CameraModel:
    """A validated :class:`CameraModel`; raise ConfigError prefixed with ``source`` when something is wrong.

    Args:
        width, height: image size, pixels (positive integers).
        matrix: the 9 entries of K, row-major (pixels), or a (3, 3) array.
        distortion: the distortion coefficients (any length ``distortion_model`` accepts).
        distortion_model: ``plumb_bob`` or ``rational_polynomial`` (an empty string means plumb_bob).
        source: what the values came from (a file name, ``camera_info``), for the messages.
    """
    for key, value in (("image_width", width), ("image_height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
            raise ConfigError(f"{source}: key {key!r}: expected a positive number of pixels, got {value!r}")
    try:
        k = np.asarray(matrix, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{source}: key 'camera_matrix': expected 9 numbers, got {matrix!r}") from err
    if k.size != 9 or not np.all(np.isfinite(k)):
        raise ConfigError(f"{source}: key 'camera_matrix': expected 9 finite numbers, got {k.size} values")
    k = k.reshape(3, 3)
    if k[0, 0] <= 0 or k[1, 1] <= 0 or not np.allclose(k[2], [0.0, 0.0, 1.0]) or k[1, 0] != 0:
        raise ConfigError(f"{source}: key 'camera_matrix': expected [fx, s, cx, 0, fy, cy, 0, 0, 1] with fx, fy > 0, "
                          f"got {k.reshape(-1).tolist()}")
    model = distortion_model or "plumb_bob"
    if model not in DISTORTION_MODELS:
        raise ConfigError(f"{source}: key 'distortion_model': expected one of {sorted(DISTORTION_MODELS)}, "
                          f"got {distortion_model!r}")
    try:
        d = np.asarray(distortion if distortion is not None else [], dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{source}: key 'distortion_coefficients': expected numbers, got {distortion!r}") from err
    if d.size not in DISTORTION_MODELS[model] or not np.all(np.isfinite(d)):
        raise ConfigError(f"{source}: key 'distortion_coefficients': {model} expects "
                          f"{' or '.join(map(str, DISTORTION_MODELS[model]))} finite numbers, got {d.size}")
    return CameraModel(int(width), int(height), k, d, model, str(name or ""))


def _load_yaml_mapping(path: Path, what: str) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{path}: cannot read {what} file ({err.strerror or err})") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(f"{path}: not valid YAML{where} ({problem})") from err
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of keys at top level, got {type(data).__name__}")
    return data


def _matrix_data(data: Mapping, key: str, source: str, required: bool = True) -> Any:
    """The ``data`` list of a ROS YAML matrix ``{rows, cols, data}`` under ``key``."""
    if key not in data:
        if required:
            raise ConfigError(f"{source}: missing key {key!r}")
        return None
    value = data[key]
    if isinstance(value, Mapping):
        if "data" not in value:
            raise ConfigError(f"{source}: key '{key}.data' is missing")
        values = value["data"]
        rows, cols = value.get("rows"), value.get("cols")
        if isinstance(values, list) and isinstance(rows, int) and isinstance(cols, int) and rows * cols != len(values):
            raise ConfigError(f"{source}: key {key!r}: rows x cols = {rows} x {cols} but data has {len(values)} values")
        value = values
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise ConfigError(f"{source}: key {key!r}: expected a list of numbers (or {{rows, cols, data}}), got {value!r}")
    return value


def camera_from_dict(data: Mapping, source: str = "camera") -> CameraModel:
    """A camera from the mapping of a ``camera_info`` YAML file; errors are prefixed with ``source``."""
    for key in ("image_width", "image_height"):
        if key not in data:
            raise ConfigError(f"{source}: missing key {key!r}")
    matrix = _matrix_data(data, "camera_matrix", source)
    distortion = _matrix_data(data, "distortion_coefficients", source, required=False)
    model = data.get("distortion_model", "plumb_bob")
    if not isinstance(model, str):
        raise ConfigError(f"{source}: key 'distortion_model': expected a name, got {model!r}")
    return make_camera(data["image_width"], data["image_height"], matrix, distortion or [], model,
                       str(data.get("camera_name", "")), source)


PACKAGE_CONFIG = Path(__file__).resolve().parents[2] / "config"
"""The package's configuration files in the source tree (``config/``)."""


def package_config_file(name: str) -> Path:
    """A file of the package's ``config/``: the source tree's, else the installed share directory's
    (``share/bt_learner_ros/config/<name>``).

    Raises:
        ConfigError: neither has it.
    """
    candidates = [PACKAGE_CONFIG / name]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("bt_learner_ros")) / "config" / name)
    except (ImportError, LookupError, ValueError):
        pass
    for path in candidates:
        if path.is_file():
            return path
    raise ConfigError(f"no configuration file {name} in the package's config folder")


def load_camera(path: str | Path) -> CameraModel:
    """Read a camera from a ROS ``camera_info`` YAML file."""
    path = Path(path)
    return camera_from_dict(_load_yaml_mapping(path, "camera"), str(path))


@dataclass(frozen=True, eq=False)
class ObjectFrame:
    """Where a marker sits on its object: the static transform marker -> object, as a ROS static transform
    (``tf2_ros`` ``static_transform_publisher`` with the marker's frame as parent and the object's as child).

    A point ``p`` given in the object's frame is ``rotation @ p + translation`` in the marker's frame, so the
    object's reference point (its origin) is at ``translation`` in the marker's frame.

    Attributes:
        translation: the object's reference point in the marker's frame (x right, y up as printed, z out of
            the printed side), shape (3,), metres.
        rotation: the object frame's axes in the marker's frame (object -> marker rotation), shape (3, 3).
    """

    translation: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    @classmethod
    def at(cls, x: float, y: float, z: float) -> "ObjectFrame":
        """An object frame with the marker's axes whose origin is at (x, y, z) in the marker's frame, metres."""
        return cls(np.array([x, y, z], dtype=float), np.eye(3))

    def in_camera(self, rotation: np.ndarray, translation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The object's pose in the camera frame from its marker's pose there (marker -> camera).

        Args:
            rotation: marker -> camera rotation, shape (3, 3).
            translation: the marker's centre in the camera frame, shape (3,), metres.

        Returns:
            object -> camera rotation, shape (3, 3), and the object's reference point in the camera frame,
            shape (3,), metres: ``rotation @ self.rotation`` and ``rotation @ self.translation + translation``.
        """
        rotation = np.asarray(rotation, dtype=float)
        return rotation @ self.rotation, rotation @ self.translation + np.asarray(translation, dtype=float)

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, ObjectFrame) and np.allclose(self.translation, other.translation, atol=1e-12)
                and np.allclose(self.rotation, other.rotation, atol=1e-12))

    def __repr__(self) -> str:
        return f"ObjectFrame(translation={self.translation.tolist()}, rotation={self.rotation.tolist()})"


@dataclass(frozen=True)
class PoseChecks:
    """Limits of the poses published as measurements (:mod:`bt_learner_ros.perception.trust`); None = that
    check off.

    Attributes:
        edge_straightness: reject a marker whose least straight edge scatters more than this many times
            the camera's typical value about its fitted line (``lines`` refinement). 3: the rendered
            sequences' good markers reach 2.7 times their median (p99.9), the real photos' 1.4 times;
            the partly hidden markers that are centimetres off read 3-13 times.
        max_reprojection_error: reject a pose whose corners reproject farther than this, RMS pixels.
            1 px: the real photos' markers reach 0.64 px, the rendered sequences' good ones 0.2 px (p99.9).
        ambiguity: reject a pose whose IPPE alternative fits nearly as well (best error / other error above
            this) when the two put the object's point apart (``trust.AMBIGUITY_TOLERANCE``). 0.6: the
            rendered sequences' good poses stay under 0.56 (p99.9).
        max_speed: reject a measurement that moved faster than this since the last accepted one, m/s
            (plus ``trust.JUMP_TOLERANCE``). 3 m/s: an object dropped from 45 cm (a hand's height above
            the table) lands at 3 m/s; a reaching hand peaks at 1-1.5 m/s (the simulated tasks' hand: 0.5
            m/s, the trash dropped into the can: 2.1 m/s).
        margin_overlap: reject a marker whose outline comes closer to a nearer marker's outline than this
            many of the nearer marker's bits (:func:`bt_learner_ros.perception.trust.margin_overlaps`): the
            nearer marker's white margin (one bit) then lies over its quiet zone or its black square, and
            may cut a side straight and uniformly, which no other check sees. 1.5: the rendered sequences'
            markers cut by the hand's margin lay 3.6-5.2 px from the hand's or a cube's outline (1.1-1.3
            of their bits); markers printed apart (the real photos' ChArUco board: about 13 bits) are not
            touched. Off (None) by default: at 1.5 it also rejects a carried cube's marker next to the hand's
            for up to 1.3 s (longer than ``hold_time``) in the stacking sequences, an effect on learning
            through the camera not measured yet (``benchmarks/bench_occlusion.py`` figures in
            docs/perception.md).
        below_rest: with a reference, reject a marker whose centre lies lower than its resting height
            (``resting_heights``, else the reference's plane: the table) by more than this, metres: nothing
            sinks into the table, but a marker partly covered looks smaller, hence farther along the
            viewing ray, hence lower. 0.01 m: the rendered tidy sequences' good poses read at most 5.7 mm
            low (p99.9, 6 mm at worst), the partly covered paper in the trashcan 51 mm low.
    """

    edge_straightness: float | None = 2.0
    max_reprojection_error: float | None = 1.0
    ambiguity: float | None = 0.6
    max_speed: float | None = 3.0
    margin_overlap: float | None = None
    below_rest: float | None = 0.01

    @classmethod
    def off(cls) -> "PoseChecks":
        """Every check off: every detected pose is a measurement."""
        return cls(None, None, None, None, None, None)


@dataclass(frozen=True)
class PermanenceRule:
    """When an unseen object at rest stays known beyond ``hold_time`` (object permanence,
    :class:`bt_learner_ros.perception.permanence.ObjectPermanence`): while *covered* by another object put on
    it, or while no mover comes near it.

    Attributes:
        movers: the objects that move others (the hand): never a cover; while one is within
            ``permanence.MOVER_REACH`` of a cover, the cover may be in its grasp and the hidden object stays
            put, otherwise it moves with its cover (a stack pushed as a whole); a hidden object that is not
            covered stays known while every mover is farther than that from it.
        footprint: a cover's point lies at most this far from the hidden object's point across the
            reference's z axis, metres (the object's half side and how far off centre things are put on it).
        height: and at most this much higher along the reference's z axis (up, for a reference lying on the
            table), metres (the distance between the points of an object and one resting on it, plus margin).
    """

    movers: tuple[str, ...]
    footprint: float
    height: float


#: Keys of ``object_permanence``.
PERMANENCE_KEYS = ("movers", "footprint", "height")


#: Keys of ``pose_checks``.
POSE_CHECK_KEYS = ("edge_straightness", "max_reprojection_error", "ambiguity", "max_speed", "margin_overlap",
                   "below_rest")


#: The frame of a marker that gives no ``object_frames`` entry: the object's point is the marker's centre.
MARKER_CENTRE = ObjectFrame.at(0.0, 0.0, 0.0)


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The rotation of the unit quaternion (x, y, z, w) (ROS ``geometry_msgs/Quaternion`` order), shape (3, 3)."""
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The rotation of fixed-axis roll, pitch, yaw (radians; ROS ``tf2`` ``setRPY``: Rz(yaw) Ry(pitch) Rx(roll)),
    shape (3, 3)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class MarkerConfig:
    """What the markers file says (see the module docstring and ``docs/perception.md``).

    Attributes:
        dictionary: OpenCV predefined dictionary name, e.g. ``DICT_4X4_50``.
        marker_length: default side length of a marker's black square, metres.
        markers: ``id -> object name``, in feature (configuration) order.
        marker_lengths: per-id side lengths overriding ``marker_length``, metres.
        reference: id of the reference marker (features in its frame), or None for the camera frame.
        hold_time: seconds an unseen object keeps its last position (0 = none).
        reference_hold_time: seconds an unseen reference marker keeps its last pose.
        features: optional subset of feature names to publish, or None for all.
        corner_refinement: ``lines``, ``none``, ``subpix``, ``contour`` or ``apriltag``.
        edge_bias_correction: with ``lines``, move the located edges by the camera's edge bias measured on
            the markers' borders (:func:`bt_learner_ros.perception.detector.measure_edge_bias`).
        detector_parameters: extra ``cv2.aruco.DetectorParameters`` fields, by name.
        object_frames: per marker id, where it sits on its object (:class:`ObjectFrame`); a marker without
            one stands for its object at its centre.
        pose_checks: the limits of poses published as measurements (:class:`PoseChecks`).
        object_permanence: when an unseen object hidden under another stays known (:class:`PermanenceRule`), or None.
        resting_heights: per marker id, the height of its centre over the reference's plane (the table) when
            its object rests on the table, metres; a marker without one rests at 0 at the lowest
            (``pose_checks.below_rest``).
        threshold_cascade: run the ArUco detector's adaptive-threshold windows as a cascade: the smallest
            window alone, and the others only when a configured marker is still missing
            (:class:`bt_learner_ros.perception.detector.MarkerDetector`), and for a marker missing after all
            of them the bits read again from the middle of each cell
            (:data:`~bt_learner_ros.perception.detector.RETRY_IGNORED_MARGIN`); False: every window on every
            image, as OpenCV does.
    """

    dictionary: str
    marker_length: float
    markers: dict[int, str]
    marker_lengths: dict[int, float] = field(default_factory=dict)
    reference: int | None = None
    hold_time: float = DEFAULT_HOLD_TIME
    reference_hold_time: float = DEFAULT_HOLD_TIME
    features: tuple[str, ...] | None = None
    corner_refinement: str = DEFAULT_CORNER_REFINEMENT
    detector_parameters: dict[str, Any] = field(default_factory=dict)
    edge_bias_correction: bool = True
    object_frames: dict[int, ObjectFrame] = field(default_factory=dict)
    pose_checks: PoseChecks = field(default_factory=PoseChecks)
    object_permanence: PermanenceRule | None = None
    resting_heights: dict[int, float] = field(default_factory=dict)
    threshold_cascade: bool = True

    def object_frame(self, marker_id: int) -> ObjectFrame:
        """Where marker ``marker_id`` sits on its object (the marker's centre when the file gives nothing)."""
        return self.object_frames.get(marker_id, MARKER_CENTRE)

    @property
    def objects(self) -> tuple[str, ...]:
        """Object names in configuration order."""
        return tuple(self.markers.values())

    @property
    def ids(self) -> tuple[int, ...]:
        """Marker ids of the objects, in configuration order."""
        return tuple(self.markers)

    def length_of(self, marker_id: int) -> float:
        """Side length of marker ``marker_id``, metres."""
        return self.marker_lengths.get(marker_id, self.marker_length)

    @property
    def frame_id(self) -> str:
        """Name of the features' frame: the reference object (``marker_<id>`` if it is no object), or ``""``
        for the camera's frame."""
        if self.reference is None:
            return ""
        return self.markers.get(self.reference, f"marker_{self.reference}")

    def layout(self) -> FeatureLayout:
        """The feature layout of the tracked objects (and of the ``features`` subset)."""
        return FeatureLayout(self.objects, self.features)


def _number(data: Mapping, key: str, source: str, default: float | None, minimum: float = 0.0,
            strict: bool = False) -> float:
    if key not in data or data[key] is None:
        if default is None:
            raise ConfigError(f"{source}: missing key {key!r}")
        return default
    value = data[key]
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < minimum or (strict and value == minimum):
        bound = f"> {minimum}" if strict else f">= {minimum}"
        raise ConfigError(f"{source}: key {key!r}: expected a number {bound}, got {value!r}")
    return float(value)


def _marker_id(value: Any, key: str, source: str, size: int, dictionary: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < size:
        raise ConfigError(f"{source}: key {key!r}: expected a marker id 0..{size - 1} of {dictionary}, got {value!r}")
    return int(value)


def _detector_parameters(value: Any, source: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{source}: key 'detector_parameters': expected a mapping of field: value, got {value!r}")
    defaults = cv2.aruco.DetectorParameters()
    out: dict[str, Any] = {}
    for name, setting in value.items():
        key = f"detector_parameters.{name}"
        if name == "cornerRefinementMethod":
            raise ConfigError(f"{source}: key {key!r}: set it with the key 'corner_refinement'")
        if not isinstance(name, str) or name.startswith("_") or not hasattr(defaults, name) \
                or callable(getattr(defaults, name)):
            raise ConfigError(f"{source}: key {key!r}: not a field of cv2.aruco.DetectorParameters")
        current = getattr(defaults, name)
        if isinstance(current, bool):
            ok = isinstance(setting, bool)
        elif isinstance(current, int):
            ok = isinstance(setting, int) and not isinstance(setting, bool)
        else:
            ok = isinstance(setting, (int, float)) and not isinstance(setting, bool)
        if not ok:
            raise ConfigError(f"{source}: key {key!r}: expected a {type(current).__name__}, got {setting!r}")
        try:
            setattr(defaults, name, setting)
        except (TypeError, ValueError, OverflowError, cv2.error) as err:
            raise ConfigError(f"{source}: key {key!r}: {err}") from err
        out[name] = setting
    return out


def markers_from_dict(data: Mapping, source: str = "markers") -> MarkerConfig:
    """A :class:`MarkerConfig` from the mapping of a markers YAML file; errors are prefixed with ``source``."""
    unknown = [str(k) for k in data if k not in MARKER_KEYS]
    if unknown:
        raise ConfigError(f"{source}: unknown key {unknown[0]!r} (known keys: {', '.join(MARKER_KEYS)})")
    if "dictionary" not in data:
        raise ConfigError(f"{source}: missing key 'dictionary' (e.g. DICT_4X4_50)")
    dictionary = data["dictionary"]
    names = dictionary_names()
    if not isinstance(dictionary, str) or dictionary not in names:
        raise ConfigError(f"{source}: key 'dictionary': unknown ArUco dictionary {dictionary!r} "
                          f"(expected one of {', '.join(names)})")
    size = dictionary_size(dictionary)
    marker_length = _number(data, "marker_length", source, None, strict=True)

    raw_markers = data.get("markers")
    if not isinstance(raw_markers, Mapping) or not raw_markers:
        raise ConfigError(f"{source}: key 'markers': expected a non-empty mapping id: object name, got {raw_markers!r}")
    markers: dict[int, str] = {}
    for marker_id, name in raw_markers.items():
        key = f"markers.{marker_id}"
        marker_id = _marker_id(marker_id, key, source, size, dictionary)
        if not isinstance(name, str) or not name or "_" in name or name != name.strip():
            raise ConfigError(f"{source}: key {key!r}: expected an object name without '_' or spaces at its ends "
                              f"(feature names are d_<a>_<b>), got {name!r}")
        if name in markers.values():
            raise ConfigError(f"{source}: key {key!r}: object {name!r} already has a marker; one marker per object")
        markers[marker_id] = name

    raw_lengths = data.get("marker_lengths") or {}
    if not isinstance(raw_lengths, Mapping):
        raise ConfigError(f"{source}: key 'marker_lengths': expected a mapping id: metres, got {raw_lengths!r}")
    marker_lengths = {
        _marker_id(k, f"marker_lengths.{k}", source, size, dictionary): _length(v, k, source)
        for k, v in raw_lengths.items()
    }

    reference = None
    if data.get("reference") is not None:
        reference = _marker_id(data["reference"], "reference", source, size, dictionary)
    hold_time = _number(data, "hold_time", source, DEFAULT_HOLD_TIME)
    reference_hold_time = _number(data, "reference_hold_time", source, hold_time)

    features = data.get("features")
    if features is not None:
        if not isinstance(features, Sequence) or isinstance(features, str) \
                or not all(isinstance(f, str) for f in features) or not features:
            raise ConfigError(f"{source}: key 'features': expected a non-empty list of feature names, got {features!r}")
        features = tuple(features)

    refinement = data.get("corner_refinement", DEFAULT_CORNER_REFINEMENT)
    if refinement not in CORNER_REFINEMENTS:
        raise ConfigError(f"{source}: key 'corner_refinement': expected one of {', '.join(CORNER_REFINEMENTS)}, "
                          f"got {refinement!r}")
    correction = data.get("edge_bias_correction", True)
    if not isinstance(correction, bool):
        raise ConfigError(f"{source}: key 'edge_bias_correction': expected true or false, got {correction!r}")
    cascade = data.get("threshold_cascade", True)
    if not isinstance(cascade, bool):
        raise ConfigError(f"{source}: key 'threshold_cascade': expected true or false, got {cascade!r}")
    wanted = set(markers) | ({reference} if reference is not None else set())
    config = MarkerConfig(dictionary, marker_length, markers, marker_lengths, reference, hold_time,
                          reference_hold_time, features, refinement,
                          _detector_parameters(data.get("detector_parameters"), source), correction,
                          _object_frames(data.get("object_frames"), source, size, dictionary, wanted),
                          _pose_checks(data.get("pose_checks", True), source),
                          _permanence_rule(data.get("object_permanence"), source, markers, reference),
                          _resting_heights(data.get("resting_heights"), source, size, dictionary, set(markers)),
                          cascade)
    try:
        config.layout()
    except ConfigError as err:
        raise ConfigError(f"{source}: key 'features': {err}") from err
    return config


def _vector(value: Any, key: str, source: str, n: int, what: str) -> np.ndarray:
    ok = isinstance(value, Sequence) and not isinstance(value, str) and len(value) == n and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if not ok:
        raise ConfigError(f"{source}: key {key!r}: expected {what}, got {value!r}")
    return np.asarray(value, dtype=float)


def _entries_by_marker(value: Any, name: str, expected: str, source: str, size: int, dictionary: str,
                       allowed: set[int], not_allowed: str) -> list[tuple[int, str, Any]]:
    """The entries ``(marker id, key, value)`` of the mapping ``id: value`` under key ``name`` (none when
    absent), each id checked to be one of ``dictionary`` (of ``size`` ids) and in ``allowed``.

    Raises:
        ConfigError: ``value`` is no mapping (``expected a <expected>``), an id is no marker id of the
            dictionary, or not allowed (``marker <id> <not_allowed>``).
    """
    if value is None:
        return []
    if not isinstance(value, Mapping):
        raise ConfigError(f"{source}: key {name!r}: expected {expected}, got {value!r}")
    entries = []
    for raw_id, entry in value.items():
        key = f"{name}.{raw_id}"
        marker_id = _marker_id(raw_id, key, source, size, dictionary)
        if marker_id not in allowed:
            raise ConfigError(f"{source}: key {key!r}: marker {marker_id} {not_allowed}")
        entries.append((marker_id, key, entry))
    return entries


def _object_frames(value: Any, source: str, size: int, dictionary: str, wanted: set[int]) -> dict[int, ObjectFrame]:
    """The ``object_frames`` mapping ``id: {translation: [x, y, z], rotation: [qx, qy, qz, qw] | rpy: [r, p, y]}``."""
    frames: dict[int, ObjectFrame] = {}
    for marker_id, key, entry in _entries_by_marker(
            value, "object_frames", "a mapping id: {translation: [x, y, z]}", source, size, dictionary, wanted,
            "is neither in 'markers' nor the 'reference'"):
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{source}: key {key!r}: expected {{translation: [x, y, z]}} (metres, in the marker's "
                              f"frame), got {entry!r}")
        unknown = [str(k) for k in entry if k not in OBJECT_FRAME_KEYS]
        if unknown:
            raise ConfigError(f"{source}: key '{key}.{unknown[0]}': unknown (expected translation and rotation "
                              "or rpy)")
        if "translation" not in entry:
            raise ConfigError(f"{source}: key '{key}.translation' is missing (the object's point in the marker's "
                              "frame, [x, y, z] metres)")
        translation = _vector(entry["translation"], f"{key}.translation", source, 3, "[x, y, z] in metres")
        if "rotation" in entry and "rpy" in entry:
            raise ConfigError(f"{source}: key {key!r}: give the rotation as 'rotation' (quaternion) or 'rpy', "
                              "not both")
        rotation = np.eye(3)
        if "rotation" in entry:
            q = _vector(entry["rotation"], f"{key}.rotation", source, 4, "a unit quaternion [x, y, z, w]")
            if abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
                raise ConfigError(f"{source}: key '{key}.rotation': expected a unit quaternion [x, y, z, w], "
                                  f"got norm {np.linalg.norm(q):.4g}")
            rotation = quaternion_matrix(*(q / np.linalg.norm(q)))
        elif "rpy" in entry:
            rotation = rpy_matrix(*_vector(entry["rpy"], f"{key}.rpy", source, 3, "[roll, pitch, yaw] in radians"))
        frames[marker_id] = ObjectFrame(translation, rotation)
    return frames


def _pose_checks(value: Any, source: str) -> PoseChecks:
    """``pose_checks``: true (the defaults), false (all off) or a mapping of limits (null = that check off)."""
    if value is True:
        return PoseChecks()
    if value is False or value is None:
        return PoseChecks.off()
    if not isinstance(value, Mapping):
        raise ConfigError(f"{source}: key 'pose_checks': expected true, false or a mapping of "
                          f"{', '.join(POSE_CHECK_KEYS)}, got {value!r}")
    unknown = [str(k) for k in value if k not in POSE_CHECK_KEYS]
    if unknown:
        raise ConfigError(f"{source}: key 'pose_checks.{unknown[0]}': unknown (expected {', '.join(POSE_CHECK_KEYS)})")
    limits: dict[str, float | None] = {}
    for key in POSE_CHECK_KEYS:
        if key not in value:
            continue
        limit = value[key]
        ok = limit is None or (isinstance(limit, (int, float)) and not isinstance(limit, bool)
                               and math.isfinite(limit) and limit > 0)
        if not ok:
            raise ConfigError(f"{source}: key 'pose_checks.{key}': expected a number > 0 or null (off), got {limit!r}")
        limits[key] = None if limit is None else float(limit)
    return dataclasses.replace(PoseChecks(), **limits)


def _permanence_rule(value: Any, source: str, markers: Mapping[int, str],
                     reference: int | None) -> PermanenceRule | None:
    """``object_permanence``: ``{movers: [names], footprint: metres, height: metres}`` (absent or null: none)."""
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ConfigError(f"{source}: key 'object_permanence': expected a mapping of {', '.join(PERMANENCE_KEYS)}, "
                          f"got {value!r}")
    unknown = [str(k) for k in value if k not in PERMANENCE_KEYS]
    missing = [k for k in PERMANENCE_KEYS if k not in value]
    if unknown or missing:
        what = f"'object_permanence.{unknown[0]}': unknown" if unknown else f"'object_permanence.{missing[0]}': missing"
        raise ConfigError(f"{source}: key {what} (expected {', '.join(PERMANENCE_KEYS)})")
    if reference is None:
        raise ConfigError(f"{source}: key 'object_permanence': needs a 'reference' lying on the table "
                          "(its z axis is up)")
    movers = value["movers"]
    if not isinstance(movers, Sequence) or isinstance(movers, str) \
            or not all(isinstance(m, str) and m in markers.values() for m in movers):
        raise ConfigError(f"{source}: key 'object_permanence.movers': expected a list of object names of 'markers', "
                          f"got {movers!r}")
    sizes = [_number({f"object_permanence.{k}": value[k]}, f"object_permanence.{k}", source, None, strict=True)
             for k in ("footprint", "height")]
    return PermanenceRule(tuple(movers), *sizes)


def _resting_heights(value: Any, source: str, size: int, dictionary: str, objects: set[int]) -> dict[int, float]:
    """``resting_heights``: ``id: metres`` for object markers (absent: none)."""
    heights: dict[int, float] = {}
    for marker_id, key, height in _entries_by_marker(value, "resting_heights", "a mapping id: metres", source, size,
                                                     dictionary, objects, "is no object of 'markers'"):
        if isinstance(height, bool) or not isinstance(height, (int, float)) or not math.isfinite(height):
            raise ConfigError(f"{source}: key {key!r}: expected a height in metres, got {height!r}")
        heights[marker_id] = float(height)
    return heights


def _length(value: Any, marker_id: Any, source: str) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    if not ok:
        raise ConfigError(f"{source}: key 'marker_lengths.{marker_id}': expected a side length > 0 in metres, "
                          f"got {value!r}")
    return float(value)


def load_markers(path: str | Path) -> MarkerConfig:
    """Read a markers YAML file."""
    path = Path(path)
    return markers_from_dict(_load_yaml_mapping(path, "markers"), str(path))
