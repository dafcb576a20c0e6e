"""Marker detection on the simulated webcam's frames: markers found and detection time per frame, for the
threshold cascade with and without its last stage (the bits read again from the middle of each cell,
``detector.RETRY_IGNORED_MARGIN``) and for every threshold window on every frame (as OpenCV does).

The simulated tasks' demonstrations replayed in front of the simulated webcam (``config/sim_camera.yaml``,
``config/sim_markers_<task>.yaml``: hand occlusions, blur, noise and JPEG as ``bt-learn evaluate --camera``
sees them), every ``--step``-th frame of the first demonstration of each participant given. Printed per
task and detector: the frames, the markers found (of those configured, summed over the frames), the frames
where a configured marker is missing, and the median and 99th percentile of the detection's time per frame
(``MarkerDetector.detect_corners``: detection and corner refinement, one core, ``cv2.setNumThreads(1)``).

    scripts/with_env.sh python benchmarks/bench_webcam_detection.py [--tasks trash,stacking,tidy]
        [--participants 1,3] [--step 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import cv2
import numpy as np

from bt_learner_ros.perception.config import load_camera, load_markers
from bt_learner_ros.perception.detector import MarkerDetector
from bt_learner_ros.perception.webcam import SimulatedCamera
from bt_learner_ros.simulation.camera import replayed_scenes
from bt_learner_ros.simulation.tasks import get_task

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", default="trash,stacking,tidy")
    parser.add_argument("--participants", default="1,3", help="participants, from 0 (default 1,3)")
    parser.add_argument("--step", type=int, default=5, help="every step-th frame (default 5)")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    camera = load_camera(REPO / "config" / "sim_camera.yaml")
    print(f"OpenCV {cv2.__version__}; one thread; every {args.step}th frame of demonstration 0 of participants "
          f"{args.participants}")
    print(f"{'task':9s} {'detector':34s} {'frames':>6s} {'markers':>13s} {'missing in':>10s} {'median ms':>9s} "
          f"{'p99 ms':>7s}")
    for name in args.tasks.split(","):
        task = get_task(name)
        markers = load_markers(REPO / "config" / f"sim_markers_{name}.yaml")
        webcam = SimulatedCamera(camera, markers, task.object_names, seed=0)
        frames = []
        for participant in (int(p) for p in args.participants.split(",")):
            scenes = replayed_scenes(task, participant, 0)
            for k in range(0, len(scenes.t), args.step):
                image = webcam.render(scenes.positions[k], float(scenes.t[k]))
                frames.append(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
        last_stage = MarkerDetector(markers)
        without = MarkerDetector(markers)
        without._retry = None  # the cascade as it was: its last stage off
        every = MarkerDetector(dataclasses.replace(markers, threshold_cascade=False))
        wanted = len(set(markers.ids) | ({markers.reference} if markers.reference is not None else set()))
        for label, detector in (("cascade, its last stage [default]", last_stage),
                                ("cascade without its last stage", without),
                                ("every window (as OpenCV)", every)):
            found, missing, seconds = 0, 0, []
            for gray in frames:
                started = time.process_time()
                ids = detector.detect_corners(gray)[1]
                seconds.append(time.process_time() - started)
                found += len(set(ids))
                missing += len(set(ids)) < wanted
            ms = 1000 * np.array(seconds)
            print(f"{name:9s} {label:34s} {len(frames):6d} {found:6d}/{wanted * len(frames):6d} {missing:10d} "
                  f"{np.median(ms):9.1f} {np.percentile(ms, 99):7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
