"""perception/render.py: a rendered marker's edges are where the print's are, whatever its sub-pixel position."""

from __future__ import annotations

import numpy as np

from bt_learner_ros.perception.config import load_camera, markers_from_dict
from bt_learner_ros.perception.pipeline import PerceptionPipeline
from bt_learner_ros.perception.render import MarkerPose, RegionRenderer
from bt_learner_ros.perception.webcam import CameraPlacement
from ros_helpers import REPO


def test_a_small_marker_is_measured_alike_at_every_sub_pixel_position() -> None:
    """A 4.5 cm marker lying on the simulated table 1.1 m from the webcam (about 18 pixels wide), moved in
    30 steps of under a millimetre (a fraction of a pixel): its position along the viewing ray, which comes
    from its apparent size, scatters by 2.1 mm (largest 6.3 mm). With the print sampled at one point per
    supersampled pixel, edges snapped to the half-pixel grid: 4.6 mm (largest 8.8 mm), 3 of 30 not found."""
    camera = load_camera(REPO / "config" / "sim_camera.yaml")
    rotation, translation = CameraPlacement().extrinsics()
    markers = markers_from_dict({"dictionary": "DICT_4X4_50", "marker_length": 0.045, "markers": {8: "cube"},
                                 "hold_time": 0.0})
    renderer = RegionRenderer(camera, "DICT_4X4_50", supersample=2, black=25, white=215)
    errors = []
    for k in range(30):
        centre = rotation @ np.array([0.1 + 0.0007 * k, 0.15 + 0.0003 * k, 0.05]) + translation
        image = renderer.render_over([MarkerPose(8, rotation, centre, 0.045)],
                                     np.full((camera.height, camera.width), 165.0, np.float32), 0.6)
        result = PerceptionPipeline(markers, camera).process_gray(np.clip(np.rint(image), 0, 255).astype(np.uint8),
                                                                  0.0)
        assert result.seen[0], k
        errors.append(np.dot(result.positions[0] - centre, centre / np.linalg.norm(centre)))
    assert np.std(errors) < 0.003 and np.max(np.abs(errors)) < 0.008
