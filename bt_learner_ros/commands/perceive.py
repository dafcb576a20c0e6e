"""``bt-learn perceive VIDEO --camera CAMERA.yaml --markers MARKERS.yaml --out FEATURES.csv``.

Offline perception of a video file through the perception node's code path
(:func:`bt_learner_ros.perception.video.perceive_video`); writes the features as a demonstration CSV
of the dataset contract (``t`` = frame time in seconds, ``action`` = ``--action`` or empty).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

HELP = "detect ArUco markers in a video and write the distance features as a demonstration CSV"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("video", type=Path, metavar="VIDEO", help="the video file")
    parser.add_argument("--camera", type=Path, required=True, metavar="CAMERA.yaml",
                        help="camera intrinsics in the ROS camera_info YAML format")
    parser.add_argument("--markers", type=Path, required=True, metavar="MARKERS.yaml",
                        help="markers file (dictionary, marker size, id -> object; see docs/perception.md)")
    parser.add_argument("--out", type=Path, required=True, metavar="FEATURES.csv", help="the CSV to write")
    parser.add_argument("--action", default="", help="action label of every sample (default: none)")
    parser.add_argument("--debug-video", type=Path, metavar="DEBUG.avi",
                        help="also write the video with the detected markers and their axes drawn (MJPG)")


def run(args: argparse.Namespace) -> int:
    from bt_learner_ros.data.dataset import write_demonstration
    from bt_learner_ros.data.features import feature_kind
    from bt_learner_ros.perception.config import load_camera, load_markers
    from bt_learner_ros.perception.pipeline import PerceptionPipeline
    from bt_learner_ros.perception.video import perceive_video

    camera = load_camera(args.camera)
    markers = load_markers(args.markers)
    on_frame = None
    writer = None
    if args.debug_video is not None:
        import cv2

        from bt_learner_ros.perception.errors import VideoError

        drawer = PerceptionPipeline(markers, camera)
        writer = cv2.VideoWriter(str(args.debug_video), cv2.VideoWriter_fourcc(*"MJPG"), 30.0,
                                 (camera.width, camera.height))
        if not writer.isOpened():
            raise VideoError(f"{args.debug_video}: cannot open an MJPG video writer")

        def on_frame(frame: np.ndarray, result) -> None:
            writer.write(drawer.draw(frame, "bgr8", result))
    try:
        demo = perceive_video(args.video, camera, markers, args.action, on_frame)
    finally:
        if writer is not None:
            writer.release()
    write_demonstration(demo, args.out)
    seen = [f"{name} {np.mean(~np.isnan(demo.values[:, i])):.0%}" for i, name in enumerate(demo.feature_names)
            if feature_kind(name) == "d"]
    duration = demo.t[-1] if demo.n_samples else math.nan
    print(f"{args.video}: {demo.n_samples} frames ({duration:.2f} s) -> {args.out}; "
          f"observed: {', '.join(seen) or 'no features'}")
    return 0
