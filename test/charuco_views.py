"""Synthetic photos of a 5x7 ChArUco board seen by a camera of known intrinsics (calibration tests)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from bt_learner_ros.perception.calibration import CharucoSpec
from bt_learner_ros.perception.render import rotation_xyz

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




def write_views(folder: Path) -> list[Path]:
    """The :data:`VIEWS` as PNG files in ``folder``."""
    paths = []
    for k, angles in enumerate(VIEWS):
        path = folder / f"view_{k}.png"
        cv2.imwrite(str(path), board_view(*angles))
        paths.append(path)
    return paths
