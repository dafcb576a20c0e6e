# ArUco markers of the simulated stacking world (sim_world_node renders them, perception_node
# tracks them; both read this file). Every object wears a marker flat on its top (the hand's on a post);
# `object_frames` says where each marker sits on its object (the static transform marker -> object,
# bt_learner_ros/simulation/camera.py MARKER_MOUNTS), so the features are the objects' own, those of
# the exact-feature simulation. The table's marker is the reference; its object frame is the table
# frame. The objects are in the task's order and `features` is the task's layout (97 features), so the
# perceived features have the names and columns of the simulated demonstrations (docs/perception.md:
# every key).
dictionary: DICT_4X4_50
marker_length: 0.045         # metres: the cubes (5 cm)
markers:
  0: hand
  1: table
  8: cube1
  9: cube2
  10: cube3
  4: mug
  5: box
  6: book
marker_lengths:               # the hand; the table's reference marker and the distractors: larger
  0: 0.06
  1: 0.12
  4: 0.08
  5: 0.08
  6: 0.08
reference: 1
hold_time: 0.5               # seconds an occluded object keeps its last position
reference_hold_time: 5.0
corner_refinement: lines
object_frames:               # marker -> object (static transform, marker's frame, metres): the object's point
  0: {translation: [0.02, -0.03, -0.06]}  # hand: on a 6 cm post, 2 cm behind the grip point, 3 cm to its far side
  1: {translation: [0.45, 0.28, 0.0]}   # table: in a free corner; the table frame's origin from there
object_permanence:           # an object at rest stays known while hidden: under another one, or while the hand
  movers: [hand]             # is away from it (docs/perception.md); the hand moves objects, nothing else does
  footprint: 0.03            # metres: a cover's point within a cube's half side (2.5 cm) and 0.5 cm off centre
  height: 0.07               # metres: a cube's centre 5 cm over the one it rests on, and 2 cm margin
resting_heights:             # metres: each marker's centre over the table when its object rests there (the
                             # object's point: half its height); nothing can be seen lower (pose_checks.below_rest)
  8: 0.025
  9: 0.025
  10: 0.025
  4: 0.05
  5: 0.04
  6: 0.015
features:
  - d_hand_table
  - dx_hand_table
  - dy_hand_table
  - dz_hand_table
  - d_hand_cube1
  - dx_hand_cube1
  - dy_hand_cube1
  - dz_hand_cube1
  - d_hand_cube2
  - dx_hand_cube2
  - dy_hand_cube2
  - dz_hand_cube2
  - d_hand_cube3
  - dx_hand_cube3
  - dy_hand_cube3
  - dz_hand_cube3
  - d_hand_mug
  - dx_hand_mug
  - dy_hand_mug
  - dz_hand_mug
  - d_hand_box
  - dx_hand_box
  - dy_hand_box
  - dz_hand_box
  - d_hand_book
  - dx_hand_book
  - dy_hand_book
  - dz_hand_book
  - d_table_cube1
  - dx_table_cube1
  - dy_table_cube1
  - dz_table_cube1
  - d_table_cube2
  - dx_table_cube2
  - dy_table_cube2
  - dz_table_cube2
  - d_table_cube3
  - dx_table_cube3
  - dy_table_cube3
  - dz_table_cube3
  - d_table_mug
  - dz_table_mug
  - d_table_box
  - dz_table_box
  - d_table_book
  - dz_table_book
  - d_cube1_cube2
  - dx_cube1_cube2
  - dy_cube1_cube2
  - dz_cube1_cube2
  - d_cube1_cube3
  - dx_cube1_cube3
  - dy_cube1_cube3
  - dz_cube1_cube3
  - d_cube1_mug
  - dx_cube1_mug
  - dy_cube1_mug
  - dz_cube1_mug
  - d_cube1_box
  - dx_cube1_box
  - dy_cube1_box
  - dz_cube1_box
  - d_cube1_book
  - dx_cube1_book
  - dy_cube1_book
  - dz_cube1_book
  - d_cube2_cube3
  - dx_cube2_cube3
  - dy_cube2_cube3
  - dz_cube2_cube3
  - d_cube2_mug
  - dx_cube2_mug
  - dy_cube2_mug
  - dz_cube2_mug
  - d_cube2_box
  - dx_cube2_box
  - dy_cube2_box
  - dz_cube2_box
  - d_cube2_book
  - dx_cube2_book
  - dy_cube2_book
  - dz_cube2_book
  - d_cube3_mug
  - dx_cube3_mug
  - dy_cube3_mug
  - dz_cube3_mug
  - d_cube3_box
  - dx_cube3_box
  - dy_cube3_box
  - dz_cube3_box
  - d_cube3_book
  - dx_cube3_book
  - dy_cube3_book
  - dz_cube3_book
  - d_mug_box
  - d_mug_book
  - d_box_book
