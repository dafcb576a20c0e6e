"""Poses that can be trusted: pair-distance outliers under hand occlusion, with and without the pose checks.
(target: fewer than 0.1 % of the pair-frames off by more than 10 mm)

The simulated tasks' demonstrations, replayed frame by frame (30 frames/s) in front of the simulated
webcam (``perception.webcam.SimulatedCamera``: the markers of ``config/sim_markers_<task>.yaml`` where
their object frames put them, lens, blur 0.6 px, noise 2 grey levels, JPEG 85): the hand's marker, with
its white margin, passes over the objects' markers as the hand reaches, grasps and carries, and hides
them partly or wholly -- as a camera sees it. Every image goes through two perception pipelines, one with
the markers file's pose checks (``pose_checks``, the default: ``perception/trust.py``) and one with
``pose_checks: false`` (every detected pose a measurement, as before the checks).

For every image, every pair of objects both measured in it (detected, trusted, not held) is a
*pair-frame*; its error is |perceived distance - true distance| of the objects' points (the world's
exact positions). Printed per task and pipeline: pair-frames, the share off by more than 10 mm, the
largest error, the median; and with the checks, how many marker observations were rejected and why.
Held values are not measurements and are not counted (while an object is held its true position may
move on; that is the hold's own error, bounded by ``hold_time``).

    scripts/with_env.sh python benchmarks/bench_occlusion.py [--tasks trash,stacking,tidy] [--participants 0,1]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections import Counter
from pathlib import Path

import cv2
import numpy as np

from bt_learner_ros.perception.config import PoseChecks, load_camera, load_markers
from bt_learner_ros.perception.pipeline import PerceptionPipeline, to_gray
from bt_learner_ros.perception.webcam import SimulatedCamera
from bt_learner_ros.simulation.camera import replayed_scenes
from bt_learner_ros.simulation.tasks import get_task

REPO = Path(__file__).resolve().parents[1]
OUTLIER = 0.010  # metres
#: the first word of a rejection's reason -> the check
KINDS = {"edges": "edges not straight", "reprojection": "reprojection error", "ambiguous": "ambiguous",
         "jumped": "jump", "margin": "margin overlap", "marker": "below rest"}


def measure(task_name: str, participants: list[int]) -> None:
    task = get_task(task_name)
    camera = load_camera(REPO / "config" / "sim_camera.yaml")
    markers = load_markers(REPO / "config" / f"sim_markers_{task_name}.yaml")
    configs = {"pose checks (default)": markers,
               "no pose checks": dataclasses.replace(markers, pose_checks=PoseChecks.off())}
    n = len(task.object_names)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    errors: dict[str, list[float]] = {name: [] for name in configs}
    reasons: Counter[str] = Counter()
    observations = frames = 0
    start = time.monotonic()
    for participant in participants:
        webcam = SimulatedCamera(camera, markers, task.object_names, seed=participant)
        for demo in range(task.demos):
            scenes = replayed_scenes(task, participant, demo)
            pipelines = {name: PerceptionPipeline(config, camera) for name, config in configs.items()}
            for positions, t in zip(scenes.positions, scenes.t):
                gray = to_gray(webcam.render(positions, float(t)), "bgr8")
                frames += 1
                for name, pipeline in pipelines.items():
                    result = pipeline.process_gray(gray, float(t))
                    if name.startswith("pose checks"):
                        observations += len(result.observations)
                        reasons.update(KINDS.get(reason.split(" ")[0], reason) for reason in result.rejected.values())
                    if not result.reference_known:
                        continue
                    for i, j in pairs:
                        if result.seen[i] and result.seen[j]:
                            perceived = np.linalg.norm(result.positions[i] - result.positions[j])
                            errors[name].append(abs(perceived - np.linalg.norm(positions[i] - positions[j])))
    print(f"{task_name}: participants {','.join(str(p) for p in participants)}, {frames} frames "
          f"({time.monotonic() - start:.0f} s)")
    for name, values in errors.items():
        e = np.asarray(values) * 1000.0
        print(f"   {name:22s} {e.size:7d} pair-frames, > 10 mm: {int((e > OUTLIER * 1000).sum()):4d} "
              f"({100.0 * np.mean(e > OUTLIER * 1000):.3f} %), max {e.max():6.1f} mm, median {np.median(e):.2f} mm")
    rejected = sum(reasons.values())
    print(f"   rejected by the checks: {rejected} of {observations} marker observations "
          f"({100.0 * rejected / max(observations, 1):.2f} %): "
          + ", ".join(f"{reason} {count}" for reason, count in reasons.most_common()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", default="trash,stacking")
    parser.add_argument("--participants", default="0,1")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    for task_name in args.tasks.split(","):
        measure(task_name.strip(), [int(p) for p in args.participants.split(",")])


if __name__ == "__main__":
    main()
