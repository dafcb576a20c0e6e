"""The task description of a dataset: ``DATASET/task.yaml``.

``task.yaml`` names the task and its goal, lists the manually defined necessary conditions
(``necessary_conditions: [{action, kind: pre|post, feature}]``, for the N_cs metric) and may carry more
keys (``baseline_features`` for the baseline selector, ``jitter`` hints, ``simulation`` settings), kept
in :attr:`TaskSpec.extra`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import yaml

from bt_learner_ros.data.files import atomic_write_text
from bt_learner_ros.errors import ConfigError

TASK_FILE = "task.yaml"


@dataclass(frozen=True)
class NecessaryCondition:
    """A manually defined condition the task needs: ``feature`` is a ``kind`` condition of ``action``."""

    action: str
    kind: Literal["pre", "post"]
    feature: str


@dataclass
class TaskSpec:
    """What ``task.yaml`` says about a task: its name, goal description, necessary conditions.

    Attributes:
        name: the task's name (``trash``, ``stacking``, ...).
        goal: a description of the goal.
        necessary_conditions: the manually defined conditions of the N_cs metric.
        extra: every other key of the file (``baseline_features``, ``jitter``, ``simulation``, ...).
        source: the file it was read from ("" when built in memory), for error messages.
    """

    name: str = ""
    goal: str = ""
    necessary_conditions: list[NecessaryCondition] = field(default_factory=list)
    extra: dict = field(default_factory=dict)
    source: str = field(default="", compare=False)

    def baseline_features(self) -> list[str] | None:
        """The ``baseline_features`` list of the file (the baseline selector's features), ``None`` when absent.

        Raises:
            ConfigError: the entry is not a list of feature names.
        """
        listed = self.extra.get("baseline_features")
        if not listed:
            return None
        if not isinstance(listed, list) or not all(isinstance(f, str) for f in listed):
            raise ConfigError(f"{self.source or TASK_FILE}: baseline_features must be a list of feature names, "
                              f"got {listed!r}")
        return list(listed)


def read_task(path: str | Path) -> TaskSpec:
    """Read ``task.yaml``; raise :class:`ConfigError` naming the file and the problem."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"{path}: cannot read task file ({err})") from err
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at top level, got {type(data).__name__}")
    conditions = []
    for index, entry in enumerate(data.get("necessary_conditions") or []):
        if not isinstance(entry, dict) or not {"action", "kind", "feature"} <= set(entry):
            raise ConfigError(f"{path}: necessary_conditions[{index}] needs action, kind and feature; got {entry!r}")
        if entry["kind"] not in ("pre", "post"):
            raise ConfigError(f"{path}: necessary_conditions[{index}].kind must be pre or post, got {entry['kind']!r}")
        conditions.append(NecessaryCondition(str(entry["action"]), entry["kind"], str(entry["feature"])))
    extra = {k: v for k, v in data.items() if k not in ("name", "goal", "necessary_conditions")}
    return TaskSpec(str(data.get("name", "")), str(data.get("goal", "")), conditions, extra, str(path))


def write_task(task: TaskSpec, path: str | Path) -> Path:
    """Write ``task.yaml`` atomically."""
    data: dict = {}
    if task.name:
        data["name"] = task.name
    if task.goal:
        data["goal"] = task.goal
    data.update(task.extra)
    data["necessary_conditions"] = [
        {"action": c.action, "kind": c.kind, "feature": c.feature} for c in task.necessary_conditions
    ]
    path = Path(path)
    atomic_write_text(path, yaml.safe_dump(data, sort_keys=False))
    return path
