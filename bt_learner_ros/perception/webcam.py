"""A simulated webcam over a table of marker-carrying objects: object positions rendered as camera images.

The objects carry the ArUco markers a perception configuration (a markers YAML,
:class:`~bt_learner_ros.perception.config.MarkerConfig`) names: every tracked object's marker lies
flat (marker x = table x, marker y = table y, printed side up) where the configuration's object frame
(``object_frames``: the static transform marker -> object) puts it: the object's point is at the object
frame's origin, so the marker's centre is that origin moved back by the transform. The reference marker
is the ``table`` object's, so the features perceived in the reference object's frame are the table
frame's, and the perceived features are the object features of the exact-feature simulation. A
fixed camera (:class:`CameraPlacement`) looks at the table from the demonstrator's side;
:class:`SimulatedCamera` renders a state through :class:`~bt_learner_ros.perception.render.RegionRenderer`
(the camera's lens distortion included) with what a real webcam adds:

- a textured table top and a darker floor behind it (not a flat grey page);
- Gaussian blur (focus, motion), per-pixel Gaussian noise and JPEG compression artefacts
  (``cv2.imencode``/``imdecode`` at a quality);
- occlusion as it happens: markers are painted far to near, so the hand's marker (with its white
  margin) hides an object's marker when it passes over it in the image (reaching over the trash,
  grasping), and an object dropped into a container may hide the container's marker;
- optional extra random occlusions: a dark blob (another hand, an arm) over one object for a short
  while, ``occlusion_rate`` times per second.

The simulated tasks' mounts are declared in :data:`bt_learner_ros.simulation.camera.MARKER_MOUNTS` and
written in their markers files (``config/sim_markers_<task>.yaml``, ``object_frames``), which both the
world and perception read. Opt-in like :mod:`.render`: the rest of perception never imports
this module. Everything in metres, seconds and pixels; nothing here imports rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from bt_learner_ros.errors import ConfigError
from bt_learner_ros.perception.config import CameraModel, MarkerConfig
from bt_learner_ros.perception.render import MarkerPose, RegionRenderer


@dataclass(frozen=True)
class CameraPlacement:
    """Where the camera stands and what it looks at, table frame, metres.

    Attributes:
        eye: the camera's optical centre, shape (3,).
        target: a point on the optical axis, shape (3,).
    """

    eye: tuple[float, float, float] = (0.05, -0.70, 1.10)
    target: tuple[float, float, float] = (0.05, 0.03, 0.10)

    def extrinsics(self) -> tuple[np.ndarray, np.ndarray]:
        """Table -> camera (OpenCV frame: x right, y down, z forward): ``p_cam = R @ p_table + t``.

        Returns:
            ``R`` shape (3, 3) and ``t`` shape (3,), metres.
        """
        eye, target = np.asarray(self.eye, dtype=float), np.asarray(self.target, dtype=float)
        forward = target - eye
        if np.linalg.norm(forward) < 1e-6:
            raise ConfigError(f"camera placement: eye {self.eye} and target {self.target} coincide")
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        if np.linalg.norm(right) < 1e-6:
            raise ConfigError("camera placement: looking straight down or up; tilt it a little")
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        rotation = np.stack([right, down, forward])
        return rotation, -rotation @ eye


#: How many pixel-noise frames :class:`SimulatedCamera` draws at start-up.
NOISE_FRAMES = 8


@dataclass(frozen=True)
class ImageQuality:
    """What the webcam adds to the ideal rendering.

    Attributes:
        blur_sigma: Gaussian blur standard deviation, pixels.
        noise_sigma: Gaussian pixel noise standard deviation, grey levels.
        jpeg_quality: JPEG quality 1..100 of the compression round trip; 0 = none.
        occlusion_rate: random extra occlusions per second (0 = only the scene's own).
        occlusion_seconds: how long one extra occlusion lasts, seconds.
        supersample: anti-aliasing factor of the rendering (1 = none).
    """

    blur_sigma: float = 0.6
    noise_sigma: float = 2.0
    jpeg_quality: int = 85
    occlusion_rate: float = 0.0
    occlusion_seconds: float = 0.2
    supersample: int = 2

    def __post_init__(self) -> None:
        if self.blur_sigma < 0 or self.noise_sigma < 0 or self.occlusion_rate < 0 or self.occlusion_seconds < 0:
            raise ConfigError(f"image quality: blur, noise and occlusion must be >= 0, got {self}")
        if not 0 <= int(self.jpeg_quality) <= 100:
            raise ConfigError(f"image quality: jpeg_quality must be 0 (none) .. 100, got {self.jpeg_quality}")
        if int(self.supersample) < 1:
            raise ConfigError(f"image quality: supersample must be >= 1, got {self.supersample}")


class SimulatedCamera:
    """Renders states of a task's objects as the images a webcam over the table would take.

    Args:
        camera: the camera's intrinsics and lens distortion (what its ``camera_info`` says).
        markers: the perception markers configuration: which id each object wears, and the sizes.
        objects: the object names, in the order of the rows of the positions to render.
        placement: the camera's pose over the table.
        quality: blur, noise, compression, extra occlusions.
        seed: seed of the noise and of the extra occlusions.

    Where each marker is drawn comes from ``markers.object_frames`` (a marker without one is centred on its
    object's point). The objects' frames have the table frame's axes.

    Raises:
        ConfigError: an object of ``markers`` that the task does not have, or a reference marker that is
            not the ``table`` object's (the table frame's origin).
    """

    def __init__(self, camera: CameraModel, markers: MarkerConfig, objects: Sequence[str],
                 placement: CameraPlacement | None = None, quality: ImageQuality | None = None,
                 seed: int = 0) -> None:
        self.camera = camera
        self.markers = markers
        self.objects = list(objects)
        self.placement = placement or CameraPlacement()
        self.quality = quality or ImageQuality()
        unknown = [name for name in markers.objects if name not in self.objects]
        if unknown:
            raise ConfigError(f"markers: objects {unknown} are not objects of the simulated task {self.objects}")
        if markers.reference is not None and markers.markers.get(markers.reference) != "table":
            raise ConfigError(f"markers: the reference marker {markers.reference} must be the 'table' object's "
                              "(the simulated table frame's origin)")
        self.rotation, self.translation = self.placement.extrinsics()
        #: (row in the positions, marker id, side length in metres, marker -> camera rotation (3, 3), the
        #: marker's centre relative to the object's point (3,), table frame, metres) of every marker
        self._drawn = []
        for marker_id, name in markers.markers.items():
            frame = markers.object_frame(marker_id)
            # object -> table is the identity: marker -> table is frame.rotation^T, and the object's point is
            # at frame.translation in the marker's frame, so the marker's centre is -R^T t from the object's
            to_marker = -frame.rotation.T @ frame.translation
            self._drawn.append((self.objects.index(name), marker_id, markers.length_of(marker_id),
                                self.rotation @ frame.rotation.T, to_marker))
        self.renderer = RegionRenderer(camera, markers.dictionary, supersample=int(self.quality.supersample),
                                       black=25, white=215)
        self.rng = np.random.default_rng(np.random.SeedSequence([int(seed), 11]))
        background = table_background(camera, self.rotation, self.translation, self.renderer.supersample,
                                      np.random.default_rng(np.random.SeedSequence([int(seed), 12])))
        #: the empty scene, float32 grey levels, shape (height, width)
        self.background = cv2.resize(background, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
        # pixel noise: frames drawn once, one picked and shifted at random per image (drawing 300 000
        # Gaussian numbers per frame would cost more than the rendering)
        noise_rng = np.random.default_rng(np.random.SeedSequence([int(seed), 13]))
        self._noise = [np.rint(noise_rng.normal(0.0, self.quality.noise_sigma, (camera.height, camera.width)))
                       .astype(np.int16) for _ in range(NOISE_FRAMES)] if self.quality.noise_sigma > 0 else []
        self._occlusion: tuple[float, int] | None = None  # (until, row)
        self._last_t = -math.inf

    def project(self, positions: np.ndarray) -> np.ndarray:
        """Pixel coordinates (distortion included) of table-frame points, shape (n, 3) -> (n, 2), pixels."""
        points = np.asarray(positions, dtype=float).reshape(-1, 3)
        rvec = cv2.Rodrigues(self.rotation)[0]
        pixels, _ = cv2.projectPoints(points, rvec, self.translation, self.camera.matrix, self.camera.distortion)
        return pixels.reshape(-1, 2)

    def to_camera(self, positions: np.ndarray) -> np.ndarray:
        """Table-frame points in the camera frame, shape (..., 3), metres."""
        return np.asarray(positions, dtype=float) @ self.rotation.T + self.translation

    def marker_poses(self, positions: np.ndarray) -> list[MarkerPose]:
        """The markers of the objects at ``positions`` (shape (n_objects, 3), table frame, metres; NaN rows
        are not drawn), flat and printed side up, in the camera frame."""
        positions = np.asarray(positions, dtype=float)
        poses = []
        for row, marker_id, length, rotation, mount in self._drawn:
            if np.isnan(positions[row]).any():
                continue
            poses.append(MarkerPose(marker_id, rotation, self.to_camera(positions[row] + mount), length))
        return poses

    def render(self, positions: np.ndarray, t: float | None = None) -> np.ndarray:
        """The webcam image of the objects at ``positions`` (shape (n_objects, 3), table frame, metres).

        Args:
            positions: one row per task object, in ``objects`` order; NaN rows are not drawn.
            t: the image's time, seconds (drives the extra occlusions; None = none).

        Returns:
            BGR image, uint8, shape (height, width, 3).
        """
        quality = self.quality
        canvas = self.renderer.render_over(self.marker_poses(positions), self.background, quality.blur_sigma)
        gray = np.clip(np.rint(canvas), 0, 255).astype(np.uint8)
        if t is not None and quality.occlusion_rate > 0:
            self._occlude(gray, np.asarray(positions, dtype=float), float(t))
        if self._noise:
            noise = self._noise[int(self.rng.integers(len(self._noise)))]
            shift = (int(self.rng.integers(self.camera.height)), int(self.rng.integers(self.camera.width)))
            noisy = gray.astype(np.int16) + np.roll(noise, shift, axis=(0, 1))
            gray = np.clip(noisy, 0, 255).astype(np.uint8)
        if quality.jpeg_quality > 0:
            ok, encoded = cv2.imencode(".jpg", gray, [cv2.IMWRITE_JPEG_QUALITY, int(quality.jpeg_quality)])
            if ok:
                gray = cv2.imdecode(encoded, cv2.IMREAD_GRAYSCALE)
        return cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)

    def _occlude(self, gray: np.ndarray, positions: np.ndarray, t: float) -> None:
        """Paint a dark blob over one random object's marker while an extra occlusion lasts."""
        quality = self.quality
        dt = t - self._last_t if math.isfinite(self._last_t) else 0.0
        self._last_t = t
        if self._occlusion is not None and t >= self._occlusion[0]:
            self._occlusion = None
        if self._occlusion is None and dt > 0 and self.rng.uniform() < 1.0 - math.exp(-quality.occlusion_rate * dt):
            rows = [row for row, marker_id, *_ in self._drawn if marker_id != self.markers.reference]
            if rows:
                self._occlusion = (t + quality.occlusion_seconds, int(self.rng.choice(rows)))
        if self._occlusion is None or np.isnan(positions[self._occlusion[1]]).any():
            return
        row = self._occlusion[1]
        length, mount = next((length, mount) for r, _, length, _, mount in self._drawn if r == row)
        centre = self.project(positions[row] + mount)[0]
        depth = float(self.to_camera(positions[row] + mount)[2])
        radius = int(round(0.8 * length * self.camera.matrix[0, 0] / max(depth, 1e-3)))
        cv2.circle(gray, (int(round(centre[0])), int(round(centre[1]))), max(radius, 3), 60, -1, cv2.LINE_AA)


def table_background(camera: CameraModel, rotation: np.ndarray, translation: np.ndarray, supersample: int,
                     rng: np.random.Generator, extent: tuple[float, float] = (0.6, 0.4)) -> np.ndarray:
    """The empty scene in the pinhole image at ``supersample`` times the resolution: a wood-like table
    top of half-widths ``extent`` (metres) on a darker floor.

    Returns:
        float32 grey levels, shape (height * supersample, width * supersample).
    """
    height, width = camera.height * supersample, camera.width * supersample
    texture_size = (256, 384)  # rows (table y), columns (table x)
    grain = cv2.resize(rng.normal(0.0, 1.0, (16, 48)).astype(np.float32), texture_size[::-1],
                       interpolation=cv2.INTER_CUBIC)
    fine = cv2.GaussianBlur(rng.normal(0.0, 1.0, texture_size).astype(np.float32), (0, 0), 1.5)
    texture = 165.0 + 9.0 * grain + 4.0 * fine
    corners = np.array([[-extent[0], extent[1], 0.0], [extent[0], extent[1], 0.0],
                        [extent[0], -extent[1], 0.0], [-extent[0], -extent[1], 0.0]])
    camera_points = corners @ rotation.T + translation
    k = camera.matrix.copy()
    k[:2, :] *= supersample
    k[0, 2] += (supersample - 1) / 2.0
    k[1, 2] += (supersample - 1) / 2.0
    projected = camera_points @ k.T
    dst = (projected[:, :2] / projected[:, 2:3]).astype(np.float32)
    rows, cols = texture_size
    src = np.array([[0, 0], [cols, 0], [cols, rows], [0, rows]], dtype=np.float32)
    homography = cv2.getPerspectiveTransform(src, dst)
    floor = np.full((height, width), 70.0, dtype=np.float32)
    table = cv2.warpPerspective(texture.astype(np.float32), homography, (width, height), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    mask = cv2.warpPerspective(np.ones(texture_size, np.float32), homography, (width, height),
                               flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return floor * (1.0 - mask) + table
