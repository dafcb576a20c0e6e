"""Learning from a folder of recorded demonstrations, as the learner node does it (ROS-free).

The recorder writes ``<folder>/<participant>/<demo>.csv``; a learn request names demonstrations as
``participant/demo`` or a whole ``participant`` (empty = every demonstration in the folder).
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Sequence

from bt_learner_ros.data.dataset import Demonstration, demonstration_files, read_demonstration
from bt_learner_ros.data.task import TASK_FILE, read_task
from bt_learner_ros.errors import LearnRequestError
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import LearnResult, learn


def select_demonstrations(root: Path, selection: Sequence[str]) -> list[Demonstration]:
    """Read the demonstrations of ``root`` that ``selection`` names (all when it is empty)."""
    if not root.is_dir():
        raise LearnRequestError(f"no demonstrations: folder {root} does not exist")
    files = demonstration_files(root)
    if not files:
        raise LearnRequestError(f"no demonstrations in {root}")
    labels = {f"{p.parent.name}/{p.stem}": p for p in files}
    if not selection:
        chosen = list(labels.values())
    else:
        chosen = []
        for item in selection:
            item = item.strip().strip("/")
            if item in labels:
                chosen.append(labels[item])
                continue
            of_participant = [p for label, p in labels.items() if label.split("/")[0] == item]
            if not of_participant:
                raise LearnRequestError(f"unknown demonstration {item!r}; {root} has {', '.join(sorted(labels))}")
            chosen.extend(of_participant)
    return [read_demonstration(p) for p in dict.fromkeys(chosen)]


def learn_from_folder(root: Path, selection: Sequence[str], config: LearnConfig) -> tuple[LearnResult, list[str]]:
    """Learn from the selected demonstrations; returns the result and the ``participant/demo`` labels used.

    The baseline's feature list comes from ``config`` or else from ``root/task.yaml``
    (:meth:`~bt_learner_ros.learning.config.LearnConfig.from_options`, as for ``bt-learn learn``).

    Raises:
        LearnRequestError: the selection names no demonstrations of ``root``.
        DatasetError, ConfigError, LearningError: bad demonstrations, task file or configuration.
    """
    demos = select_demonstrations(root, selection)
    if not config.baseline_features and (root / TASK_FILE).is_file():
        config = LearnConfig.from_options(task=read_task(root / TASK_FILE), **asdict(config))
    return learn(demos, config), [d.label for d in demos]
