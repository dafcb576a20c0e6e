"""Typed errors of the perception sub-package.

Bad configuration files raise :class:`bt_learner_ros.errors.ConfigError` (naming the file and key);
the errors here are about the data flowing through: images and videos.
"""

from __future__ import annotations

from bt_learner_ros.errors import BtLearnerError


class PerceptionError(BtLearnerError):
    """Base class of the errors raised while perceiving images or videos."""


class ImageError(PerceptionError):
    """An image cannot be used: unsupported encoding, wrong shape, size not the camera's."""


class VideoError(PerceptionError):
    """A video file cannot be opened or decoded."""


class CalibrationError(PerceptionError):
    """A camera cannot be calibrated from the images given: no board found, too few views."""
