# ArUco markers of the simulated tidy-up world (sim_world_node renders them, perception_node
# tracks them; both read this file). Every object wears a marker flat on its top (the hand's on
# a post, the trashcan's and the bin's beside their containers); `object_frames` says where each
# marker sits on its object (the static transform marker -> object, bt_learner_ros/simulation/camera.py
# MARKER_MOUNTS), so the features are the objects' own, those of the exact-feature simulation.
# The table's marker is the reference; its object frame is the table frame. The objects are in
# the task's order and `features` is the task's layout (117 features), so the perceived features
# have the names and columns of the simulated demonstrations (docs/perception.md: every key).
dictionary: DICT_4X4_50
marker_length: 0.06          # metres: hand and task objects
markers:
  0: hand
  1: table
  2: paper
  8: cup
  3: trashcan
  9: bin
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
  3: {translation: [0.10, 0.15, 0.0]}    # trashcan: on the table 10 cm to its -x side, 15 cm towards the camera
  9: {translation: [-0.14, 0.10, 0.0]}   # bin: on the table 14 cm to its +x side, 10 cm towards the camera
  1: {translation: [0.5, -0.02, 0.0]}    # table: at the free left edge; the table frame's origin from there
object_permanence:           # an object at rest stays known while hidden: under another one, or while the hand
  movers: [hand]             # is away from it (docs/perception.md); the hand moves objects, nothing else does
  footprint: 0.03            # metres: a cover's point within a cube's half side (2.5 cm) and 0.5 cm off centre
  height: 0.07               # metres: a cube's centre 5 cm over the one it rests on, and 2 cm margin
resting_heights:             # metres: each marker's centre over the table when its object rests there (the
                             # object's point: half its height); nothing can be seen lower (pose_checks.below_rest)
  2: 0.03
  8: 0.03
  4: 0.05
  5: 0.04
  6: 0.015
  7: 0.2
features:
  - d_hand_table
  - dx_hand_table
  - dy_hand_table
  - dz_hand_table
  - d_hand_paper
  - dx_hand_paper
  - dy_hand_paper
  - dz_hand_paper
  - d_hand_cup
  - dx_hand_cup
  - dy_hand_cup
  - dz_hand_cup
  - d_hand_trashcan
  - dx_hand_trashcan
  - dy_hand_trashcan
  - dz_hand_trashcan
  - d_hand_bin
  - dx_hand_bin
  - dy_hand_bin
  - dz_hand_bin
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
  - d_table_paper
  - dx_table_paper
  - dy_table_paper
  - dz_table_paper
  - d_table_cup
  - dx_table_cup
  - dy_table_cup
  - dz_table_cup
  - d_table_trashcan
  - d_table_bin
  - d_table_mug
  - d_table_box
  - d_table_book
  - d_table_lamp
  - d_paper_cup
  - dx_paper_cup
  - dy_paper_cup
  - dz_paper_cup
  - d_paper_trashcan
  - dx_paper_trashcan
  - dy_paper_trashcan
  - dz_paper_trashcan
  - d_paper_bin
  - dx_paper_bin
  - dy_paper_bin
  - dz_paper_bin
  - d_paper_mug
  - dx_paper_mug
  - dy_paper_mug
  - dz_paper_mug
  - d_paper_box
  - dx_paper_box
  - dy_paper_box
  - dz_paper_box
  - d_paper_book
  - dx_paper_book
  - dy_paper_book
  - dz_paper_book
  - d_paper_lamp
  - dx_paper_lamp
  - dy_paper_lamp
  - dz_paper_lamp
  - d_cup_trashcan
  - dx_cup_trashcan
  - dy_cup_trashcan
  - dz_cup_trashcan
  - d_cup_bin
  - dx_cup_bin
  - dy_cup_bin
  - dz_cup_bin
  - d_cup_mug
  - dx_cup_mug
  - dy_cup_mug
  - dz_cup_mug
  - d_cup_box
  - dx_cup_box
  - dy_cup_box
  - dz_cup_box
  - d_cup_book
  - dx_cup_book
  - dy_cup_book
  - dz_cup_book
  - d_cup_lamp
  - dx_cup_lamp
  - dy_cup_lamp
  - dz_cup_lamp
  - d_trashcan_bin
  - d_trashcan_mug
  - d_trashcan_box
  - d_trashcan_book
  - d_trashcan_lamp
  - d_bin_mug
  - d_bin_box
  - d_bin_book
  - d_bin_lamp
  - d_mug_box
  - d_mug_book
  - d_mug_lamp
  - d_box_book
  - d_box_lamp
  - d_book_lamp
