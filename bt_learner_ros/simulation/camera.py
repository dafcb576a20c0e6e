"""The simulated tasks in front of a webcam: where their objects' markers are mounted, and the scenes of
a replayed demonstration to render frame by frame.

The webcam itself (rendering, lens, blur, noise, compression, occlusion) is
:class:`bt_learner_ros.perception.webcam.SimulatedCamera`; sim_world_node gives it a task's objects and
its markers file, whose ``object_frames`` are :data:`MARKER_MOUNTS`. Metres and seconds, in the table
frame of :mod:`.tasks`; nothing here imports rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bt_learner_ros.simulation.demonstrations import demo_name, participant_name, simulate_trajectory
from bt_learner_ros.simulation.tasks import TaskDefinition

#: Where the markers of the simulated tasks' objects sit on them, as the static transform marker -> object
#: that the markers files declare (``object_frames`` of ``config/sim_markers_<task>.yaml``, which the world
#: and perception both read): the object's reference point in the marker's frame, metres. Every marker
#: lies flat with the table's axes (marker x = table x, y = table y, z up), so the object point is the
#: marker's centre plus the translation, in table axes too. The hand's marker stands on a short post 6 cm
#: above the back of the hand, 2 cm behind the grip point and 3 cm to its far side, away from the camera
#: (at the grip point it would hide a held object's marker from any camera that sees the hand; 2 cm behind
#: only, it still covered the rim of the held object's marker from the demonstrator's side: the pose
#: checks rejected the held object in 12 % of the frames of the trash grasps and carries of nominal runs,
#: 10 % on stacking, against 0.4 % and 7 % with the 3 cm to the far side -- 9 new scenes each, descend
#: style, 10 Hz); the trashcan's lies on the table beside the can, 15 cm to
#: its -x side (at its bottom the trash hides it); the table's reference marker lies in a free corner of
#: the table, where no object is put down, and the table frame's origin is 30 cm and 22 cm away from it
#: (tidy: the table's at its free left edge; the trashcan's 10 cm to the can's -x side and 15 cm towards
#: the camera, the bin's 14 cm to its +x side and 10 cm towards the camera: beside the containers on their
#: +x side only, the carried cup and the hand over the bin hid the trashcan's marker from the camera for
#: longer than the hold, so the paper's place in the trashcan was unknown while the cup was put away, and
#: the goal learned from perceived demonstrations lost the paper's relations -- projected markers of p01-p04's
#: demonstrations, frames in an occlusion longer than 0.5 s: trashcan 15.7 % -> 0.7 %, bin 10.3 % -> 0 %).
#: The other objects' markers are on their points (no entry). Perception composes each marker's pose with
#: its transform, so the perceived features are the object features of the exact-feature simulation
#: (hand grip point to trash centre, not marker to marker). (Stacking: a cube's marker on its top is
#: covered once another cube stands on it -- what a camera would see; the markers files'
#: ``object_permanence`` keeps a covered cube where it was, :mod:`bt_learner_ros.perception.permanence`.)
#: Each entry is an ``object_frames`` entry of the markers file, by object name.
MARKER_MOUNTS: dict[str, dict[str, dict[str, tuple[float, float, float]]]] = {
    "trash": {"hand": {"translation": (0.02, -0.03, -0.06)}, "trashcan": {"translation": (-0.15, 0.02, 0.0)},
              "table": {"translation": (-0.30, 0.22, 0.0)}},
    "stacking": {"hand": {"translation": (0.02, -0.03, -0.06)}, "table": {"translation": (0.45, 0.28, 0.0)}},
    "tidy": {"hand": {"translation": (0.02, -0.03, -0.06)}, "trashcan": {"translation": (0.10, 0.15, 0.0)},
             "bin": {"translation": (-0.14, 0.10, 0.0)}, "table": {"translation": (0.50, -0.02, 0.0)}},
}


@dataclass(frozen=True, eq=False)
class ReplayedScenes:
    """What the camera sees of one simulated demonstration: the true marker positions frame by frame.

    Attributes:
        participant, name: the demonstration's participant folder and file stem (``p04``, ``demo1``).
        t: sample times from 0, shape (T,), seconds.
        labels: the annotated action of each sample, shape (T,), ``""`` = none.
        positions: the objects' true positions, shape (T, n_objects, 3), table frame, metres.
    """

    participant: str
    name: str
    t: np.ndarray
    labels: np.ndarray
    positions: np.ndarray


def replayed_scenes(task: TaskDefinition, participant: int, demo: int, seed: int = 0,
                    fixed_order: bool = False) -> ReplayedScenes:
    """The scenes of demonstration ``demo`` of ``participant`` (both from 0), to render frame by frame: the
    same motion and labels as :func:`~.demonstrations.simulate_demonstration` (``seed``, ``fixed_order`` as
    there), before its marker noise and dropouts (the camera and perception make their own)."""
    true, _, labels = simulate_trajectory(task, participant, demo, seed, fixed_order)
    t = np.round(np.arange(len(labels)) / task.sample_rate, 6)
    return ReplayedScenes(participant_name(participant), demo_name(demo), t, labels, true)
