"""The files of a learned folder: ``conditions.json`` and ``report.json``, and what they name.

- :func:`parse_conditions` validates a ``conditions.json`` against the demonstrations,
  :func:`conditions_json` is its form of conditions in memory, :func:`read_json` reads either file
  with a one-line error;
- :func:`config_from_report` is the :class:`~bt_learner_ros.learning.config.LearnConfig` a report
  recorded, :func:`report_demonstrations` the demonstrations it lists (``demonstrations``, relative to
  its folder), or those of another folder.

Writing the files is :func:`bt_learner_ros.learning.pipeline.write_outputs`.
"""

from __future__ import annotations

import json
import math
from dataclasses import fields
from pathlib import Path
from typing import Any, Mapping, Sequence

from bt_learner_ros.data.dataset import Demonstration, read_dataset, read_demonstration
from bt_learner_ros.errors import BtLearnerError, CorrectionError
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.ranges import ActionConditions

CONDITIONS_FILE = "conditions.json"
REPORT_FILE = "report.json"
PHASES = ("pre", "post")
"""The two kinds of condition of an action, as ``conditions.json`` names them."""


def parse_conditions(data: Any, where: str, actions: Sequence[str],
                     feature_names: Sequence[str]) -> dict[str, ActionConditions]:
    """Validate the content of a ``conditions.json`` against the demonstrations.

    Args:
        data: the parsed JSON, ``{action: {"pre": {feature: [min, max]}, "post": {...}}}``.
        where: the file, for messages.
        actions: the demonstrated actions (every one must be there, no other).
        feature_names: the demonstrations' features.

    Returns:
        action -> its conditions, in the demonstrated order.

    Raises:
        CorrectionError: one line naming the file, the entry and the problem (unknown action or
            feature, a range that is not two finite numbers, min > max, a missing action, an empty goal).
    """
    if not isinstance(data, dict):
        raise CorrectionError(f"{where}: expected an object {{action: {{\"pre\": ..., \"post\": ...}}}}, "
                              f"got {type(data).__name__}")
    unknown = [a for a in data if a not in actions]
    if unknown:
        raise CorrectionError(f"{where}: {unknown[0]}: unknown action; the demonstrations have {', '.join(actions)}")
    missing = [a for a in actions if a not in data]
    if missing:
        raise CorrectionError(f"{where}: lacks action {missing[0]} (give it empty \"pre\" and \"post\" to have "
                              "no conditions)")
    known = set(feature_names)
    result: dict[str, ActionConditions] = {}
    for action in actions:
        entry = data[action]
        if not isinstance(entry, dict):
            raise CorrectionError(f"{where}: {action}: expected {{\"pre\": ..., \"post\": ...}}, got {entry!r}")
        extra = [k for k in entry if k not in PHASES]
        if extra:
            raise CorrectionError(f"{where}: {action}: unknown key {extra[0]!r}; expected pre and post")
        conditions = ActionConditions(action)
        for phase in PHASES:
            ranges = entry.get(phase, {})
            if not isinstance(ranges, dict):
                raise CorrectionError(f"{where}: {action}.{phase}: expected {{feature: [min, max]}}, got {ranges!r}")
            for feature, value in ranges.items():
                name = f"{action}.{phase}.{feature}"
                if feature not in known:
                    raise CorrectionError(f"{where}: {name}: unknown feature; the demonstrations have "
                                          f"{len(feature_names)} features, e.g. {', '.join(feature_names[:4])}")
                if (not isinstance(value, list) or len(value) != 2
                        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
                        or not all(math.isfinite(v) for v in value)):
                    raise CorrectionError(f"{where}: {name}: expected a range [min, max] of two finite numbers "
                                          f"(metres), got {json.dumps(value)}")
                if value[0] > value[1]:
                    raise CorrectionError(f"{where}: {name}: expected min <= max, got [{value[0]}, {value[1]}]")
                getattr(conditions, phase)[feature] = (float(value[0]), float(value[1]))
        result[action] = conditions
    last = actions[-1]
    if not result[last].post:
        raise CorrectionError(f"{where}: {last}.post: the goal is the last action's post-conditions and it has none: "
                              "no action would achieve anything")
    return result


def conditions_json(conditions: Mapping[str, ActionConditions]) -> dict:
    """The ``conditions.json`` form of ``conditions``."""
    return {a: {"pre": {f: [lo, hi] for f, (lo, hi) in c.pre.items()},
                "post": {f: [lo, hi] for f, (lo, hi) in c.post.items()}} for a, c in conditions.items()}


def read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise CorrectionError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise CorrectionError(f"{path}: cannot be read: {err}") from None
    except json.JSONDecodeError as err:
        raise CorrectionError(f"{path}: not valid JSON: {err}") from None


def config_from_report(report: Mapping[str, Any], where: str) -> LearnConfig:
    """The :class:`LearnConfig` a ``report.json`` recorded (``config``); defaults for what it lacks."""
    recorded = report.get("config", {})
    if not isinstance(recorded, dict):
        raise CorrectionError(f"{where}: config: expected an object, got {recorded!r}")
    names = {f.name for f in fields(LearnConfig)}
    config = LearnConfig(**{k: v for k, v in recorded.items() if k in names})
    try:
        config.validate()
    except BtLearnerError as err:
        raise CorrectionError(f"{where}: config: {err}") from None
    return config


def report_demonstrations(report: Mapping[str, Any], folder: Path, demos_dir: Path | None = None,
                          where: str = REPORT_FILE) -> list[Demonstration]:
    """The demonstrations a report was learned from.

    Args:
        report: the parsed ``report.json``.
        folder: the report's folder (its ``demonstrations`` are relative to it).
        demos_dir: read these instead (a dataset or participant folder; only the report's
            ``participants`` when it names some that are there).
        where: the report, for messages.

    Raises:
        CorrectionError: the report lists none and no folder is given, or a listed file is missing.
    """
    if demos_dir is not None:
        demos = read_dataset(demos_dir).demonstrations
        participants = set(report.get("participants") or [])
        chosen = [d for d in demos if d.participant in participants]
        return chosen or demos
    listed = report.get("demonstrations") or []
    if not listed:
        raise CorrectionError(f"{where}: lists no demonstration files (learned from data in memory?); "
                              "give the folder of the demonstrations with --demos DIR")
    demos = []
    for entry in listed:
        path = Path(entry) if Path(entry).is_absolute() else folder / entry
        if not path.is_file():
            raise CorrectionError(f"{where}: demonstration {entry} is not there any more ({path}); "
                                  "give the folder of the demonstrations with --demos DIR")
        demos.append(read_demonstration(path))
    return demos


__all__ = ["CONDITIONS_FILE", "PHASES", "REPORT_FILE", "conditions_json", "config_from_report", "parse_conditions",
           "read_json", "report_demonstrations"]
