"""The simulated tasks before the webcam: what it renders of them, perceived by the real perception pipeline,
is the world (the webcam of perception/webcam.py, the mounts and replayed scenes of simulation/camera.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bt_learner_ros.errors import ConfigError
from bt_learner_ros.perception.config import load_camera, load_markers, markers_from_dict
from bt_learner_ros.perception.pipeline import PerceptionPipeline
from bt_learner_ros.perception.render import MarkerRenderer, RegionRenderer, facing_pose
from bt_learner_ros.bt.behaviours import SkillState
from bt_learner_ros.perception.webcam import CameraPlacement, ImageQuality, SimulatedCamera
from bt_learner_ros.simulation.camera import MARKER_MOUNTS, replayed_scenes
from bt_learner_ros.simulation.demonstrations import demonstrated_scene, simulate_demonstration
from bt_learner_ros.simulation.tasks import get_task
from bt_learner_ros.simulation.world import World, skill_geometry
from ros_helpers import REPO

CAMERA = load_camera(REPO / "config" / "sim_camera.yaml")


def markers(task: str):  # noqa: ANN201 - a MarkerConfig
    return load_markers(REPO / "config" / f"sim_markers_{task}.yaml")


def webcam(task_name: str, config=None, **kwargs) -> SimulatedCamera:  # noqa: ANN001 - a MarkerConfig
    """The simulated task's webcam, its markers mounted where the markers file's object frames say."""
    return SimulatedCamera(CAMERA, config or markers(task_name), get_task(task_name).object_names, **kwargs)


@pytest.mark.parametrize("task_name", ["trash", "stacking", "tidy"])
def test_the_markers_files_declare_the_simulated_mounts(task_name: str) -> None:
    config, task = markers(task_name), get_task(task_name)
    ids = {name: marker_id for marker_id, name in config.markers.items()}
    declared = {ids[name]: frame for name, frame in MARKER_MOUNTS[task_name].items()}
    base = {"dictionary": config.dictionary, "marker_length": config.marker_length, "markers": config.markers}
    assert config.object_frames == markers_from_dict({**base, "object_frames": declared}).object_frames
    assert set(ids) <= set(task.object_names)


def perceive(camera: SimulatedCamera, pipeline: PerceptionPipeline, positions: np.ndarray, t: float):  # noqa: ANN201
    return pipeline.process(camera.render(positions, t), "bgr8", t)


@pytest.mark.parametrize("task_name", ["trash", "stacking", "tidy"])
def test_perceived_features_are_the_worlds_to_millimetres(task_name: str) -> None:
    task = get_task(task_name)
    config = markers(task_name)
    camera = webcam(task_name, config, seed=1)
    pipeline = PerceptionPipeline(config, CAMERA)
    assert pipeline.names == task.feature_names  # the contract: the simulated demonstrations' columns
    positions = demonstrated_scene(task, 2, 0)
    errors = []
    for k in range(10):
        result = perceive(camera, pipeline, positions, k / 30)
        assert result.seen.all(), dict(zip(task.object_names, result.seen))
        # the objects' own features: the markers' offsets on their objects are composed away
        errors.append(result.values - task.layout.compute(positions))
    errors = np.abs(np.array(errors))
    assert np.median(errors) < 0.003 and errors.max() < 0.015, (np.median(errors), errors.max())


def test_a_carried_object_stays_in_view_and_the_hand_over_it_hides_it_only_briefly() -> None:
    task = get_task("trash")
    config = markers("trash")
    camera = webcam("trash", config)
    pipeline = PerceptionPipeline(dataclasses.replace(config, hold_time=0.0), CAMERA)
    demos = [simulate_demonstration(task, 3, d) for d in range(task.demos)]
    world = World(task, positions=demonstrated_scene(task, 3, 0), geometry=skill_geometry(task, demos))
    seen = {}
    for action in task.action_names:
        world.start(action)
        frames = []
        while world.poll(action) is SkillState.RUNNING:
            world.step(1 / 30)
            frames.append(perceive(camera, pipeline, world.positions, world.time).seen)
        seen[action] = np.mean(frames, axis=0) if frames else np.ones(len(task))
    hand, trash = task.index("hand"), task.index("trash")
    assert seen["Move-to-Trashcan"][trash] > 0.9 and seen["Move-to-Trashcan"][hand] > 0.85, seen
    assert all(s[trash] > 0.8 for s in seen.values()), seen
    assert world.goal_reached()


def test_same_seed_same_images_and_the_webcam_adds_noise_blur_and_compression() -> None:
    task = get_task("trash")
    positions = demonstrated_scene(task, 0, 0)
    a = webcam("trash", seed=3).render(positions, 0.0)
    b = webcam("trash", seed=3).render(positions, 0.0)
    c = webcam("trash", seed=4).render(positions, 0.0)
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    clean = webcam("trash", quality=ImageQuality(blur_sigma=0.0, noise_sigma=0.0, jpeg_quality=0)).render(positions)
    difference = a.astype(float) - clean.astype(float)
    # on the flat floor behind the table: the pixel noise (2 grey levels) and the JPEG round trip
    assert 1.0 < np.std(difference[:20, :]) < 4.0


def test_extra_occlusions_hide_objects_for_a_while() -> None:
    task = get_task("trash")
    config = dataclasses.replace(markers("trash"), hold_time=0.0)
    camera = webcam("trash", config, quality=ImageQuality(occlusion_rate=3.0, occlusion_seconds=0.3), seed=2)
    pipeline = PerceptionPipeline(config, CAMERA)
    positions = demonstrated_scene(task, 0, 0)
    hidden = np.array([~perceive(camera, pipeline, positions, k / 30).seen for k in range(90)])
    assert 0.05 < hidden.any(axis=1).mean() < 0.95
    assert not hidden[:, task.index("table")].any()  # never the reference marker


def test_replayed_scenes_are_the_simulated_demonstration() -> None:
    task = get_task("trash")
    scenes = replayed_scenes(task, 3, 1)
    demo = simulate_demonstration(task, 3, 1)
    assert (scenes.participant, scenes.name) == ("p04", "demo2")
    assert np.array_equal(scenes.t, demo.t) and list(scenes.labels) == list(demo.actions)
    assert scenes.positions.shape == (demo.n_samples, len(task.object_names), 3)
    exact = task.layout.compute(scenes.positions)
    observed = ~np.isnan(demo.values)
    assert np.median(np.abs(exact - demo.values)[observed]) < 0.005  # the recording's marker noise only


def test_region_renderer_draws_what_the_full_frame_renderer_draws() -> None:
    poses = [facing_pose(3, (0.05, -0.02, 0.8), 0.06, tilt_x=0.3, spin=0.4),
             facing_pose(7, (-0.1, 0.05, 0.9), 0.08, tilt_y=-0.4)]
    full = MarkerRenderer(CAMERA, supersample=2).render(poses)[:, :, 0].astype(float)
    region = RegionRenderer(CAMERA, supersample=2)
    fast = region.render_over(poses, np.full((480, 640), 120.0, dtype=np.float32))
    assert np.percentile(np.abs(full - fast), 99.9) <= 2.0


def _through_the_whole_frame(renderer: RegionRenderer, poses, background: np.ndarray, blur: float) -> np.ndarray:
    canvas = np.array(background, dtype=np.float32, copy=True)
    for pose in sorted(poses, key=lambda p: -float(p.translation[2])):
        renderer._composite_region(canvas, pose)
    return renderer._lens_and_blur(canvas, blur)


def test_the_lens_and_blur_where_the_markers_are_give_the_whole_frames_image() -> None:
    assert np.any(CAMERA.distortion != 0)  # the simulated webcam's lens distorts
    task = get_task("stacking")
    webcam = SimulatedCamera(CAMERA, markers("stacking"), task.object_names)
    scenes = replayed_scenes(task, 1, 0)
    renderer, blur = webcam.renderer, webcam.quality.blur_sigma
    for k in range(0, len(scenes.t), 25):  # the hand over the cubes, a cube carried, a stack
        poses = webcam.marker_poses(scenes.positions[k])
        fast = renderer.render_over(poses, webcam.background, blur)
        assert np.abs(fast - _through_the_whole_frame(renderer, poses, webcam.background, blur)).max() < 1e-3
    # a marker cut by the image's border: the lens's replicated border reads it, the whole frame is taken
    edge = [facing_pose(3, (-0.42, 0.0, 0.8), 0.06)]  # its region starts at column 0
    background = np.full((480, 640), 120.0, dtype=np.float32)
    fast = renderer.render_over(edge, background, blur)
    assert fast[:, :20].min() < 60  # the marker's black border is in the image
    assert np.abs(fast - _through_the_whole_frame(renderer, edge, background, blur)).max() < 1e-3


def test_bad_configurations_name_the_problem() -> None:
    task = get_task("trash")
    with pytest.raises(ConfigError, match=r"objects \['cube1', 'cube2', 'cube3'\] are not objects of the"):
        SimulatedCamera(CAMERA, markers("stacking"), task.object_names)
    with pytest.raises(ConfigError, match="reference marker 2 must be the 'table' object's"):
        SimulatedCamera(CAMERA, dataclasses.replace(markers("trash"), reference=2), task.object_names)
    with pytest.raises(ConfigError, match="coincide"):
        CameraPlacement((0.0, 0.0, 1.0), (0.0, 0.0, 1.0)).extrinsics()
    with pytest.raises(ConfigError, match="jpeg_quality"):
        ImageQuality(jpeg_quality=101)
