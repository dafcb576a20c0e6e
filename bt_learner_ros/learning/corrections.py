"""Correcting learned conditions without recording again: edits, validation, rebuilding the tree.

A person who sees a wrong condition (in the plots of :mod:`bt_learner_ros.learning.plots`, or in the executor's
``blocked:`` status) corrects it in ``conditions.json`` -- by hand, or with an :class:`Edit` -- and the
tree is rebuilt by backchaining alone (:func:`bt_learner_ros.learning.pipeline.build_from_conditions`). The action
models backchaining needs (effects, start values, transient flags, the initial state) come from the
demonstrations the conditions were learned from: ``report.json`` lists their files
(``demonstrations``, relative to its folder), or another folder is given.

Edits, in the syntax of ``bt-learn edit`` and of the learner node's ``~/correct`` service:

- ``drop ACTION:pre|post:FEATURE`` -- remove one condition;
- ``widen ACTION:pre|post:FEATURE:MM`` -- widen a range by MM millimetres on each side (negative
  narrows it);
- ``add ACTION:pre|post:FEATURE:MIN:MAX`` -- add a condition (or replace its range), MIN and MAX in
  metres as in ``conditions.json``;
- ``forbid-object NAME`` -- remove every condition, of every action, on a feature of object NAME (the
  parts ``a`` and ``b`` of a feature name ``d_<a>_<b>``, ``dx_<a>_<b>``, ...).

Every edit that is applied is recorded in ``report.json`` under ``edits`` (what, when, which
conditions changed), so a tree can always be traced back to its demonstrations and its corrections. A
correction that leaves a tree that cannot be built is refused, and nothing is written.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Mapping, Sequence

from bt_learner_ros.data.dataset import Demonstration, read_dataset, read_demonstration
from bt_learner_ros.data.features import mentions
from bt_learner_ros.errors import BtLearnerError
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import LearnResult, build_from_conditions, write_outputs
from bt_learner_ros.learning.preprocessing import align_actions, jitter
from bt_learner_ros.learning.ranges import ActionConditions

CONDITIONS_FILE = "conditions.json"
REPORT_FILE = "report.json"
EDIT_KINDS = ("drop", "widen", "add", "forbid-object")
PHASES = ("pre", "post")


class CorrectionError(BtLearnerError):
    """An edit or an edited conditions file is not valid, or leaves a tree that cannot be built."""


# ---------------------------------------------------------------------------------------------
# Edits.
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Edit:
    """One correction of the conditions (see the module doc).

    Attributes:
        kind: ``drop`` | ``widen`` | ``add`` | ``forbid-object``.
        action, phase, feature: the condition (``phase`` is ``pre`` or ``post``); empty for
            ``forbid-object``.
        widen_mm: millimetres added on each side (``widen``).
        low, high: the range, metres (``add``).
        obj: the object (``forbid-object``).
        given: the text it was parsed from (messages and the record quote it as given).
    """

    kind: str
    action: str = ""
    phase: str = ""
    feature: str = ""
    widen_mm: float = 0.0
    low: float = math.nan
    high: float = math.nan
    obj: str = ""
    given: str = field(default="", compare=False)

    def text(self) -> str:
        """The edit in the syntax :func:`parse_edit` reads, e.g. ``drop Drop-Trash:pre:dz_trash_trashcan``
        (as given when it was parsed)."""
        if self.given:
            return self.given
        if self.kind == "forbid-object":
            return f"forbid-object {self.obj}"
        where = f"{self.action}:{self.phase}:{self.feature}"
        if self.kind == "widen":
            return f"widen {where}:{self.widen_mm:g}"
        if self.kind == "add":
            return f"add {where}:{self.low!r}:{self.high!r}"
        return f"drop {where}"


def _number(text: str, what: str, edit: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CorrectionError(f"edit {edit!r}: {what} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise CorrectionError(f"edit {edit!r}: {what} must be a finite number, got {text!r}")
    return value


def edit_from_option(kind: str, value: str) -> Edit:
    """The edit of a ``bt-learn edit`` option: ``kind`` without dashes (``drop``, ...), ``value`` its argument.

    Raises:
        CorrectionError: an unknown kind, or a value not of the form of its kind.
    """
    value = value.strip()
    edit = f"{kind} {value}"
    if kind not in EDIT_KINDS:
        raise CorrectionError(f"edit {edit!r}: unknown kind {kind!r}; expected one of {', '.join(EDIT_KINDS)}")
    value = value.strip()
    if kind == "forbid-object":
        if not value or ":" in value or " " in value:
            raise CorrectionError(f"edit {edit!r}: expected forbid-object NAME (one object name)")
        return Edit(kind, obj=value, given=edit)
    forms = {"drop": "ACTION:pre|post:FEATURE", "widen": "ACTION:pre|post:FEATURE:MM",
             "add": "ACTION:pre|post:FEATURE:MIN:MAX"}
    parts = value.split(":")
    expected = {"drop": 3, "widen": 4, "add": 5}[kind]
    if len(parts) != expected or not all(parts[:3]):
        raise CorrectionError(f"edit {edit!r}: expected {kind} {forms[kind]}")
    action, phase, feature = parts[:3]
    if phase not in PHASES:
        raise CorrectionError(f"edit {edit!r}: expected pre or post after the action, got {phase!r}")
    if kind == "widen":
        return Edit(kind, action, phase, feature, widen_mm=_number(parts[3], "MM", edit), given=edit)
    if kind == "add":
        low, high = _number(parts[3], "MIN", edit), _number(parts[4], "MAX", edit)
        if low > high:
            raise CorrectionError(f"edit {edit!r}: expected MIN <= MAX, got [{low:g}, {high:g}]")
        return Edit(kind, action, phase, feature, low=low, high=high, given=edit)
    return Edit(kind, action, phase, feature, given=edit)


def parse_edit(text: str) -> Edit:
    """An edit from its text, ``KIND ARGUMENT`` (``drop Grasp-Trash:pre:d_hand_trash``; see the module doc).

    Raises:
        CorrectionError: naming the edit and what was expected.
    """
    kind, _, value = text.strip().partition(" ")
    kind = kind.lstrip("-")
    if not value.strip():
        raise CorrectionError(f"edit {text!r}: expected KIND ARGUMENT with KIND one of {', '.join(EDIT_KINDS)}")
    return edit_from_option(kind, value)


def _some(names: Sequence[str], limit: int = 6) -> str:
    """At most ``limit`` names, then how many there are in all."""
    shown = ", ".join(names[:limit]) or "none"
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def _format_range(low: float, high: float) -> str:
    return f"[{low:.4g}, {high:.4g}]"


def apply_edits(conditions: Mapping[str, ActionConditions], edits: Sequence[Edit],
                feature_names: Sequence[str]) -> tuple[dict[str, ActionConditions], list[list[str]]]:
    """Apply ``edits`` in order to a copy of ``conditions``.

    Args:
        conditions: action -> its conditions, ranges in metres.
        edits: the edits.
        feature_names: the demonstrations' features (an added condition must be on one of them).

    Returns:
        The edited conditions and, per edit, what it changed (one line per condition, e.g.
        ``Drop-Trash pre dz_trash_trashcan [-0.37, -0.33] dropped``).

    Raises:
        CorrectionError: an edit names an unknown action, a condition that is not there (drop, widen),
            an unknown feature or object, or leaves a range with min > max.
    """
    result = {a: ActionConditions(a, dict(c.pre), dict(c.post)) for a, c in conditions.items()}
    known = set(feature_names)
    changes: list[list[str]] = []
    for edit in edits:
        changed: list[str] = []
        if edit.kind == "forbid-object":
            if not any(mentions(f, edit.obj) for f in feature_names):
                raise CorrectionError(f"edit {edit.text()!r}: no feature of the demonstrations is on object "
                                      f"{edit.obj!r}")
            for action, c in result.items():
                for phase, ranges in (("pre", c.pre), ("post", c.post)):
                    for feature in [f for f in ranges if mentions(f, edit.obj)]:
                        changed.append(f"{action} {phase} {feature} {_format_range(*ranges.pop(feature))} dropped")
            changes.append(changed)
            continue
        if edit.action not in result:
            raise CorrectionError(f"edit {edit.text()!r}: unknown action {edit.action!r}; the actions are "
                                  f"{', '.join(result)}")
        ranges = getattr(result[edit.action], edit.phase)
        name = f"{edit.action} {edit.phase} {edit.feature}"
        if edit.kind == "add":
            if edit.feature not in known:
                raise CorrectionError(f"edit {edit.text()!r}: unknown feature {edit.feature!r}; the demonstrations "
                                      f"have {len(feature_names)} features, e.g. {', '.join(feature_names[:4])}")
            before = f" (was {_format_range(*ranges[edit.feature])})" if edit.feature in ranges else ""
            ranges[edit.feature] = (float(edit.low), float(edit.high))
            changed.append(f"{name} {_format_range(edit.low, edit.high)} added{before}")
        else:
            if edit.feature not in ranges:
                have = _some(list(ranges))
                raise CorrectionError(f"edit {edit.text()!r}: {edit.action} has no {edit.phase}-condition on "
                                      f"{edit.feature!r} (it has {have})")
            low, high = ranges[edit.feature]
            if edit.kind == "drop":
                del ranges[edit.feature]
                changed.append(f"{name} {_format_range(low, high)} dropped")
            else:
                delta = edit.widen_mm / 1000.0
                new = (low - delta, high + delta)
                if new[0] > new[1]:
                    raise CorrectionError(f"edit {edit.text()!r}: narrowing {_format_range(low, high)} by "
                                          f"{-edit.widen_mm:g} mm each side leaves min > max")
                ranges[edit.feature] = new
                changed.append(f"{name} {_format_range(low, high)} -> {_format_range(*new)}")
        changes.append(changed)
    return result, changes


# ---------------------------------------------------------------------------------------------
# Conditions files.
# ---------------------------------------------------------------------------------------------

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


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise CorrectionError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise CorrectionError(f"{path}: cannot be read: {err}") from None
    except json.JSONDecodeError as err:
        raise CorrectionError(f"{path}: not valid JSON: {err}") from None


# ---------------------------------------------------------------------------------------------
# The demonstrations and the configuration behind a learned tree.
# ---------------------------------------------------------------------------------------------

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


@dataclass
class Rebuilt:
    """A tree rebuilt from (edited) conditions.

    Attributes:
        result: the learning result (conditions, tree, plan, ...).
        demonstrations: the demonstrations the action models came from.
        report: the ``report.json`` that was written (or would be).
    """

    result: LearnResult
    demonstrations: list[Demonstration]
    report: dict


def rebuild(data: Any, where: str, demos: Sequence[Demonstration], config: LearnConfig) -> LearnResult:
    """Backchaining alone, from the content of a conditions file and the demonstrations.

    Raises:
        CorrectionError: the conditions are not valid for the demonstrations (see
            :func:`parse_conditions`), or no tree can be built from them (the reason).
    """
    demos = list(demos)
    aligned = align_actions(demos)  # as learn builds: action models from the recorded demonstrations
    conditions = parse_conditions(data, where, aligned.actions, aligned.feature_names)
    result = build_from_conditions(aligned, conditions, config, sources=[d.source for d in demos],
                                   n_demonstrations=len(demos) * (1 + config.jitter_copies))
    if not result.built:
        raise CorrectionError(f"{where}: no tree can be built from these conditions: {result.reason}")
    return result


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _write(result: LearnResult, out: Path, previous: Mapping[str, Any], edits: list[dict]) -> dict:
    """Write tree.xml, conditions.json and report.json; the report keeps what learning recorded
    (pre-selection, learning time) and the edits."""
    kept = {k: previous[k] for k in ("features_preselected", "seconds") if k in previous}
    extra = {**kept, "edits": edits}
    write_outputs(result, out, extra=extra)
    return json.loads((out / REPORT_FILE).read_text())


def build_conditions_file(conditions_path: Path | str, out: Path | str,
                          demos_dir: Path | str | None = None) -> Rebuilt:
    """``bt-learn build``: a tree from an edited conditions file, written to ``out``.

    The demonstrations and the configuration come from the ``report.json`` next to the conditions file
    (or ``demos_dir`` and the default configuration when there is none). The new report keeps the
    edits recorded so far and adds ``build CONDITIONS.json``.

    Raises:
        CorrectionError: see :func:`rebuild`; a missing report without ``demos_dir``.
    """
    conditions_path, out = Path(conditions_path), Path(out)
    report_path = conditions_path.parent / REPORT_FILE
    if report_path.is_file():
        report = _read_json(report_path)
        if not isinstance(report, dict):
            raise CorrectionError(f"{report_path}: expected an object")
        config = config_from_report(report, str(report_path))
    elif demos_dir is None:
        raise CorrectionError(f"{conditions_path}: no {REPORT_FILE} next to it to find the demonstrations and the "
                              "configuration; give the folder of the demonstrations with --demos DIR")
    else:
        report, config = {}, LearnConfig()
    demos = report_demonstrations(report, conditions_path.parent, Path(demos_dir) if demos_dir else None,
                                  str(report_path))
    data = _read_json(conditions_path)
    result = rebuild(data, str(conditions_path), demos, config)
    edits = list(report.get("edits") or [])
    edits.append({"edit": f"build {conditions_path.name}", "time": _now(), "source": str(conditions_path.resolve())})
    return Rebuilt(result, demos, _write(result, out, report, edits))


def correct(out_dir: Path | str, edits: Sequence[Edit | str], demos_dir: Path | str | None = None) -> Rebuilt:
    """``bt-learn edit`` and the learner node's ``~/correct``: edit ``conditions.json`` and rebuild.

    Reads ``out_dir/conditions.json`` and ``out_dir/report.json``, applies the edits in order, rebuilds
    the tree and writes the three files, the report with each edit recorded under ``edits``. On any
    error nothing is written.

    Raises:
        CorrectionError: a bad edit, conditions that do not match the demonstrations, or a tree that
            can no longer be built (the reason).
    """
    out = Path(out_dir)
    parsed = [e if isinstance(e, Edit) else parse_edit(e) for e in edits]
    if not parsed:
        raise CorrectionError("no edits given")
    report_path, conditions_path = out / REPORT_FILE, out / CONDITIONS_FILE
    report = _read_json(report_path)
    if not isinstance(report, dict):
        raise CorrectionError(f"{report_path}: expected an object")
    config = config_from_report(report, str(report_path))
    demos = report_demonstrations(report, out, Path(demos_dir) if demos_dir else None, str(report_path))
    data = _read_json(conditions_path)
    augmented = jitter(demos, config.jitter_copies, config.jitter_sigma, config.seed) if config.jitter_copies else demos
    aligned = align_actions(augmented)
    conditions = parse_conditions(data, str(conditions_path), aligned.actions, aligned.feature_names)
    edited, changes = apply_edits(conditions, parsed, aligned.feature_names)
    where = f"after {'; '.join(e.text() for e in parsed)}"
    result = rebuild(conditions_json(edited), where, demos, config)
    recorded = list(report.get("edits") or [])
    stamp = _now()
    for edit, changed in zip(parsed, changes):
        recorded.append({"edit": edit.text(), "time": stamp, "changes": changed})
    return Rebuilt(result, demos, _write(result, out, report, recorded))


__all__ = [
    "CorrectionError", "Edit", "Rebuilt", "apply_edits", "build_conditions_file", "conditions_json",
    "config_from_report", "correct", "edit_from_option", "parse_conditions", "parse_edit",
    "rebuild", "report_demonstrations",
]
