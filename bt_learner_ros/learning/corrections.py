"""Correcting learned conditions without recording again: rebuilding the tree from edited conditions.

A person who sees a wrong condition (in the plots of :mod:`bt_learner_ros.learning.plots`, or in the executor's
``blocked:`` status) corrects it in ``conditions.json`` -- by hand (``bt-learn build``), or with an edit
(:mod:`bt_learner_ros.learning.edits`: ``bt-learn edit``, the learner node's ``~/correct``) -- and the
tree is rebuilt by backchaining alone (:func:`bt_learner_ros.learning.pipeline.build_from_conditions`). The action
models backchaining needs (effects, start values, transient flags, the initial state) come from the
demonstrations the conditions were learned from: ``report.json`` lists their files
(``demonstrations``, relative to its folder), or another folder is given
(:mod:`bt_learner_ros.learning.learned_files`).

Every edit that is applied is recorded in ``report.json`` under ``edits`` (what, when, which
conditions changed), so a tree can always be traced back to its demonstrations and its corrections. A
correction that leaves a tree that cannot be built is refused, and nothing is written.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Mapping, Sequence

from bt_learner_ros.data.dataset import Demonstration
from bt_learner_ros.errors import CorrectionError
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.edits import EDIT_KINDS, Edit, apply_edits, edit_from_option, parse_edit
from bt_learner_ros.learning.learned_files import (
    CONDITIONS_FILE,
    PHASES,
    REPORT_FILE,
    conditions_json,
    config_from_report,
    parse_conditions,
    read_json,
    report_demonstrations,
)
from bt_learner_ros.learning.pipeline import LearnResult, build_from_conditions, write_outputs
from bt_learner_ros.learning.preprocessing import align_actions, jitter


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
        report = read_json(report_path)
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
    data = read_json(conditions_path)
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
    report = read_json(report_path)
    if not isinstance(report, dict):
        raise CorrectionError(f"{report_path}: expected an object")
    config = config_from_report(report, str(report_path))
    demos = report_demonstrations(report, out, Path(demos_dir) if demos_dir else None, str(report_path))
    data = read_json(conditions_path)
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


__all__ = [  # the edits and the files are re-exported: callers of this module keep their imports
    "CONDITIONS_FILE", "CorrectionError", "EDIT_KINDS", "Edit", "PHASES", "REPORT_FILE", "Rebuilt", "apply_edits",
    "build_conditions_file", "conditions_json", "config_from_report", "correct", "edit_from_option",
    "parse_conditions", "parse_edit", "rebuild", "report_demonstrations",
]
