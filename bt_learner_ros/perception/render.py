"""Synthetic images of ArUco markers at known 3D poses, for tests and benchmarks (ground truth).

Each marker (black square of side ``length`` metres plus a white quiet zone) is a planar square at a
known pose; its image is projected through the camera's pinhole model (distortion is not rendered:
use a distortion-free camera) by a homography (``cv2.warpPerspective``), composited into the frame at
``supersample`` times the resolution and averaged down (``INTER_AREA``) so edges are anti-aliased.
Optional Gaussian blur (standard deviation in pixels) and Gaussian pixel noise (grey levels) follow.

Opt-in: the rest of the perception package never imports this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import cv2
import numpy as np

from bt_learner_ros.perception.config import CameraModel
from bt_learner_ros.perception.detector import marker_object_points
from bt_learner_ros.perception.errors import VideoError

#: A marker facing the camera: marker x = camera x, marker y = up (-camera y), marker z towards the camera.
FACING_CAMERA = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True, eq=False)
class MarkerPose:
    """A marker placed in the scene.

    Attributes:
        marker_id: the ArUco id to draw.
        rotation: marker -> camera rotation, shape (3, 3).
        translation: the marker's centre in the camera frame, shape (3,), metres.
        length: side of the black square, metres.
    """

    marker_id: int
    rotation: np.ndarray
    translation: np.ndarray
    length: float


def rotation_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """The rotation ``Rx(rx) @ Ry(ry) @ Rz(rz)`` (angles in radians), shape (3, 3)."""
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return x @ y @ z


def facing_pose(marker_id: int, position: Sequence[float], length: float, tilt_x: float = 0.0, tilt_y: float = 0.0,
                spin: float = 0.0) -> MarkerPose:
    """A marker at ``position`` (camera frame, metres) facing the camera, tilted about its own x and y axes and
    spun about its normal (radians)."""
    rotation = FACING_CAMERA @ rotation_xyz(tilt_x, tilt_y, spin)
    return MarkerPose(marker_id, rotation, np.asarray(position, dtype=float), float(length))


def random_pose(rng: np.random.Generator, camera: CameraModel, marker_id: int, length: float,
                depth: tuple[float, float] = (0.7, 1.1), max_tilt_deg: float = 30.0,
                margin_px: float = 40.0) -> MarkerPose:
    """A random marker pose: depth uniform in ``depth`` (metres), centre projected uniformly inside the image
    at least ``margin_px`` pixels from its edges, tilt up to ``max_tilt_deg`` about x and y, any spin."""
    z = rng.uniform(*depth)
    u = rng.uniform(margin_px, camera.width - 1 - margin_px)
    v = rng.uniform(margin_px, camera.height - 1 - margin_px)
    ray = np.linalg.solve(camera.matrix, np.array([u, v, 1.0]))
    tilt = math.radians(max_tilt_deg)
    return facing_pose(marker_id, ray * z, length, rng.uniform(-tilt, tilt), rng.uniform(-tilt, tilt),
                       rng.uniform(-math.pi, math.pi))


def supersampled_matrix(matrix: np.ndarray, factor: int) -> np.ndarray:
    """The camera matrix of an image ``factor`` times larger whose ``factor`` x ``factor`` blocks average to
    the original pixels (pixel centres at integer coordinates in both)."""
    k = np.asarray(matrix, dtype=float).copy()
    k[:2, :] *= factor
    k[0, 2] += (factor - 1) / 2.0
    k[1, 2] += (factor - 1) / 2.0
    return k


class MarkerRenderer:
    """Draws markers of one ArUco dictionary through one camera.

    Args:
        camera: the camera; a non-zero distortion is applied to the rendered image (see
            :func:`distortion_maps`), so that the image is what that lens would see.
        dictionary: OpenCV dictionary name, e.g. ``DICT_4X4_50``.
        quiet_zone_bits: width of the white border around each marker, in marker bits (cells).
        supersample: rendering resolution factor for anti-aliasing (1 = none).
        black, white, background: grey levels (0..255) of the marker's dark and light cells and of the scene.
    """

    def __init__(self, camera: CameraModel, dictionary: str = "DICT_4X4_50", quiet_zone_bits: float = 1.0,
                 supersample: int = 4, black: int = 30, white: int = 225, background: int = 120) -> None:
        self.camera = camera
        self.dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
        self.quiet_zone_bits = quiet_zone_bits
        self.supersample = int(supersample)
        self.black, self.white, self.background = black, white, background
        self._matrix = supersampled_matrix(camera.matrix, self.supersample)
        self._cache: dict[tuple[int, int], np.ndarray] = {}  # (marker id, pixels per bit) -> image
        self._bits = int(self.dictionary.markerSize) + 2  # with the one-bit black border
        self._pixels_per_bit = 24
        self._maps = distortion_maps(camera) if np.any(camera.distortion != 0) else None

    def marker_image(self, marker_id: int, pixels_per_bit: int | None = None) -> np.ndarray:
        """The marker with its quiet zone as a float32 grey image (levels ``black``/``white``), square, with
        ``pixels_per_bit`` pixels per bit (default 24; see :meth:`_texture`)."""
        ppb = int(pixels_per_bit or self._pixels_per_bit)
        key = (marker_id, ppb)
        if key not in self._cache:
            side = self._bits * ppb
            image = cv2.aruco.generateImageMarker(self.dictionary, marker_id, side, borderBits=1)
            pad = int(round(self.quiet_zone_bits * ppb))
            image = cv2.copyMakeBorder(image, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
            levels = self.black + (image.astype(np.float32) / 255.0) * (self.white - self.black)
            self._cache[key] = levels
        return self._cache[key]

    def _texture(self, marker_id: int, dst: np.ndarray) -> np.ndarray:
        """The marker image to warp onto the quadrilateral ``dst`` (its outer corners in canvas pixels, shape
        (4, 2)): the one whose bits are as many pixels wide as the canvas's, rounded up (at most 24).

        A print seen by a camera is integrated over each pixel's area. A warp samples its source at one
        point per canvas pixel, so a source much finer than the canvas puts every edge on the canvas's
        pixel grid -- after averaging the supersampled canvas down, edges along the pixel rows sit on
        multiples of 1/supersample pixels, up to a quarter of a pixel off at supersample 2: a 4.5 cm marker
        18 pixels wide 1.1 m away then looks up to 3 % too large or too small, its position centimetres
        off along the viewing ray. A source about as fine as the canvas turns each edge into a ramp one
        canvas pixel wide whose samples keep its position (``benchmarks/bench_occlusion.py``)."""
        # the mean side length, with NumPy's operations in NumPy's order (so the same number), on 4 corners
        x, y = dst[:, 0].tolist(), dst[:, 1].tolist()
        sides = [math.sqrt((x[k] - x[k - 3]) ** 2 + (y[k] - y[k - 3]) ** 2) for k in range(4)]
        side = (((sides[0] + sides[1]) + sides[2]) + sides[3]) / 4.0
        per_bit = side / (self._bits + 2 * self.quiet_zone_bits)
        return self.marker_image(marker_id, min(max(math.ceil(per_bit), 1), self._pixels_per_bit))

    def _outer_side(self, pose: MarkerPose) -> float:
        """Side of the marker plus its quiet zone, metres."""
        return pose.length * (self._bits + 2 * self.quiet_zone_bits) / self._bits

    def _composite(self, canvas: np.ndarray, pose: MarkerPose) -> None:
        corners3d = marker_object_points(self._outer_side(pose)) @ pose.rotation.T + pose.translation
        if np.any(corners3d[:, 2] <= 1e-3):
            return  # (partly) behind the camera
        projected = corners3d @ self._matrix.T
        dst = projected[:, :2] / projected[:, 2:3]
        height, width = canvas.shape
        x0, y0 = np.floor(dst.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(dst.max(axis=0)).astype(int) + 2
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, width), min(y1, height)
        if x1 <= x0 or y1 <= y0:
            return
        image = self._texture(pose.marker_id, dst)
        n = image.shape[0]
        src = np.array([[-0.5, -0.5], [n - 0.5, -0.5], [n - 0.5, n - 0.5], [-0.5, n - 0.5]], dtype=np.float32)
        homography = cv2.getPerspectiveTransform(src, (dst - [x0, y0]).astype(np.float32))
        size = (x1 - x0, y1 - y0)
        warped = cv2.warpPerspective(image, homography, size, flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        alpha = cv2.warpPerspective(np.ones_like(image), homography, size, flags=cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        region = canvas[y0:y1, x0:x1]
        region *= 1.0 - alpha
        region += warped  # premultiplied by alpha: the warp blends the marker with a zero border

    def render(self, poses: Iterable[MarkerPose], blur_sigma: float = 0.0, noise_sigma: float = 0.0,
               rng: np.random.Generator | None = None, background: np.ndarray | None = None) -> np.ndarray:
        """An image of the markers, BGR uint8, shape (height, width, 3).

        Args:
            poses: the markers to draw, painted in order (later ones on top).
            blur_sigma: Gaussian blur standard deviation, pixels (0 = none).
            noise_sigma: Gaussian noise standard deviation, grey levels (0 = none).
            rng: random generator for the noise.
            background: optional grey background, shape (height, width), uint8 or float.
        """
        s = self.supersample
        shape = (self.camera.height * s, self.camera.width * s)
        if background is None:
            canvas = np.full(shape, float(self.background), dtype=np.float32)
        else:
            canvas = cv2.resize(np.asarray(background, dtype=np.float32), shape[::-1], interpolation=cv2.INTER_LINEAR)
        # painter's order: far markers first
        for pose in sorted(poses, key=lambda p: -float(p.translation[2])):
            self._composite(canvas, pose)
        if s > 1:
            canvas = cv2.resize(canvas, (self.camera.width, self.camera.height), interpolation=cv2.INTER_AREA)
        if self._maps is not None:
            canvas = cv2.remap(canvas, *self._maps, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if blur_sigma > 0:
            canvas = cv2.GaussianBlur(canvas, (0, 0), blur_sigma)
        if noise_sigma > 0:
            rng = rng if rng is not None else np.random.default_rng()
            canvas = canvas + rng.normal(0.0, noise_sigma, canvas.shape).astype(np.float32)
        gray = np.clip(np.rint(canvas), 0, 255).astype(np.uint8)
        return cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)


class RegionRenderer(MarkerRenderer):
    """A :class:`MarkerRenderer` that supersamples only around the markers, for live camera rates.

    Each marker is warped at ``supersample`` times the resolution into a canvas just covering it, averaged
    down (``INTER_AREA``) and composited over the full-resolution background (far markers first), so the
    cost grows with the markers' image area, not with the image. The result equals
    :meth:`MarkerRenderer.render`'s wherever the background is locally flat (compositing after instead
    of before averaging); the lens distortion, blur and noise are applied the same way.
    """

    def __init__(self, camera: CameraModel, dictionary: str = "DICT_4X4_50", quiet_zone_bits: float = 1.0,
                 supersample: int = 2, black: int = 30, white: int = 225, background: int = 120) -> None:
        super().__init__(camera, dictionary, quiet_zone_bits, supersample, black, white, background)
        # fixed-point maps (1/32 pixel): remap several times faster than with float maps
        self._fixed_maps = cv2.convertMaps(*self._maps, cv2.CV_16SC2) if self._maps is not None else None
        #: the last background through the lens and blurred: (background, blur, lensed, blurred)
        self._static: tuple[np.ndarray, float, np.ndarray, np.ndarray] | None = None

    def render_over(self, poses: Iterable[MarkerPose], background: np.ndarray, blur_sigma: float = 0.0) -> np.ndarray:
        """The markers over ``background`` (float32 grey levels, shape (height, width)), through the lens and
        blurred (standard deviation in pixels); float32 grey levels, shape (height, width).

        The background through the lens and blurred is computed once per background; each image then
        runs the lens and the blur only where the markers changed it (their regions, widened by what the
        lens's interpolation and the blur's kernel reach) -- the same image as through the whole frame.
        A marker region at the image's border, where the lens map's replicated border reads it, takes the
        whole frame.
        """
        canvas = np.array(background, dtype=np.float32, copy=True)
        regions = []
        for pose in sorted(poses, key=lambda p: -float(p.translation[2])):
            region = self._composite_region(canvas, pose)
            if region is not None:
                regions.append(region)
        height, width = canvas.shape
        if any(x0 == 0 or y0 == 0 or x1 == width or y1 == height for x0, y0, x1, y1 in regions):
            return self._lens_and_blur(canvas, blur_sigma)
        static_lensed, static_blurred = self._static_background(background, blur_sigma)
        lensed = static_lensed.copy()
        changed = self._lens_regions(regions)
        for x0, y0, x1, y1 in changed:
            if self._fixed_maps is None:
                lensed[y0:y1, x0:x1] = canvas[y0:y1, x0:x1]
            else:
                lensed[y0:y1, x0:x1] = cv2.remap(canvas, self._fixed_maps[0][y0:y1, x0:x1],
                                                 self._fixed_maps[1][y0:y1, x0:x1], interpolation=cv2.INTER_LINEAR,
                                                 borderMode=cv2.BORDER_REPLICATE)
        reach = _blur_radius(blur_sigma)
        if reach == 0:
            return lensed
        out = static_blurred.copy()
        for x0, y0, x1, y1 in changed:
            # the pixels within the kernel's reach of the change, blurred from a window that reaches as far again
            ex0, ey0, ex1, ey1 = max(x0 - reach, 0), max(y0 - reach, 0), min(x1 + reach, width), min(y1 + reach, height)
            wx0, wy0 = max(ex0 - reach, 0), max(ey0 - reach, 0)
            wx1, wy1 = min(ex1 + reach, width), min(ey1 + reach, height)
            blurred = cv2.GaussianBlur(lensed[wy0:wy1, wx0:wx1], (0, 0), blur_sigma)
            out[ey0:ey1, ex0:ex1] = blurred[ey0 - wy0:ey1 - wy0, ex0 - wx0:ex1 - wx0]
        return out

    def _lens_and_blur(self, canvas: np.ndarray, blur_sigma: float) -> np.ndarray:
        """``canvas`` (pinhole) through the lens and blurred, the whole frame."""
        if self._fixed_maps is not None:
            canvas = cv2.remap(canvas, *self._fixed_maps, interpolation=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE)
        if blur_sigma > 0:
            canvas = cv2.GaussianBlur(canvas, (0, 0), blur_sigma)
        return canvas

    def _static_background(self, background: np.ndarray, blur_sigma: float) -> tuple[np.ndarray, np.ndarray]:
        """``background`` through the lens, and that blurred; computed again only for another background
        array (by identity: a background is not changed in place) or another blur."""
        if self._static is None or self._static[0] is not background or self._static[1] != blur_sigma:
            lensed = self._lens_and_blur(np.asarray(background, dtype=np.float32), 0.0)
            blurred = cv2.GaussianBlur(lensed, (0, 0), blur_sigma) if blur_sigma > 0 else lensed
            self._static = (background, blur_sigma, lensed, blurred)
        return self._static[2], self._static[3]

    def _lens_regions(self, regions: list[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
        """The pixels of the lensed image that read each of the pinhole canvas's ``regions`` (x0, y0, x1, y1;
        end exclusive): the box around the lens's image of the region's outline (9 points a side), widened
        by the bilinear interpolation's pixel and a margin of two; every region in one projection."""
        if self._maps is None or not regions:
            return list(regions)
        box = np.asarray(regions, dtype=float)
        left, top, right, bottom = (box[:, 0:1] - 1.0, box[:, 1:2] - 1.0, box[:, 2:3], box[:, 3:4])  # (M, 1)
        t = np.linspace(0.0, 1.0, 9)
        across, down = left + t * (right - left), top + t * (bottom - top)  # (M, 9)
        xs = np.concatenate([across, np.repeat(right, 9, 1), across, np.repeat(left, 9, 1)], axis=1)
        ys = np.concatenate([np.repeat(top, 9, 1), down, np.repeat(bottom, 9, 1), down], axis=1)
        matrix = self.camera.matrix
        rays = np.stack([(xs.ravel() - matrix[0, 2]) / matrix[0, 0], (ys.ravel() - matrix[1, 2]) / matrix[1, 1],
                         np.ones(xs.size)], axis=1)
        pixels, _ = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), matrix, self.camera.distortion)
        pixels = pixels.reshape(len(regions), -1, 2)
        low = np.maximum(np.floor(pixels.min(axis=1)).astype(int) - 2, 0)
        high = np.minimum(np.ceil(pixels.max(axis=1)).astype(int) + 3, [self.camera.width, self.camera.height])
        return [(int(a), int(b), int(c), int(d)) for (a, b), (c, d) in zip(low, high)]

    def _composite_region(self, canvas: np.ndarray, pose: MarkerPose) -> tuple[int, int, int, int] | None:
        """Paint the marker into ``canvas`` (pinhole, float32); the pixels it may have changed, (x0, y0, x1,
        y1), end exclusive (None: none)."""
        corners3d = marker_object_points(self._outer_side(pose)) @ pose.rotation.T + pose.translation
        if np.any(corners3d[:, 2] <= 1e-3):
            return None
        s = self.supersample
        projected = corners3d @ self._matrix.T
        dst = projected[:, :2] / projected[:, 2:3]  # supersampled pixels
        height, width = canvas.shape
        x0, y0 = np.floor(dst.min(axis=0) / s).astype(int) - 1
        x1, y1 = np.ceil(dst.max(axis=0) / s).astype(int) + 2
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, width), min(y1, height)
        if x1 <= x0 or y1 <= y0:
            return None
        image = self._texture(pose.marker_id, dst)
        n = image.shape[0]
        src = np.array([[-0.5, -0.5], [n - 0.5, -0.5], [n - 0.5, n - 0.5], [-0.5, n - 0.5]], dtype=np.float32)
        homography = cv2.getPerspectiveTransform(src, (dst - [x0 * s, y0 * s]).astype(np.float32))
        size = ((x1 - x0) * s, (y1 - y0) * s)
        warped = cv2.warpPerspective(image, homography, size, flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        alpha = cv2.warpPerspective(np.ones_like(image), homography, size, flags=cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        if s > 1:
            warped = cv2.resize(warped, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)
            alpha = cv2.resize(alpha, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)
        region = canvas[y0:y1, x0:x1]
        region *= 1.0 - alpha
        region += warped
        return x0, y0, x1, y1


def _blur_radius(sigma: float) -> int:
    """How far ``cv2.GaussianBlur(float32 image, (0, 0), sigma)`` reaches, pixels: half its kernel, whose size
    OpenCV takes as ``round(8 sigma + 1)``, made odd (0 without a blur)."""
    if sigma <= 0:
        return 0
    return (int(round(8.0 * sigma + 1.0)) | 1) // 2


def distortion_maps(camera: CameraModel) -> tuple[np.ndarray, np.ndarray]:
    """For every pixel of the image the lens forms (distorted), where it lies in the pinhole image.

    ``cv2.remap(pinhole, *maps)`` turns a distortion-free rendering into the camera's raw image: each raw
    pixel is undistorted through ``camera.matrix`` and ``camera.distortion`` (the OpenCV model the
    detector's ``solvePnP`` inverts) by the iterative solver, to 1e-6 pixels.

    Returns:
        (map_x, map_y), float32, shape (height, width), pixels of the pinhole image.
    """
    u, v = np.meshgrid(np.arange(camera.width, dtype=np.float64), np.arange(camera.height, dtype=np.float64))
    raw = np.stack([u.ravel(), v.ravel()], axis=-1).reshape(-1, 1, 2)
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-9)
    pinhole = cv2.undistortPoints(raw, camera.matrix, camera.distortion, P=camera.matrix, criteria=criteria)
    pinhole = pinhole.reshape(camera.height, camera.width, 2)
    return pinhole[..., 0].astype(np.float32), pinhole[..., 1].astype(np.float32)


def write_video(path: str | Path, frames: Iterable[np.ndarray], fps: float = 30.0, fourcc: str = "MJPG") -> Path:
    """Write BGR frames (uint8, HxWx3, all the same size) to a video file; returns the path.

    ``MJPG`` in ``.avi`` works with the headless OpenCV wheels; ``FFV1`` is lossless.
    """
    path = Path(path)
    writer: cv2.VideoWriter | None = None
    try:
        for frame in frames:
            if writer is None:
                height, width = frame.shape[:2]
                writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (width, height))
                if not writer.isOpened():
                    raise VideoError(f"{path}: cannot open a {fourcc} video writer")
            writer.write(frame)
    finally:
        if writer is not None:
            writer.release()
    if writer is None:
        raise VideoError(f"{path}: no frames to write")
    return path
