# ArUco markers of the simulated trash world (sim_world_node renders them, perception_node
# tracks them; both read this file). Every object wears a marker flat on its top (the hand's on
# a post, the trashcan's beside the can); `object_frames` says where each marker sits on its
# object (the static transform marker -> object, bt_learner_ros/simulation/camera.py
# MARKER_MOUNTS), so the features are the objects' own, those of the exact-feature simulation.
# The table's marker is the reference; its object frame is the table frame. The objects are in
# the task's order and `features` is the task's layout (67 features), so the perceived features
# have the names and columns of the simulated demonstrations (docs/perception.md: every key).
dictionary: DICT_4X4_50
marker_length: 0.06          # metres: hand and task objects
markers:
  0: hand
  1: table
  2: trash
  3: trashcan
  4: mug
  5: box
  6: book
  7: lamp
marker_lengths:               # the table's reference marker and the distractors: larger
  1: 0.12
  4: 0.08
  5: 0.08
  6: 0.08
  7: 0.08
reference: 1
hold_time: 0.5               # seconds an occluded object keeps its last position
reference_hold_time: 5.0
corner_refinement: lines
object_frames:               # marker -> object (static transform, marker's frame, metres): the object's point
  0: {translation: [0.02, -0.03, -0.06]}  # hand: on a 6 cm post, 2 cm behind the grip point, 3 cm to its far side
  3: {translation: [-0.15, 0.02, 0.0]}   # trashcan: beside the can, 15 cm to its +x side
  1: {translation: [-0.3, 0.22, 0.0]}   # table: in a free corner; the table frame's origin from there
object_permanence:           # an object at rest stays known while hidden: under another one, or while the hand
  movers: [hand]             # is away from it (docs/perception.md); the hand moves objects, nothing else does
  footprint: 0.03            # metres: a cover's point within a cube's half side (2.5 cm) and 0.5 cm off centre
  height: 0.07               # metres: a cube's centre 5 cm over the one it rests on, and 2 cm margin
resting_heights:             # metres: each marker's centre over the table when its object rests there (the
                             # object's point: half its height); nothing can be seen lower (pose_checks.below_rest)
  2: 0.03
  4: 0.05
  5: 0.04
  6: 0.015
  7: 0.2
features:
  - d_hand_table
  - dx_hand_table
  - dy_hand_table
  - dz_hand_table
  - d_hand_trash
  - dx_hand_trash
  - dy_hand_trash
  - dz_hand_trash
  - d_hand_trashcan
  - dx_hand_trashcan
  - dy_hand_trashcan
  - dz_hand_trashcan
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
  - d_hand_lamp
  - dx_hand_lamp
  - dy_hand_lamp
  - dz_hand_lamp
  - d_table_trash
  - dx_table_trash
  - dy_table_trash
  - dz_table_trash
  - d_table_trashcan
  - d_table_mug
  - d_table_box
  - d_table_book
  - d_table_lamp
  - d_trash_trashcan
  - dx_trash_trashcan
  - dy_trash_trashcan
  - dz_trash_trashcan
  - d_trash_mug
  - dx_trash_mug
  - dy_trash_mug
  - dz_trash_mug
  - d_trash_box
  - dx_trash_box
  - dy_trash_box
  - dz_trash_box
  - d_trash_book
  - dx_trash_book
  - dy_trash_book
  - dz_trash_book
  - d_trash_lamp
  - dx_trash_lamp
  - dy_trash_lamp
  - dz_trash_lamp
  - d_trashcan_mug
  - d_trashcan_box
  - d_trashcan_book
  - d_trashcan_lamp
  - d_mug_box
  - d_mug_book
  - d_mug_lamp
  - d_box_book
  - d_box_lamp
  - d_book_lamp
