"""ArUco perception: marker poses from images to the distance features of the DESIGN.md contract.

The core of the perception node and of ``bt-learn perceive`` (the same code path, live or offline):

- :mod:`~bt_learner_ros.perception.config`: camera intrinsics (ROS ``camera_info`` YAML) and the markers
  file (dictionary, marker sizes, ``id -> object``, reference marker, occlusion hold, feature subset);
- :mod:`~bt_learner_ros.perception.detector`: ArUco detection, corner refinement and the camera's edge
  bias, square-marker pose (IPPE), reference frame, the occlusion hold;
- :mod:`~bt_learner_ros.perception.pipeline`: one image in, one feature frame out;
- :mod:`~bt_learner_ros.perception.video`: video files in, a demonstration out;
- :mod:`~bt_learner_ros.perception.calibration`: camera calibration from ChArUco board photos to the
  camera_info YAML (``bt-learn calibrate``);
- :mod:`~bt_learner_ros.perception.board_photos`: photos of a board of known layout as ground truth
  (the real-photo test and benchmark);
- :mod:`~bt_learner_ros.perception.render`: markers drawn at known poses, for tests and benchmarks
  (opt-in: never imported by the others).

Nothing here imports rclpy or the generated messages.
"""
