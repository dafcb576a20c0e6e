# ArUco markers tracked by perception_node and `bt-learn perceive` (every key: docs/perception.md).
dictionary: DICT_4X4_50      # OpenCV predefined dictionary
marker_length: 0.06          # metres: side of the black square (without the white margin)
markers:                     # marker id -> object name (no '_'); feature order follows this order
  0: hand
  1: trash
  2: trashcan
marker_lengths:              # optional per-id side length, metres
  10: 0.10
reference: 10                # optional: features in the frame of this marker (a marker on the table)
hold_time: 0.3               # seconds an occluded object keeps its last position (0 = none)
reference_hold_time: 5.0     # seconds an occluded reference marker keeps its last pose
corner_refinement: lines     # lines | subpix | none | contour | apriltag
# threshold_cascade: true    # default: ArUco's smallest threshold window first, the others (then the bits re-read from each cell's middle) only for a missing marker
# features: [d_hand_trash, d_trash_trashcan]   # optional subset of the features to publish
# detector_parameters: {adaptiveThreshWinSizeMax: 33}   # optional cv2.aruco.DetectorParameters fields
