"""Poses that can be trusted: each check rejects what it should, and a rejected marker's object is held."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np

from bt_learner_ros.perception.config import ObjectFrame, PoseChecks, load_camera, load_markers
from bt_learner_ros.perception.detector import RETRY_IGNORED_MARGIN, MarkerDetector, MarkerObservation
from bt_learner_ros.perception.pipeline import PerceptionPipeline
from bt_learner_ros.perception.trust import JUMP_TOLERANCE, PoseScreen, jumps, margin_overlaps, sunken
from bt_learner_ros.perception.webcam import SimulatedCamera
from bt_learner_ros.simulation.camera import replayed_scenes
from bt_learner_ros.simulation.tasks import get_task

REPO = Path(__file__).resolve().parents[2]


def observation(marker_id: int, reprojection: float = 0.03, straightness: float = 0.05,
                ambiguity: float = float("nan")) -> MarkerObservation:
    return MarkerObservation(marker_id, np.zeros((4, 2)), np.zeros(3), np.eye(3), np.array([0.0, 0.0, 1.0]),
                             reprojection, straightness, ambiguity, np.eye(3), np.array([0.0, 0.0, 1.0]))


def square(marker_id: int, x: float, y: float, side: float, depth: float) -> MarkerObservation:
    """A marker seen as an axis-aligned square of ``side`` pixels from (x, y), at ``depth`` metres."""
    corners = np.array([[x, y], [x + side, y], [x + side, y + side], [x, y + side]], dtype=float)
    return dataclasses.replace(observation(marker_id), corners=corners, translation=np.array([0.0, 0.0, depth]))


def test_a_marker_next_to_a_nearer_ones_margin_is_rejected_the_nearer_one_kept() -> None:
    # the hand's marker, 30 px (6 bits: 5 px a bit), 1.0 m away; a cube's 20 px square 4 px from it, 1.2 m away:
    # the hand's white margin (5 px) reaches over the cube's black square
    hand, cube = square(0, 124.0, 100.0, 30.0, 1.0), square(8, 100.0, 100.0, 20.0, 1.2)
    apart = square(9, 164.0, 100.0, 20.0, 1.2)  # 10 px from the hand: 2 of its bits, clear of its margin
    rejected = margin_overlaps({0: hand, 8: cube, 9: apart}, 6, 1.5)
    assert rejected == {8: "margin of marker 0 over it (4.0 px < 1.5 x 5.0 px bits)"}
    # the same pair with the cube nearer: the hand's marker is the one cut
    nearer_cube = dataclasses.replace(cube, translation=np.array([0.0, 0.0, 0.8]))
    assert list(margin_overlaps({0: hand, 8: nearer_cube}, 6, 1.5)) == [0]
    # overlapping outlines (a corner inside the other): gap 0
    inside = square(10, 130.0, 110.0, 10.0, 1.3)
    assert margin_overlaps({0: hand, 10: inside}, 6, 1.5)[10].startswith("margin of marker 0 over it (0.0 px")
    # in the screen, with its limit (off by default)
    assert PoseScreen(PoseChecks(margin_overlap=1.5), bits=6).screen({0: hand, 8: cube}, {}) == {8: rejected[8]}
    assert PoseScreen(PoseChecks(), bits=6).screen({0: hand, 8: cube}, {}) == {}


def test_a_jump_is_farther_than_max_speed_allows_in_the_time_since() -> None:
    last = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [np.nan] * 3, [0.0, 0.0, 0.0]])
    points = np.array([[0.2, 0.0, 0.0], [0.1, 0.0, 0.0], [5.0, 0.0, 0.0], [np.nan] * 3])
    # 3 m/s for 1/30 s = 0.10 m, plus the tolerance 0.02 m: 0.20 m is a jump, 0.10 m is not; no last or unseen: never
    assert jumps(points, last, np.full(4, 1 / 30), 3.0).tolist() == [True, False, False, False]
    assert not jumps(points[:1], last[:1], np.array([0.2 / 3.0]), 3.0)[0]  # the same 0.2 m after 67 ms is fine
    assert JUMP_TOLERANCE == 0.02


def test_bent_edges_and_corners_that_are_no_square_are_rejected_with_the_reason() -> None:
    screen = PoseScreen(PoseChecks())
    typical = {i: observation(i) for i in range(5)}
    assert screen.screen(typical, {}) == {}
    assert abs(screen.typical_straightness - 0.05) < 1e-9
    rejected = screen.screen({**typical, 7: observation(7, straightness=0.25), 8: observation(8, reprojection=1.4)},
                             {})
    assert rejected == {7: "edges not straight (0.25 px > 0.10 px)", 8: "reprojection error 1.40 px > 1 px"}


def test_an_ambiguous_pose_is_rejected_only_when_its_alternative_moves_the_object() -> None:
    screen = PoseScreen(PoseChecks())
    observations = {0: observation(0, ambiguity=0.9), 1: observation(1, ambiguity=0.9),
                    2: observation(2, ambiguity=0.3)}
    here = np.zeros(3)
    points = {0: (here, np.array([0.0, 0.02, 0.0])), 1: (here, np.array([0.0, 0.001, 0.0])),
              2: (here, np.array([0.0, 0.05, 0.0]))}
    rejected = screen.screen(observations, points)
    assert list(rejected) == [0] and "ambiguous pose (error ratio 0.90, the other pose 20 mm away)" == rejected[0]


def test_the_hand_passing_over_the_box_does_not_publish_its_bad_pose() -> None:
    # trash, participant 0, demonstration 0: at frame 203 the hand's marker covers an edge of the box's marker;
    # without the checks the box is measured 88 mm off
    task = get_task("trash")
    camera = load_camera(REPO / "config" / "sim_camera.yaml")
    markers = load_markers(REPO / "config" / "sim_markers_trash.yaml")
    # the hand's marker 2 cm behind the grip point only (the simulated mount before it moved 3 cm to the far
    # side), where it covers the box's marker at that frame
    markers = dataclasses.replace(markers, object_frames={**markers.object_frames, 0: ObjectFrame.at(0.02, 0.0, -0.06)})
    webcam = SimulatedCamera(camera, markers, task.object_names, seed=0)
    scenes = replayed_scenes(task, 0, 0)
    box = task.index("box")
    checked = PerceptionPipeline(markers, camera)
    unchecked = PerceptionPipeline(dataclasses.replace(markers, pose_checks=PoseChecks.off()), camera)
    for k in range(196, 204):
        image = webcam.render(scenes.positions[k], float(scenes.t[k]))
        result = checked.process(image, "bgr8", float(scenes.t[k]))
        plain = unchecked.process(image, "bgr8", float(scenes.t[k]))
    truth = scenes.positions[203, box]
    assert np.linalg.norm(plain.positions[box] - truth) > 0.05  # the bad pose, as published without checks
    assert 5 in result.rejected and not result.seen[box], result.rejected
    assert np.linalg.norm(result.positions[box] - truth) < 0.005  # held: the last good value


def test_a_marker_under_its_resting_height_is_sunken() -> None:
    # a paper marker rests at 30 mm: seen at 21 mm it is 9 mm low (kept, within the 10 mm), at 19 mm 11 mm low
    # (rejected); a marker without a resting height (0: the table) may read down to -10 mm
    heights, rest = np.array([0.021, 0.019, -0.009, -0.011]), np.array([0.03, 0.03, 0.0, 0.0])
    assert sunken(heights, rest, 0.01).tolist() == [False, True, False, True]
    assert PoseChecks().below_rest == 0.01


def test_the_cup_carried_past_the_paper_in_the_trashcan_does_not_publish_its_sunken_pose() -> None:
    # tidy, participant 0, demonstration 2: at frame 424 the carried cup's and the hand's markers cover part of
    # the paper's marker in the trashcan; its pose passes the other checks 65 mm off along the viewing ray,
    # 19 mm over the table where the paper's marker rests at 30 mm
    task = get_task("tidy")
    camera = load_camera(REPO / "config" / "sim_camera.yaml")
    markers = load_markers(REPO / "config" / "sim_markers_tidy.yaml")
    webcam = SimulatedCamera(camera, markers, task.object_names, seed=0)
    scenes = replayed_scenes(task, 0, 2)
    paper = task.index("paper")
    checked = PerceptionPipeline(markers, camera)
    unchecked = PerceptionPipeline(dataclasses.replace(markers, pose_checks=dataclasses.replace(
        markers.pose_checks, below_rest=None)), camera)
    for k in range(405, 425):
        image = webcam.render(scenes.positions[k], float(scenes.t[k]))
        result = checked.process(image, "bgr8", float(scenes.t[k]))
        plain = unchecked.process(image, "bgr8", float(scenes.t[k]))
    truth = scenes.positions[424, paper]
    assert np.linalg.norm(plain.positions[paper] - truth) > 0.05 and plain.seen[paper]
    assert result.rejected[2].endswith("under its resting height 30 mm") and not result.seen[paper], result.rejected
    assert np.linalg.norm(result.positions[paper] - truth) < 0.005  # held: the last good value


def test_a_blurred_marker_beside_another_is_read_from_the_middle_of_its_bits() -> None:
    # tidy, a perceived run (p01): the robot stopped the paper's carry with the hand 24 cm over the table, its
    # marker (35 px, rotated, blurred) beside the box's; OpenCV finds it as a candidate but reads no code from it
    # in 9 of 10 noise draws, so the hand's hold ran out while nothing moved and the reach was restarted 20 times
    task = get_task("tidy")
    camera = load_camera(REPO / "config" / "sim_camera.yaml")
    markers = load_markers(REPO / "config" / "sim_markers_tidy.yaml")
    positions = np.array([[0.0406, 0.0059, 0.2372], [0.0, 0.0, 0.0], [0.0406, 0.0059, 0.1972],
                          [0.0143, -0.1039, 0.03], [0.348, 0.1199, 0.0], [0.3747, -0.2007, 0.0],
                          [-0.4481, 0.1449, 0.05], [0.1205, 0.2921, 0.04], [-0.3288, -0.1882, 0.015],
                          [0.4587, 0.35, 0.2]])
    hand = markers.ids[task.index("hand")]
    as_opencv = MarkerDetector(dataclasses.replace(markers, threshold_cascade=False))
    ours = MarkerDetector(markers)
    missed = found = 0
    for seed in range(5):
        image = SimulatedCamera(camera, markers, task.object_names, seed=seed).render(positions)
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        missed += hand not in as_opencv.detect_corners(gray)[1]
        found += hand in ours.detect_corners(gray)[1]
    assert missed >= 4 and found == 5
    assert RETRY_IGNORED_MARGIN > cv2.aruco.DetectorParameters().perspectiveRemoveIgnoredMarginPerCell
