"""Typed errors of the core library: the one hierarchy every part of the package raises from.

Each message says what was expected and what came, and names the file where there is one, so that
the CLI can print it as one line (exit status 2) and the nodes can log it and keep running::

    BtLearnerError
    ├── DatasetError          a demonstration file or folder breaks the dataset contract
    ├── ConfigError           a configuration (task.yaml, camera, markers, learning options) is malformed
    ├── LearningError         conditions could not be learned from the given demonstrations
    │   └── TreeBuildError    backchaining could not build a tree
    ├── CorrectionError       an edit or an edited conditions file is not valid, or leaves no tree
    ├── InvalidTreeError      a tree (XML or model) is not a valid tree of the contract
    ├── LearnRequestError     a learn request names no usable demonstrations
    ├── RecordingError        a recording request cannot be honoured
    ├── OutputError           an output cannot be written there (``--out`` names a file, ...)
    ├── MessageError          a message breaks its interface contract (FeatureFrame names vs values)
    ├── EngineError           a Behavior Tree engine cannot run (its package is not installed)
    └── PerceptionError       images and videos (bt_learner_ros.perception.errors: ImageError, VideoError)
"""

from __future__ import annotations


class BtLearnerError(Exception):
    """Base class of every error the core raises on bad input."""


class DatasetError(BtLearnerError):
    """A demonstration file or folder does not follow the dataset contract."""


class ConfigError(BtLearnerError):
    """A configuration (task file, camera, markers, learning options) is malformed."""


class LearningError(BtLearnerError):
    """Conditions could not be learned from the given demonstrations."""


class TreeBuildError(LearningError):
    """Backchaining could not build a tree (unachievable condition, cycle, empty goal)."""


class CorrectionError(BtLearnerError):
    """An edit or an edited conditions file is not valid, or leaves a tree that cannot be built."""


class InvalidTreeError(BtLearnerError):
    """A tree (XML or model) is not a valid tree of the contract."""


class LearnRequestError(BtLearnerError):
    """A learn request names no usable demonstrations."""


class RecordingError(BtLearnerError):
    """A recording request cannot be honoured (not recording, name taken, nothing labelled, ...)."""


class OutputError(BtLearnerError):
    """An output cannot be written where it was asked for (a file where a folder is meant, no permission)."""


class MessageError(BtLearnerError):
    """A message does not follow its interface contract (a FeatureFrame with more names than values, ...)."""


class EngineError(BtLearnerError):
    """A Behavior Tree engine cannot run here (BehaviorTree.CPP without the ``behaviortreepy`` package)."""

