"""Photos of a printed ArUco board with a known layout: ground truth for perception on real images.

A folder of photos of one board holds ``board.json`` (the board's squares, dictionary, square and marker
sides in metres, ``marker_cells``: marker id -> its square's [column, row]), the photos (``*.jpg`` or
``*.png``), and optionally the camera's calibration (``camera_opencv.yml``, OpenCV FileStorage with
``camera_matrix`` and ``distortion_coefficients``, or ``camera.yaml`` in the ROS camera_info format).
A marker's centre is ``((col + 0.5) * S, (row + 0.5) * S)`` in the board's plane (S = the square's
side), so the true distance between markers i and j is ``S * |cell_i - cell_j|``.

:func:`measure_distances` runs the perception pipeline on the photos (every marker of the board is an
object) and compares every pairwise distance ``d_<a>_<b>`` with the board's.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

import cv2
import numpy as np

from bt_learner_ros.data.features import feature_kind
from bt_learner_ros.errors import ConfigError
from bt_learner_ros.perception.config import CameraModel, MarkerConfig, load_camera, make_camera, markers_from_dict
from bt_learner_ros.perception.errors import ImageError
from bt_learner_ros.perception.pipeline import PerceptionPipeline

#: Image file name endings read as photos.
PHOTO_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


@dataclass(frozen=True, eq=False)
class BoardPhotos:
    """A board, its photos and (when known) the camera that took them.

    Attributes:
        directory: the folder.
        squares: (columns, rows) of the board's chessboard.
        dictionary: the ArUco dictionary's OpenCV name.
        square_length, marker_length: sides of a square and of a marker's black square, metres.
        cells: marker id -> (column, row) of its square.
        photos: file name -> BGR image (uint8, HxWx3), in name order.
        camera: the published calibration, or None.
    """

    directory: Path
    squares: tuple[int, int]
    dictionary: str
    square_length: float
    marker_length: float
    cells: dict[int, tuple[int, int]]
    photos: dict[str, np.ndarray]
    camera: CameraModel | None

    @property
    def ids(self) -> list[int]:
        """The board's marker ids, sorted."""
        return sorted(self.cells)

    def centres(self) -> np.ndarray:
        """The markers' centres in the board's plane, in :attr:`ids` order, shape (n, 2), metres."""
        return np.array([[(self.cells[i][0] + 0.5) * self.square_length,
                          (self.cells[i][1] + 0.5) * self.square_length] for i in self.ids])

    def true_distances(self) -> np.ndarray:
        """The true centre-to-centre distances of every pair (i < j in :attr:`ids` order), shape (n(n-1)/2,), metres."""
        centres = self.centres()
        return np.array([np.linalg.norm(centres[a] - centres[b]) for a, b in combinations(range(len(centres)), 2)])

    def markers(self, corner_refinement: str = "lines", **overrides: object) -> MarkerConfig:
        """A markers configuration tracking every marker of the board (object ``m<id>``), no hold."""
        return markers_from_dict({"dictionary": self.dictionary, "marker_length": self.marker_length,
                                  "markers": {i: f"m{i}" for i in self.ids}, "hold_time": 0.0,
                                  "corner_refinement": corner_refinement, **overrides}, "board markers")


def _opencv_camera(path: Path, width: int, height: int) -> CameraModel:
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        matrix = storage.getNode("camera_matrix").mat()
        distortion = storage.getNode("distortion_coefficients").mat()
        node_w, node_h = storage.getNode("image_width"), storage.getNode("image_height")
        if not node_w.empty() and not node_h.empty():
            width, height = int(node_w.real()), int(node_h.real())
    finally:
        storage.release()
    if matrix is None or distortion is None:
        raise ConfigError(f"{path}: expected 'camera_matrix' and 'distortion_coefficients' matrices")
    return make_camera(width, height, matrix, distortion.reshape(-1), "plumb_bob", path.stem, str(path))


def load_board_photos(directory: str | Path) -> BoardPhotos:
    """Read a folder of board photos (see the module docstring).

    Raises:
        ConfigError: ``board.json`` is missing or malformed, or the camera file is unreadable.
        ImageError: a photo cannot be decoded, or none is there.
    """
    directory = Path(directory)
    board_file = directory / "board.json"
    try:
        board = json.loads(board_file.read_text(encoding="utf-8"))
        squares = (int(board["squares_x"]), int(board["squares_y"]))
        cells = {int(k): (int(v[0]), int(v[1])) for k, v in board["marker_cells"].items()}
        square, marker, dictionary = float(board["square_m"]), float(board["marker_m"]), str(board["dictionary"])
    except OSError as err:
        raise ConfigError(f"{board_file}: cannot read ({err.strerror or err})") from err
    except (ValueError, KeyError, TypeError, IndexError) as err:
        raise ConfigError(f"{board_file}: expected squares_x, squares_y, dictionary, square_m, marker_m and "
                          f"marker_cells ({err})") from err
    photos: dict[str, np.ndarray] = {}
    for path in sorted(p for p in directory.iterdir() if p.suffix.lower() in PHOTO_SUFFIXES):
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise ImageError(f"{path}: cannot decode as an image")
        photos[path.name] = image
    if not photos:
        raise ImageError(f"{directory}: no photos ({', '.join(PHOTO_SUFFIXES)})")
    height, width = next(iter(photos.values())).shape[:2]
    camera = None
    if (directory / "camera.yaml").is_file():
        camera = load_camera(directory / "camera.yaml")
    elif (directory / "camera_opencv.yml").is_file():
        camera = _opencv_camera(directory / "camera_opencv.yml", width, height)
    return BoardPhotos(directory, squares, dictionary, square, marker, cells, photos, camera)


@dataclass(frozen=True, eq=False)
class DistanceErrors:
    """Measured against true marker distances on board photos.

    Attributes:
        measured, truth: per pair and photo (photo-major), shape (n_photos * n_pairs,), metres; measured
            is NaN when either marker was not found.
        found: markers found per photo, shape (n_photos,).
        n_markers: markers on the board.
        seconds_per_frame: median CPU time (this process's) of the whole per-image path (BGR image in,
            features out), seconds: what one core spends, whatever else runs on it.
    """

    measured: np.ndarray
    truth: np.ndarray
    found: np.ndarray
    n_markers: int
    seconds_per_frame: float

    @property
    def errors(self) -> np.ndarray:
        """|measured - truth| of the pairs measured, metres."""
        ok = np.isfinite(self.measured)
        return np.abs(self.measured[ok] - self.truth[ok])

    @property
    def scale(self) -> float:
        """The best single scale factor: s of the least-squares fit ``measured ~ s * truth`` (1 = no global
        scale error; the board's absolute size is itself known only to about 1 %)."""
        ok = np.isfinite(self.measured)
        return float(np.sum(self.measured[ok] * self.truth[ok]) / np.sum(self.truth[ok] ** 2))

    @property
    def scaled_errors(self) -> np.ndarray:
        """|measured / scale - truth| of the pairs measured, metres: the error without a global scale bias."""
        ok = np.isfinite(self.measured)
        return np.abs(self.measured[ok] / self.scale - self.truth[ok])

    @property
    def pairs_missing(self) -> int:
        """Pair measurements missing (a marker not found)."""
        return int(np.sum(~np.isfinite(self.measured)))


def measure_distances(photos: BoardPhotos, markers: MarkerConfig, camera: CameraModel | None = None,
                      timing_seconds: float = 0.0) -> DistanceErrors:
    """Every pairwise marker distance on every photo against the board's, through :class:`PerceptionPipeline`.

    The photos go through one pipeline in name order, as frames of one camera (so state such as the
    edge-bias estimate carries over from photo to photo, as in a video).

    Args:
        photos: the board photos.
        markers: a configuration whose objects are the board's markers in id order
            (:meth:`BoardPhotos.markers`).
        camera: the intrinsics to use (default: the photos' published calibration).
        timing_seconds: afterwards, process the photos again for about this long (seconds of CPU time)
            and report the median CPU time per frame (0: time the first pass only).

    Raises:
        ConfigError: no camera given and none published.
        ImageError: a photo is not the camera's size.
    """
    camera = camera or photos.camera
    if camera is None:
        raise ConfigError(f"{photos.directory}: no camera calibration; pass one")
    pipeline = PerceptionPipeline(markers, camera)
    distance = [k for k, name in enumerate(pipeline.names) if feature_kind(name) == "d"]
    truth = photos.true_distances()
    measured, found, times = [], [], []
    for k, image in enumerate(photos.photos.values()):
        if image.shape[:2] != (camera.height, camera.width):
            raise ImageError(f"photo {k} is {image.shape[1]}x{image.shape[0]} pixels but the camera is "
                             f"{camera.width}x{camera.height}")
        start = time.process_time()
        result = pipeline.process(image, "bgr8", float(k))
        times.append(time.process_time() - start)
        measured.append(result.values[distance])
        found.append(int(result.seen.sum()))
    deadline = time.process_time() + timing_seconds
    images = list(photos.photos.values())
    k = len(images)
    while time.process_time() < deadline:
        start = time.process_time()
        pipeline.process(images[k % len(images)], "bgr8", float(k))
        times.append(time.process_time() - start)
        k += 1
    return DistanceErrors(np.concatenate(measured), np.tile(truth, len(images)), np.array(found), len(photos.ids),
                          float(np.median(times)))
