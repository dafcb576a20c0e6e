"""The paper's tables from an evaluation: plain text, Markdown (``evaluation.md``) and JSON (``evaluation.json``).

Tables follow the paper's layout: rows N_cs, N_sbb, N_nbt (plus our execution rows), columns method x
threshold.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from bt_learner_ros.data.files import atomic_write_text
from bt_learner_ros.evaluation.methods import Method
from bt_learner_ros.evaluation.runner import Evaluation, MethodResult

ROWS: tuple[tuple[str, str, str], ...] = (
    ("N_cs", "n_cs", "{:.2f}"),
    ("N_sbb", "n_sbb", "{:.2f}"),
    ("N_nbt", "n_nbt", "{:.0f}"),
    ("N_cs tree", "n_cs_tree", "{:.2f}"),
    ("distractors", "distractors", "{:.2f}"),
    ("replay loo", "replay_agreement", "{:.2f}"),
    ("skipped loo", "actions_skipped", "{:.0f}"),
    ("exec", "exec_success", "{:.2f}"),
    ("exec+p", "exec_success_perturbed", "{:.2f}"),
    ("livelocks", "livelocks", "{:.0f}"),
    ("livelocks+p", "livelocks_perturbed", "{:.0f}"),
    ("exec demo", "demo_success", "{:.2f}"),
    ("exec+p demo", "demo_success_perturbed", "{:.2f}"),
)
"""Rows of the tables: the paper's three, ours (N_cs of the conditions in the tree, the share of the tree's
conditions on distractors; for our default, leaving each demonstration out, the lowest agreement per action
of the tree replayed on it and the action segments it skips: :mod:`bt_learner_ros.learning.replay`), and
execution -- in new scenes (the headline; with the runs that ended as a livelock counted apart, undisturbed
and perturbed) and, secondary, in the participant's demonstrated scene (the earlier protocol)."""
EXECUTION_ROWS = frozenset(attribute for _, attribute, _ in ROWS if "success" in attribute or "livelock" in attribute)
"""The rows that exist only when the trees were run."""
EXEC_NOTE = ("exec / exec+p: share of runs in new scenes (start poses drawn anew, distractors displaced, the "
             "robot's nominal skills, marker noise and occlusions) in which the tree returned SUCCESS with the "
             "goal holding, undisturbed / with one disturbance at a random moment of a random action (object "
             "knocked out of the hand during a carry, moved during its reach, taken back out of its container "
             "after its release, or the carry's target moved); livelocks / livelocks+p: runs (a count over all "
             "participants) that ended because one action was started over and over without the tree "
             "succeeding; exec demo / exec+p demo: the earlier protocol, the participant's demonstrated scene "
             "with skills fitted to the demonstrator, success when the goal held at some tick; no tree built = "
             "failure")


def _cell(value: float, fmt: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else fmt.format(value)


def _threshold_text(method: Method) -> str:
    if method.threshold is None:
        return "multiple" if method.selector == "baseline" else "auto"  # the default chooses it from the data
    return f"{method.threshold:g}"


def _table_rows(methods: Sequence[MethodResult]) -> tuple[list[str], list[str], list[list[str]]]:
    """(group labels per column, thresholds per column, value rows) for ``methods``."""
    groups = [m.method.label for m in methods]
    thresholds = [_threshold_text(m.method) for m in methods]
    has_exec = any(not math.isnan(m.exec_success) for m in methods)
    rows = []
    for name, attribute, fmt in ROWS:
        values = [getattr(m, attribute) for m in methods]
        if attribute in EXECUTION_ROWS and not has_exec:
            continue
        if name not in ("N_cs", "N_sbb", "N_nbt") and all(v is None or math.isnan(v) for v in values):
            continue  # a row of ours with nothing to show (no distractor list, no demonstrated scene, ...)
        rows.append([name] + [_cell(v, fmt) for v in values])
    return groups, thresholds, rows


def format_table(methods: Sequence[MethodResult], title: str = "") -> str:
    """A plain-text table in the paper's layout: a method row, a threshold row, then N_cs, N_sbb, N_nbt
    (and the execution rows when trees were run)."""
    groups, thresholds, rows = _table_rows(methods)
    header_group = ["", *[g if i == 0 or groups[i - 1] != g else "" for i, g in enumerate(groups)]]
    header_threshold = ["threshold", *thresholds]
    table = [header_group, header_threshold, *rows]
    widths = [max(len(r[c]) for r in table) for c in range(len(header_threshold))]
    lines = [title] if title else []
    for row in table:
        lines.append("  ".join(cell.rjust(w) if c else cell.ljust(w) for c, (cell, w) in enumerate(zip(row, widths))))
    return "\n".join(lines)


def markdown_table(methods: Sequence[MethodResult]) -> str:
    """The same table as Markdown: columns ``method threshold``, rows N_cs, N_sbb, N_nbt (+ execution)."""
    groups, thresholds, rows = _table_rows(methods)
    header = ["", *[f"{g} {t}" for g, t in zip(groups, thresholds)]]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] + ["---:"] * len(groups)) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def paper_tables(evaluation: Evaluation) -> list[tuple[str, list[MethodResult]]]:
    """The evaluation's methods grouped as the paper's tables: no pre-selection (Tables 1/2), then
    with pre-selection and the baseline (Tables 3/4); our default first, in a table of its own."""
    task = evaluation.task or "dataset"
    style = evaluation.settings.get("skill_style", "descend")
    if style != "descend":  # not the paper's recordings: no "Table 1-4" numbers
        task = f"{task} ({style} style)"
    ours = [m for m in evaluation.methods if not m.method.paper]
    paper = [m for m in evaluation.methods if m.method.paper]
    plain = [m for m in paper if m.method.preselect == "none" and m.method.selector != "baseline"]
    order = {"dt": 0, "corr": 1}
    combined = sorted((m for m in paper
                       if m.method.preselect in order and m.method.selector != "baseline"),
                      key=lambda m: (("vad", "ssd", "vca").index(m.method.selector), order[m.method.preselect]))
    baseline = [m for m in paper if m.method.selector == "baseline"]
    tables = []
    if ours and evaluation.settings.get("camera"):
        tables.append((f"Through the camera: {task}, the default learner on "
                       f"{', '.join(evaluation.participants)} x {evaluation.settings.get('n_scenes')} new scenes, "
                       "exact features beside", ours))
    elif ours:
        tables.append((f"Default: {task}, `bt-learn learn` with no options (not in the paper)", ours))
    number = {"trash": (1, 3), "stacking": (2, 4)}.get(task)  # the paper's tables (descend style only)
    if plain:
        name = f"Table {number[0]}" if number else "Condition selection"
        tables.append((f"{name}: {task}, condition selection (no pre-selection)", plain))
    if combined or baseline:
        name = f"Table {number[1]}" if number else "Pre-selection"
        tables.append((f"{name}: {task}, feature pre-selection + condition selection", combined + baseline))
    return tables


def format_evaluation(evaluation: Evaluation) -> str:
    """Every table of the evaluation as plain text."""
    parts = [format_table(methods, title) for title, methods in paper_tables(evaluation)]
    if any(not math.isnan(m.exec_success) for m in evaluation.methods):
        parts.append(EXEC_NOTE)
        agreement = [m.engine_agreement for m in evaluation.methods if not math.isnan(m.engine_agreement)]
        if agreement:
            runs = sum(p.engine_runs for m in evaluation.methods for p in m.participants)
            parts.append(f"py_trees and BehaviorTree.CPP agree on {np.mean(agreement):.0%} of {runs} runs "
                         "executed in both")
    parts.append(f"{len(evaluation.participants)} participants, {evaluation.seconds:.1f} s")
    return "\n\n".join(parts)


def evaluation_markdown(evaluation: Evaluation) -> str:
    """``evaluation.md``: the tables in Markdown."""
    lines = [f"# Evaluation: {evaluation.task} ({evaluation.dataset})", "",
             f"{len(evaluation.participants)} participants; settings: `{json.dumps(evaluation.settings)}`; "
             f"{evaluation.seconds:.1f} s.", ""]
    for title, methods in paper_tables(evaluation):
        lines += [f"## {title}", "", markdown_table(methods), ""]
    if any(not math.isnan(m.exec_success) for m in evaluation.methods):
        lines += [EXEC_NOTE + ".", ""]
    return "\n".join(lines)


def write_evaluation(evaluation: Evaluation, out: Path | str) -> tuple[Path, Path]:
    """Write ``evaluation.json`` and ``evaluation.md`` into ``out``; returns both paths."""
    out = Path(out)
    json_path, md_path = out / "evaluation.json", out / "evaluation.md"
    atomic_write_text(json_path, json.dumps(evaluation.to_json(), indent=2, allow_nan=False, default=_json_default)
                      + "\n")
    atomic_write_text(md_path, evaluation_markdown(evaluation))
    return json_path, md_path


def _json_default(value: object) -> object:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")
