"""Demonstrations on disk: the dataset contract.

A demonstration set is a folder with one CSV file per demonstration, in sub-folders per participant:
``DATASET/<participant>/<demo>.csv``. Columns: ``t`` (seconds, strictly increasing), ``action`` (the
label active at that sample; empty = none), then one column per feature (float; empty or ``nan`` =
not observed). An optional ``DATASET/task.yaml`` names the goal and the manually defined necessary
conditions used for the N_cs metric (:mod:`bt_learner_ros.data.task`).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

from bt_learner_ros.data.files import atomic_write_text
from bt_learner_ros.data.task import TASK_FILE, TaskSpec, read_task
from bt_learner_ros.errors import DatasetError

TIME_COLUMN = "t"
ACTION_COLUMN = "action"
MAX_ABS_FEATURE = 1e6
"""The largest magnitude of a feature value, metres (1000 km): larger values (``1e308``, ``inf``) are not
measurements, and their squares overflow the variances of the method. ``t`` must only be finite."""


@dataclass
class Demonstration:
    """One recorded demonstration.

    Attributes:
        participant: who demonstrated (the sub-folder name).
        name: the demonstration's name (the file stem).
        t: sample times, seconds, shape (T,), strictly increasing.
        actions: the active action label per sample, shape (T,), ``""`` = none.
        feature_names: the F feature names, in column order.
        values: feature values, shape (T, F), metres for distances, NaN = not observed.
        source: the file it was read from ("" when built in memory), for error messages.
    """

    participant: str
    name: str
    t: np.ndarray
    actions: np.ndarray
    feature_names: list[str]
    values: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        self.actions = np.asarray(self.actions, dtype=object)
        self.values = np.asarray(self.values, dtype=float).reshape(len(self.t), len(self.feature_names))
        if self.actions.shape != self.t.shape:
            raise DatasetError(
                f"{self.label}: expected one action label per sample ({len(self.t)}), got {len(self.actions)}"
            )

    @property
    def label(self) -> str:
        """``participant/name``."""
        return f"{self.participant}/{self.name}" if self.participant else self.name

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    def feature(self, name: str) -> np.ndarray:
        """The series of one feature, shape (T,)."""
        try:
            return self.values[:, self.feature_names.index(name)]
        except ValueError as err:
            raise DatasetError(f"{self.label}: no feature {name!r}") from err


@dataclass
class DemonstrationSet:
    """All demonstrations found under a folder, with the task description when there is one."""

    root: Path
    demonstrations: list[Demonstration]
    task: TaskSpec | None = None

    def participants(self) -> list[str]:
        """Participant names in sorted order."""
        return sorted({d.participant for d in self.demonstrations})

    def of_participant(self, participant: str) -> list[Demonstration]:
        return [d for d in self.demonstrations if d.participant == participant]


def _parse_float(cell: str, path: Path, row: int, column: str, limit: float = math.inf) -> float:
    """A cell as a float: empty or ``nan`` is NaN; anything else must be a number of magnitude <= ``limit``."""
    text = cell.strip()
    if text == "" or text.lower() == "nan":
        return math.nan
    try:
        value = float(text)
    except ValueError as err:
        raise DatasetError(f"{path}: row {row}, column {column!r}: expected a number, got {cell!r}") from err
    if not abs(value) <= limit or math.isinf(value):
        bound = "a finite number" if math.isinf(limit) else f"a finite number of metres, at most {limit:g} in magnitude"
        raise DatasetError(f"{path}: row {row}, column {column!r}: expected {bound}, got {cell!r}")
    return value


def parse_demonstration(text: str, path: Path, participant: str = "", name: str = "") -> Demonstration:
    """Parse the CSV text of one demonstration; errors name ``path`` and the problem.

    Raises:
        DatasetError: the text is not a demonstration of the contract (and nothing else, whatever the text).
    """
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        return _parse_rows(reader, path, participant, name)
    except csv.Error as err:
        raise DatasetError(f"{path}: line {reader.line_num}: not valid CSV ({err})") from err


def _parse_rows(reader: Iterator[list[str]], path: Path, participant: str, name: str) -> Demonstration:
    try:
        header = next(reader)
    except StopIteration as err:
        raise DatasetError(f"{path}: empty file, expected a header with columns t, action, <features>") from err
    header = [h.strip() for h in header]
    for required in (TIME_COLUMN, ACTION_COLUMN):
        if required not in header:
            raise DatasetError(f"{path}: missing column {required!r} (header is {', '.join(header)})")
    if len(set(header)) != len(header):
        duplicates = sorted({h for h in header if header.count(h) > 1})
        raise DatasetError(f"{path}: duplicate columns {duplicates}")
    t_index, a_index = header.index(TIME_COLUMN), header.index(ACTION_COLUMN)
    feature_indices = [i for i in range(len(header)) if i not in (t_index, a_index)]
    feature_names = [header[i] for i in feature_indices]
    times: list[float] = []
    actions: list[str] = []
    rows: list[list[float]] = []
    for row_number, row in enumerate(reader, start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise DatasetError(f"{path}: row {row_number}: expected {len(header)} cells, got {len(row)}")
        t = _parse_float(row[t_index], path, row_number, TIME_COLUMN)
        if math.isnan(t):
            raise DatasetError(f"{path}: row {row_number}: column 't' is empty")
        times.append(t)
        actions.append(row[a_index].strip())
        rows.append([_parse_float(row[i], path, row_number, header[i], MAX_ABS_FEATURE) for i in feature_indices])
    if not times:
        raise DatasetError(f"{path}: no samples")
    t_array = np.asarray(times)
    steps = np.diff(t_array)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0))
        raise DatasetError(
            f"{path}: column 't' must be strictly increasing; row {bad + 3} has t={t_array[bad + 1]} "
            f"after t={t_array[bad]}"
        )
    if not any(actions):
        raise DatasetError(f"{path}: no sample carries an action label")
    values = np.asarray(rows, dtype=float).reshape(len(times), len(feature_names))
    return Demonstration(participant, name or path.stem, t_array, np.asarray(actions, dtype=object),
                         feature_names, values, str(path))


def read_demonstration(path: str | Path, participant: str | None = None) -> Demonstration:
    """Read one demonstration CSV; the participant defaults to the parent folder's name."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise DatasetError(f"{path}: not a UTF-8 text file (byte 0x{err.object[err.start]:02x} at offset "
                           f"{err.start}); expected a demonstration CSV") from err
    except OSError as err:
        raise DatasetError(f"{path}: cannot read ({err.strerror})") from err
    return parse_demonstration(text, path, participant if participant is not None else path.parent.name,
                               path.stem)


def format_value(value: float) -> str:
    """A feature cell of the contract's CSV: ``repr`` of the float (round-trips exactly), ``""`` for NaN."""
    return "" if math.isnan(value) else repr(float(value))


def csv_header(feature_names: Sequence[str]) -> list[str]:
    """The header row of the contract's CSV: ``t``, ``action``, then the features."""
    return [TIME_COLUMN, ACTION_COLUMN, *feature_names]


def csv_row(t: float, action: str, values: Iterable[float]) -> list[str]:
    """One sample as a row of the contract's CSV (``t`` in seconds, feature values in metres, NaN empty).

    The one formatter of the format: :func:`demonstration_csv` and the recorder write their rows with it.
    """
    return [repr(float(t)), action, *(format_value(v) for v in values)]


def demonstration_csv(demo: Demonstration) -> str:
    """The CSV text of a demonstration, in the contract's layout."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(csv_header(demo.feature_names))
    for t, action, row in zip(demo.t, demo.actions, demo.values):
        writer.writerow(csv_row(t, action, row))
    return buffer.getvalue()


def write_demonstration(demo: Demonstration, path: str | Path) -> Path:
    """Write a demonstration atomically as contract CSV; returns the path."""
    path = Path(path)
    atomic_write_text(path, demonstration_csv(demo))
    return path


def demonstration_files(root: str | Path) -> list[Path]:
    """The demonstration CSVs under ``root`` (recursively), sorted; hidden files are skipped."""
    root = Path(root)
    return sorted(
        p for p in root.rglob("*.csv")
        if not any(part.startswith(".") for part in p.relative_to(root).parts)
    )


def read_dataset(root: str | Path) -> DemonstrationSet:
    """Read every demonstration under ``root`` and ``root/task.yaml`` when present.

    ``root`` may be a whole dataset (``root/<participant>/<demo>.csv``) or one participant's folder
    (``root/<demo>.csv``, the participant being the folder's name).
    """
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a folder of demonstrations")
    files = demonstration_files(root)
    if not files:
        raise DatasetError(f"{root}: no demonstration CSV files found")
    demos = [read_demonstration(p) for p in files]
    task = None
    for candidate in (root / TASK_FILE, root.parent / TASK_FILE):
        if candidate.is_file():
            task = read_task(candidate)
            break
    return DemonstrationSet(root, demos, task)


def action_sequence(actions: Sequence[str] | np.ndarray) -> list[str]:
    """The demonstrated actions in order: consecutive equal labels collapse, empty labels are skipped."""
    sequence: list[str] = []
    previous = None
    for label in actions:
        if label != previous and label:
            sequence.append(str(label))
        previous = label
    return sequence


def common_feature_names(demos: Iterable[Demonstration]) -> list[str]:
    """The features every demonstration has, in the first one's column order."""
    demos = list(demos)
    if not demos:
        return []
    shared = set(demos[0].feature_names)
    for demo in demos[1:]:
        shared &= set(demo.feature_names)
    return [n for n in demos[0].feature_names if n in shared]
