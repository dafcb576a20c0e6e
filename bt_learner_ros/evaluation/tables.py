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
    ("exec", "exec_success", "{:.2f}"),
    ("exec+p", "exec_success_perturbed", "{:.2f}"),
)


def _cell(value: float, fmt: str) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else fmt.format(value)


def _threshold_text(method: Method) -> str:
    return "multiple" if method.threshold is None else f"{method.threshold:g}"


def _table_rows(methods: Sequence[MethodResult]) -> tuple[list[str], list[str], list[list[str]]]:
    """(group labels per column, thresholds per column, value rows) for ``methods``."""
    groups = [m.method.label for m in methods]
    thresholds = [_threshold_text(m.method) for m in methods]
    has_exec = any(not math.isnan(m.exec_success) for m in methods)
    rows = []
    for name, attribute, fmt in ROWS:
        if attribute.startswith("exec") and not has_exec:
            continue
        rows.append([name] + [_cell(getattr(m, attribute), fmt) for m in methods])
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
    with pre-selection and the baseline (Tables 3/4); other methods in a table of their own."""
    task = evaluation.task or "dataset"
    plain = [m for m in evaluation.methods if m.method.preselect == "none" and m.method.selector != "baseline"]
    order = {"dt": 0, "corr": 1}
    combined = sorted((m for m in evaluation.methods
                       if m.method.preselect in order and m.method.selector != "baseline"),
                      key=lambda m: (("vad", "ssd", "vca").index(m.method.selector), order[m.method.preselect]))
    baseline = [m for m in evaluation.methods if m.method.selector == "baseline"]
    tables = []
    number = {"trash": (1, 3), "stacking": (2, 4)}.get(task)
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
    exec_note = ("exec / exec+p: share of participants whose tree reached the goal in the simulated world, "
                 "undisturbed / with an object knocked away mid-task (no tree built = failure)")
    if any(not math.isnan(m.exec_success) for m in evaluation.methods):
        parts.append(exec_note)
    parts.append(f"{len(evaluation.participants)} participants, {evaluation.seconds:.1f} s")
    return "\n\n".join(parts)


def evaluation_markdown(evaluation: Evaluation) -> str:
    """``evaluation.md``: the tables in Markdown."""
    lines = [f"# Evaluation: {evaluation.task} ({evaluation.dataset})", "",
             f"{len(evaluation.participants)} participants; settings: `{json.dumps(evaluation.settings)}`; "
             f"{evaluation.seconds:.1f} s.", ""]
    for title, methods in paper_tables(evaluation):
        lines += [f"## {title}", "", markdown_table(methods), ""]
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
