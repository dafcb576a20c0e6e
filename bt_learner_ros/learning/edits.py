"""Edits of learned conditions: their syntax, parsing them, applying them to the conditions.

The syntax of ``bt-learn edit`` and of the learner node's ``~/correct`` service:

- ``drop ACTION:pre|post:FEATURE`` -- remove one condition;
- ``widen ACTION:pre|post:FEATURE:MM`` -- widen a range by MM millimetres on each side (negative
  narrows it);
- ``add ACTION:pre|post:FEATURE:MIN:MAX`` -- add a condition (or replace its range), MIN and MAX in
  metres as in ``conditions.json``;
- ``forbid-object NAME`` -- remove every condition, of every action, on a feature of object NAME (the
  parts ``a`` and ``b`` of a feature name ``d_<a>_<b>``, ``dx_<a>_<b>``, ...,
  :func:`bt_learner_ros.data.features.mentions`).

:func:`parse_edit` / :func:`edit_from_option` read an edit, :func:`apply_edits` applies edits to
conditions in memory. Reading and writing the learned folder's files is
:mod:`bt_learner_ros.learning.learned_files`; rebuilding the tree, :mod:`bt_learner_ros.learning.corrections`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

from bt_learner_ros.data.features import mentions
from bt_learner_ros.errors import CorrectionError
from bt_learner_ros.learning.learned_files import PHASES
from bt_learner_ros.learning.ranges import ActionConditions

EDIT_KINDS = ("drop", "widen", "add", "forbid-object")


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


__all__ = ["EDIT_KINDS", "Edit", "apply_edits", "edit_from_option", "parse_edit"]
