"""Video files in, feature frames out: the offline side of perception (``bt-learn perceive``, the node's
``video`` parameter)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np

from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.perception.config import CameraModel, MarkerConfig
from bt_learner_ros.perception.errors import VideoError
from bt_learner_ros.perception.pipeline import FeatureFrameResult, PerceptionPipeline

#: Frame rate assumed when a file does not say (frames per second).
DEFAULT_FPS = 30.0


class VideoSource:
    """A video file read frame by frame as BGR images (uint8, HxWx3) with their times.

    The file is opened and its first frame decoded at construction, so an unreadable file fails at
    once with :class:`VideoError`. Frame ``i`` has time ``i / fps`` seconds.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise VideoError(f"{self.path}: no such video file")
        self._capture = cv2.VideoCapture(str(self.path))
        if not self._capture.isOpened():
            raise VideoError(f"{self.path}: cannot open as a video (unknown format or codec)")
        fps = float(self._capture.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if math.isfinite(fps) and 0.0 < fps < 1000.0 else DEFAULT_FPS
        ok, frame = self._capture.read()
        if not ok or frame is None:
            self._capture.release()
            raise VideoError(f"{self.path}: cannot decode any frame")
        self._pending: np.ndarray | None = frame
        self._index = 0
        self.width, self.height = int(frame.shape[1]), int(frame.shape[0])

    def read(self) -> tuple[float, np.ndarray] | None:
        """The next frame as ``(t seconds, BGR image)``, or None at the end of the file."""
        if self._pending is not None:
            frame, self._pending = self._pending, None
        else:
            ok, frame = self._capture.read()
            if not ok or frame is None:
                return None
        if frame.ndim == 2:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        t = self._index / self.fps
        self._index += 1
        return t, frame

    def rewind(self) -> None:
        """Start again from the first frame (frame times restart at 0)."""
        self._capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
        self._pending = None
        self._index = 0

    def __iter__(self) -> Iterator[tuple[float, np.ndarray]]:
        while (item := self.read()) is not None:
            yield item

    def close(self) -> None:
        self._capture.release()

    def __enter__(self) -> "VideoSource":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def perceive_video(path: str | Path, camera: CameraModel, markers: MarkerConfig, action: str = "",
                   on_frame: Callable[[np.ndarray, FeatureFrameResult], None] | None = None) -> Demonstration:
    """The features of every frame of a video, as a demonstration (``t`` = frame time in seconds).

    Args:
        path: the video file.
        camera: its intrinsics (frames must have the camera's size).
        markers: the markers configuration.
        action: the action label of every sample (``""`` = none).
        on_frame: called with each BGR frame and its result (e.g. to write a debug video).

    Raises:
        VideoError: the file cannot be read.
        ImageError: the frames are not the camera's size.
    """
    pipeline = PerceptionPipeline(markers, camera)
    times: list[float] = []
    rows: list[np.ndarray] = []
    with VideoSource(path) as video:
        for t, frame in video:
            result = pipeline.process(frame, "bgr8", t)
            times.append(t)
            rows.append(result.values)
            if on_frame is not None:
                on_frame(frame, result)
    values = np.asarray(rows, dtype=float).reshape(len(times), len(pipeline.names))
    return Demonstration("", Path(path).stem, np.asarray(times), np.full(len(times), action, dtype=object),
                         list(pipeline.names), values)
