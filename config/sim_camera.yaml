# The simulated world's webcam (sim_world_node, parameter camera_file), in the ROS camera_info YAML
# format: 640x480, about 56 degrees horizontal field of view, a little barrel distortion, the
# principal point a few pixels off centre -- what calibrating a cheap webcam gives. The world
# renders its images through this lens and publishes these numbers on camera_info, so the
# perception node needs no camera file of its own.
image_width: 640
image_height: 480
camera_name: sim_webcam
camera_matrix:            # [fx, 0, cx, 0, fy, cy, 0, 0, 1], pixels
  rows: 3
  cols: 3
  data: [600.0, 0.0, 322.4, 0.0, 600.0, 237.1, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:  # [k1, k2, p1, p2, k3]
  rows: 1
  cols: 5
  data: [-0.06, 0.04, 0.0005, -0.0003, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [600.0, 0.0, 322.4, 0.0, 0.0, 600.0, 237.1, 0.0, 0.0, 0.0, 1.0, 0.0]
