"""Pure conversions between bt_learner_msgs messages and core objects (no node, no I/O)."""

from __future__ import annotations

import array
import math
from typing import TYPE_CHECKING, Sequence

import numpy as np
from bt_learner_msgs.msg import ActionConditions as ActionConditionsMsg
from bt_learner_msgs.msg import Condition as ConditionMsg
from bt_learner_msgs.msg import ConditionSet, FeatureFrame, LearnedTree, NodeStatus, RecorderStatus
from builtin_interfaces.msg import Time
from sensor_msgs.msg import CameraInfo, Image

from bt_learner_ros.bt.tree import to_xml
from bt_learner_ros.errors import MessageError
from bt_learner_ros.perception.config import CameraModel, make_camera
from bt_learner_ros.perception.errors import ImageError

if TYPE_CHECKING:
    from bt_learner_ros.bt.executor import TreeNodeInfo
    from bt_learner_ros.data.recording import RecordingProgress
    from bt_learner_ros.learning.pipeline import LearnResult


def stamp_to_seconds(stamp: Time) -> float:
    """A ROS time stamp as float seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def seconds_to_stamp(seconds: float) -> Time:
    """Float seconds as a ROS time stamp."""
    sec = math.floor(seconds)
    return Time(sec=int(sec), nanosec=min(int(round((seconds - sec) * 1e9)), 999_999_999))


def feature_frame(names: Sequence[str], values: np.ndarray, stamp: Time, frame_id: str = "") -> FeatureFrame:
    """A FeatureFrame of ``values`` (metres, NaN = unseen), shape (len(names),)."""
    msg = FeatureFrame()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.names = list(names)
    msg.values = np.asarray(values, dtype=float).tolist()
    return msg


def frame_values(msg: FeatureFrame) -> dict[str, float]:
    """The frame as ``{name: value}``; raises MessageError when names and values differ in length."""
    if len(msg.names) != len(msg.values):
        raise MessageError(f"FeatureFrame has {len(msg.names)} names but {len(msg.values)} values")
    return dict(zip(msg.names, (float(v) for v in msg.values)))


# --- learner: LearnResult -> messages -------------------------------------------------------------


def _condition_msgs(ranges: dict[str, tuple[float, float]]) -> list[ConditionMsg]:
    return [ConditionMsg(feature=f, min=float(lo), max=float(hi)) for f, (lo, hi) in ranges.items()]


def learned_tree_msg(result: LearnResult, demonstrations: Sequence[str], stamp: Time) -> LearnedTree:
    """A LearnedTree message for a core ``LearnResult`` (XML only when the tree was built)."""
    msg = LearnedTree()
    msg.header.stamp = stamp
    msg.built = bool(result.built)
    msg.reason = result.reason
    msg.xml = to_xml(result.tree) if result.built and result.tree is not None else ""
    msg.selector = result.config.selector
    threshold = result.threshold
    msg.threshold = float("nan") if threshold is None else float(threshold)
    msg.preselect = result.config.preselect
    msg.n_nodes = int(result.n_nodes)
    msg.features_selected = list(result.features_selected)
    msg.actions = list(result.actions)
    msg.demonstrations = list(demonstrations)
    msg.learning_seconds = float(result.seconds)
    return msg


def condition_set_msg(result: LearnResult, stamp: Time) -> ConditionSet:
    """A ConditionSet message: every action's pre/post-conditions and the goal."""
    msg = ConditionSet()
    msg.header.stamp = stamp
    for action, conditions in result.conditions.items():
        msg.actions.append(ActionConditionsMsg(action=action, pre=_condition_msgs(conditions.pre),
                                               post=_condition_msgs(conditions.post)))
    msg.goal = [ConditionMsg(feature=c.feature, min=float(c.min), max=float(c.max)) for c in result.goal]
    return msg


# --- recorder and executor: core state -> status messages ----------------------------------------

def recorder_status_msg(progress: RecordingProgress | None, output_dir: str, demonstrations: Sequence[str],
                        interrupted: Sequence[str], message: str, stamp: Time,
                        action_label: str = "") -> RecorderStatus:
    """A RecorderStatus for the demonstration being recorded (None = idle), the latest action label and
    what is on disk."""
    msg = RecorderStatus()
    msg.header.stamp = stamp
    msg.action_label = action_label
    msg.recording = progress is not None
    if progress is not None:
        msg.participant = progress.participant
        msg.demonstration = progress.name
        msg.n_samples = progress.n_samples
    msg.output_dir = output_dir
    msg.demonstrations = list(demonstrations)
    msg.interrupted = list(interrupted)
    msg.message = message
    return msg


def post_conditions_by_action(msg: ConditionSet) -> dict[str, list[ConditionMsg]]:
    """``{action: [Condition, ...]}``: each action's learned post-conditions (for ExecuteSkill goals)."""
    return {entry.action: [ConditionMsg(feature=c.feature, min=c.min, max=c.max) for c in entry.post]
            for entry in msg.actions}


def node_status_msgs(nodes: Sequence[TreeNodeInfo]) -> list[NodeStatus]:
    """One NodeStatus per node of the executed tree (depth first), statuses still INVALID."""
    return [NodeStatus(id=n.id, parent_id=n.parent_id, type=n.type, name=n.name) for n in nodes]


def update_node_status_msgs(msgs: Sequence[NodeStatus], statuses: Sequence[int], messages: Sequence[str]) -> None:
    """Refresh the status (NodeStatus.STATUS_* values) and feedback of each NodeStatus in place."""
    for msg, status, message in zip(msgs, statuses, messages):
        msg.status = status
        msg.message = message


# --- sensor_msgs/Image and sensor_msgs/CameraInfo (perception) --------------------------------------


#: Pixel layouts of the image encodings that can be unpacked: (numpy dtype, channels).
IMAGE_LAYOUTS: dict[str, tuple[str, int]] = {
    "mono8": ("u1", 1), "8UC1": ("u1", 1), "bgr8": ("u1", 3), "rgb8": ("u1", 3), "8UC3": ("u1", 3),
    "bgra8": ("u1", 4), "rgba8": ("u1", 4), "8UC4": ("u1", 4),
    "mono16": ("u2", 1), "16UC1": ("u2", 1), "bgr16": ("u2", 3), "rgb16": ("u2", 3), "32FC1": ("f4", 1),
}


def image_to_array(msg: Image) -> np.ndarray:
    """The pixels of a ``sensor_msgs/Image`` as an array of shape (height, width) or (height, width, channels).

    Row padding (``step`` larger than a row) is dropped and multi-byte pixels are read in the message's
    byte order (``is_bigendian``). Raises ImageError for an encoding not in :data:`IMAGE_LAYOUTS` or a
    buffer too small for ``height`` x ``step``.
    """
    if msg.encoding not in IMAGE_LAYOUTS:
        raise ImageError(f"unsupported image encoding {msg.encoding!r} (expected one of {', '.join(IMAGE_LAYOUTS)})")
    kind, channels = IMAGE_LAYOUTS[msg.encoding]
    dtype = np.dtype(kind).newbyteorder(">" if msg.is_bigendian else "<")
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    row_bytes = width * channels * dtype.itemsize
    if height == 0 or width == 0:
        raise ImageError(f"empty image ({width}x{height})")
    if step < row_bytes:
        raise ImageError(f"{msg.encoding} image: step {step} is less than a row of {width} pixels ({row_bytes} bytes)")
    buffer = np.frombuffer(msg.data, dtype=np.uint8)
    if buffer.size < height * step:
        raise ImageError(f"{msg.encoding} image: {buffer.size} bytes of data for {height} rows of {step} bytes")
    rows = buffer[: height * step].reshape(height, step)[:, :row_bytes]
    pixels = np.ascontiguousarray(rows).view(dtype).reshape(height, width, channels)
    pixels = pixels.astype(dtype.newbyteorder("="), copy=False)
    return pixels[:, :, 0] if channels == 1 else pixels


def array_to_image(pixels: np.ndarray, encoding: str, stamp: Time | None = None, frame_id: str = "") -> Image:
    """A ``sensor_msgs/Image`` of ``pixels`` (shape (H, W) or (H, W, C), matching ``encoding``), rows unpadded."""
    if encoding not in IMAGE_LAYOUTS:
        raise ImageError(f"unsupported image encoding {encoding!r}")
    kind, channels = IMAGE_LAYOUTS[encoding]
    pixels = np.ascontiguousarray(pixels, dtype=np.dtype(kind))
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    if pixels.ndim != 3 or pixels.shape[2] != channels:
        raise ImageError(f"{encoding}: expected {channels} channel(s), got an array of shape {pixels.shape}")
    msg = Image()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(pixels.shape[0]), int(pixels.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 1 if pixels.dtype.byteorder == ">" else 0
    msg.step = int(pixels.shape[1] * channels * pixels.dtype.itemsize)
    msg.data = array.array("B", pixels.tobytes())
    return msg


def camera_info_to_camera(msg: CameraInfo) -> CameraModel:
    """The :class:`~bt_learner_ros.perception.config.CameraModel` of a ``sensor_msgs/CameraInfo``.

    Raises :class:`~bt_learner_ros.errors.ConfigError` when the message is not a usable calibration
    (zero size, zero focal length, a distortion model solvePnP does not know).
    """
    return make_camera(int(msg.width), int(msg.height), list(msg.k), list(msg.d), msg.distortion_model,
                       msg.header.frame_id, "camera_info")


def camera_to_camera_info(camera: CameraModel, stamp: Time | None = None, frame_id: str = "") -> CameraInfo:
    """A ``sensor_msgs/CameraInfo`` of ``camera`` (identity rectification, P = [K | 0])."""
    msg = CameraInfo()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = camera.width, camera.height
    msg.distortion_model = camera.distortion_model
    msg.d = [float(v) for v in camera.distortion]
    msg.k = [float(v) for v in camera.matrix.reshape(-1)]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [float(v) for v in np.hstack([camera.matrix, np.zeros((3, 1))]).reshape(-1)]
    return msg
