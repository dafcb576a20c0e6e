"""Crash-safe recording of demonstrations: the core of the recorder node (no rclpy, no messages).

A demonstration being recorded lives in a *journal folder* ``OUT/.recording/<participant>/<demo>/``:

- ``journal.json``      -- who/what is recorded and the journal's state (``recording``, then ``finalising``);
- ``<demo>.csv.partial`` -- the contract's CSV, one row per feature frame, streamed and flushed regularly;
- ``<demo>.mcap/``       -- the rosbag2 (MCAP) folder of the raw messages, streamed by ``rosbags``.

Stopping finalises in an order that makes every crash point safe: the CSV is flushed and fsynced, the
bag closed (footer + ``metadata.yaml``) and fsynced, the journal marked ``finalising`` (atomic write),
then the bag folder is renamed to ``OUT/<participant>/<demo>.mcap`` and, last, the CSV to
``OUT/<participant>/<demo>.csv``. "The CSV exists" therefore means "this demonstration is finished".

On start-up :meth:`DemonstrationRecorder.recover` looks at what a kill left behind:

- a journal marked ``finalising`` was stopped successfully up to its renames: they are completed
  (*rolled forward*) and the demonstration is finished;
- any other journal is an *interrupted* demonstration (never stopped): it is never presented as
  finished. Its folder is moved to ``OUT/.recording/interrupted/<participant>/<demo>-<time>/`` for
  inspection and its name becomes free again.

CSV times: ``t`` is the frame's header stamp in seconds relative to the first sample of the
demonstration (the bag keeps the absolute stamps); a frame whose ``t`` does not increase is kept in the
bag but skipped in the CSV (counted in :attr:`RecordingProgress.skipped`).
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Mapping, Sequence

from bt_learner_ros.data.dataset import csv_header, csv_row
from bt_learner_ros.data.files import atomic_write_text, fsync_path, fsync_tree
from bt_learner_ros.errors import RecordingError

RECORDING_DIR = ".recording"
INTERRUPTED_DIR = "interrupted"
JOURNAL_FILE = "journal.json"
DEMO_PREFIX = "demo_"
BAG_SUFFIX = ".mcap"
CSV_SUFFIX = ".csv"
PARTIAL_SUFFIX = ".partial"
STATE_RECORDING = "recording"
STATE_FINALISING = "finalising"
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")
_NUMBERED_RE = re.compile(rf"^{DEMO_PREFIX}(\d+)$")


@dataclass(frozen=True)
class RawTopic:
    """A topic whose raw (CDR-serialized) messages go into the bag.

    Attributes:
        topic: absolute topic name, e.g. ``/features``.
        msgtype: ROS 2 type name, e.g. ``bt_learner_msgs/msg/FeatureFrame``.
    """

    topic: str
    msgtype: str


@dataclass(frozen=True)
class FinishedDemonstration:
    """A demonstration written to disk."""

    participant: str
    name: str
    csv_path: Path
    bag_path: Path | None
    n_samples: int

    @property
    def label(self) -> str:
        return f"{self.participant}/{self.name}"


@dataclass
class RecordingProgress:
    """The demonstration being recorded.

    Attributes:
        participant, name: what is recorded.
        n_samples: CSV rows written so far.
        n_labelled: rows carrying an action label.
        skipped: frames kept in the bag but not in the CSV (their ``t`` did not increase).
        remapped: frames whose feature names differed from the first frame's (mapped by name).
        before_start: frames sent before the start (:meth:`DemonstrationRecorder.sent_before_start`), not recorded.
        started: wall time of the start, seconds since the epoch.
    """

    participant: str
    name: str
    n_samples: int = 0
    n_labelled: int = 0
    skipped: int = 0
    remapped: int = 0
    before_start: int = 0
    started: float = field(default_factory=time.time)

    @property
    def label(self) -> str:
        return f"{self.participant}/{self.name}"


@dataclass(frozen=True)
class RecoveryReport:
    """What :meth:`DemonstrationRecorder.recover` found: finished by roll-forward, or set aside."""

    rolled_forward: list[str]
    interrupted: list[str]


def validate_name(kind: str, name: str) -> str:
    """Return ``name`` if it is a safe file/folder name (letters, digits, ``_.+-``), else raise."""
    if not _NAME_RE.match(name or ""):
        raise RecordingError(
            f"{kind} name must start with a letter or digit and contain only letters, digits and _.+-; got {name!r}"
        )
    return name


def finished_demonstrations(output_dir: str | Path) -> list[str]:
    """The finished demonstrations under ``output_dir`` as ``participant/demo``, sorted."""
    root = Path(output_dir)
    if not root.is_dir():
        return []
    found = []
    for participant in sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")):
        for csv_path in sorted(participant.glob(f"*{CSV_SUFFIX}")):
            if not csv_path.name.startswith("."):
                found.append(f"{participant.name}/{csv_path.stem}")
    return found


def demonstration_taken(output_dir: str | Path, participant: str, name: str) -> bool:
    """True when ``participant/name`` has a CSV or a bag on disk (finished, or a bag left behind)."""
    folder = Path(output_dir) / participant
    return (folder / f"{name}{CSV_SUFFIX}").exists() or (folder / f"{name}{BAG_SUFFIX}").exists()


def next_demonstration_name(output_dir: str | Path, participant: str) -> str:
    """``demo_NNN`` numbered one after the highest ``demo_NNN`` of ``participant`` (``demo_001`` first)."""
    folder = Path(output_dir) / participant
    highest = 0
    if folder.is_dir():
        for entry in folder.iterdir():
            stem = entry.name.removesuffix(CSV_SUFFIX).removesuffix(BAG_SUFFIX)
            match = _NUMBERED_RE.match(stem)
            if match:
                highest = max(highest, int(match.group(1)))
    return f"{DEMO_PREFIX}{highest + 1:03d}"


def _remove_if_empty(folder: Path) -> None:
    try:
        folder.rmdir()
    except OSError:  # not empty (another demonstration's journal), or gone
        pass


class _BagStream:
    """A rosbag2 MCAP bag written as messages come (bounded memory: rosbags flushes 1 MiB chunks)."""

    def __init__(self, path: Path, topics: Sequence[RawTopic], typestore: object) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        self.path = path
        self.writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections = {
            t.topic: self.writer.add_connection(t.topic, t.msgtype, typestore=typestore)  # type: ignore[arg-type]
            for t in topics
        }

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        self.writer.write(self.connections[topic], timestamp_ns, data)

    def close(self) -> None:
        self.writer.close()
        fsync_tree(self.path)


def make_typestore(custom_types: Mapping[str, str] | None = None) -> object:
    """A rosbags ROS 2 Jazzy type store with ``custom_types`` (``msgtype -> .msg text``) registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for msgtype, text in (custom_types or {}).items():
        types.update(get_types_from_msg(text, msgtype))
    if types:
        store.register(types)
    return store


class DemonstrationRecorder:
    """Records one demonstration at a time into ``output_dir``, crash-safely (see the module docstring).

    Args:
        output_dir: the dataset folder (``output_dir/<participant>/<demo>.csv``).
        topics: the raw topics written to the bag; empty or ``typestore=None`` = no bag.
        typestore: a rosbags type store knowing every topic's type (:func:`make_typestore`).

    Not thread-safe: the node calls it from one thread (its executor).
    """

    def __init__(self, output_dir: str | Path, topics: Sequence[RawTopic] = (),
                 typestore: object | None = None) -> None:
        self.output_dir = Path(output_dir)
        self.topics = list(topics)
        self.typestore = typestore
        self.label = ""
        self._labels: list[tuple[float, str]] = []  # (sent, label) of the labels sent after the last frame
        self._label_before = ""  # the label in effect for the last frame (before those)
        self.progress: RecordingProgress | None = None
        self._journal: Path | None = None
        self._csv: IO[str] | None = None
        self._csv_writer: "csv._writer | None" = None  # type: ignore[name-defined]
        self._bag: _BagStream | None = None
        self._names: list[str] | None = None
        self._index: dict[str, int] = {}
        self._t0: float | None = None
        self._last_t = -math.inf

    # -- paths -------------------------------------------------------------------------------------------
    @property
    def recording_root(self) -> Path:
        return self.output_dir / RECORDING_DIR

    @property
    def recording(self) -> bool:
        return self.progress is not None

    @property
    def bag_enabled(self) -> bool:
        return bool(self.topics) and self.typestore is not None

    def finished(self) -> list[str]:
        """The finished demonstrations on disk, as ``participant/demo``."""
        return finished_demonstrations(self.output_dir)

    # -- restart -----------------------------------------------------------------------------------------
    def recover(self) -> RecoveryReport:
        """Deal with journals a crash left behind: roll finalising ones forward, set the others aside."""
        rolled, interrupted = [], []
        if not self.recording_root.is_dir():
            return RecoveryReport(rolled, interrupted)
        for participant in sorted(p for p in self.recording_root.iterdir() if p.is_dir() and p.name != INTERRUPTED_DIR):
            for journal in sorted(d for d in participant.iterdir() if d.is_dir()):
                label = f"{participant.name}/{journal.name}"
                if self._state_of(journal) == STATE_FINALISING:
                    self._complete(participant.name, journal.name, journal)
                    rolled.append(label)
                else:
                    stamp = time.strftime("%Y%m%dT%H%M%S", time.localtime(journal.stat().st_mtime))
                    target = self.recording_root / INTERRUPTED_DIR / participant.name / f"{journal.name}-{stamp}"
                    suffix = 1
                    while target.exists():
                        suffix += 1
                        target = target.with_name(f"{journal.name}-{stamp}-{suffix}")
                    target.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(journal, target)
                    interrupted.append(label)
            _remove_if_empty(participant)
        return RecoveryReport(rolled, interrupted)

    @staticmethod
    def _state_of(journal: Path) -> str:
        try:
            return str(json.loads((journal / JOURNAL_FILE).read_text(encoding="utf-8")).get("state", ""))
        except (OSError, ValueError, AttributeError):
            return ""

    def _complete(self, participant: str, name: str, journal: Path) -> Path:
        """The renames of finalisation (idempotent): bag first, CSV last, then the journal goes."""
        folder = self.output_dir / participant
        folder.mkdir(parents=True, exist_ok=True)
        bag_tmp, bag_final = journal / f"{name}{BAG_SUFFIX}", folder / f"{name}{BAG_SUFFIX}"
        csv_tmp, csv_final = journal / f"{name}{CSV_SUFFIX}{PARTIAL_SUFFIX}", folder / f"{name}{CSV_SUFFIX}"
        if bag_tmp.exists() and not bag_final.exists():
            os.replace(bag_tmp, bag_final)
            fsync_path(folder)
        if csv_tmp.exists():
            os.replace(csv_tmp, csv_final)
            fsync_path(folder)
        shutil.rmtree(journal, ignore_errors=True)
        _remove_if_empty(journal.parent)
        return csv_final

    # -- recording ---------------------------------------------------------------------------------------
    def start(self, participant: str, name: str = "") -> RecordingProgress:
        """Start recording ``participant/name`` (``name`` empty = the next free ``demo_NNN``)."""
        if self.progress is not None:
            raise RecordingError(f"already recording {self.progress.label}; stop it first")
        validate_name("participant", participant)
        name = validate_name("demonstration", name) if name else next_demonstration_name(self.output_dir, participant)
        if demonstration_taken(self.output_dir, participant, name):
            raise RecordingError(f"{participant}/{name} exists already in {self.output_dir}; not overwriting")
        journal = self.recording_root / participant / name
        if journal.exists():  # a leftover that recover() did not see (it runs at start-up only)
            shutil.rmtree(journal)
        journal.mkdir(parents=True)
        atomic_write_text(journal / JOURNAL_FILE, json.dumps({
            "participant": participant, "demonstration": name, "state": STATE_RECORDING,
            "started": time.time(), "bag": self.bag_enabled,
        }))
        self._journal = journal
        self._csv = open(journal / f"{name}{CSV_SUFFIX}{PARTIAL_SUFFIX}", "w", encoding="utf-8", newline="")
        self._csv_writer = csv.writer(self._csv, lineterminator="\n")
        bag_path = journal / f"{name}{BAG_SUFFIX}"
        self._bag = _BagStream(bag_path, self.topics, self.typestore) if self.bag_enabled else None
        self._names, self._index, self._t0, self._last_t = None, {}, None, -math.inf
        self.progress = RecordingProgress(participant, name)
        return self.progress

    def set_label(self, label: str, sent: float | None = None) -> None:
        """The action being demonstrated from now on (``""`` = none); kept across demonstrations.

        Args:
            label: the action.
            sent: when the label was sent (seconds, the clock of the frames' ``sent``: DDS's source
                timestamp). Frames sent before it keep the label before it, whatever order the two topics
                arrive in (see :meth:`add_frame`). None: from the next frame on.
        """
        self.label = label.strip()
        if sent is None:
            self._labels, self._label_before = [], self.label
        else:
            self._labels.append((sent, self.label))
            self._labels.sort(key=lambda entry: entry[0])

    def _label_at(self, sent: float | None) -> str:
        """The label in effect when a frame was sent: the latest label sent before it (the current label for a
        frame without a send time). The labels before the one in effect are dropped (frames come in order)."""
        if sent is None:
            return self.label
        passed = [i for i, (at, _) in enumerate(self._labels) if at <= sent]
        if passed:
            self._label_before = self._labels[passed[-1]][1]
            del self._labels[:passed[-1] + 1]
        return self._label_before

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Append a raw (CDR) message of ``topic`` to the bag, when recording with a bag."""
        if self._bag is not None:
            self._bag.write(topic, timestamp_ns, data)

    def sent_before_start(self, sent: float | None) -> bool:
        """Whether a message sent at ``sent`` (seconds since the epoch: DDS's source timestamp, the sender's
        clock) was sent before the demonstration being recorded started. A recorder that falls behind still
        has the frames queued ahead of its start, which belong to no demonstration: a fast replay, whose
        world stops its own frames when it asks for the start, was recorded with 3 frames of the world
        before its first sample. False when not recording or without a send time."""
        progress = self.progress
        return progress is not None and sent is not None and sent < progress.started

    def add_frame(self, stamp: float, names: Sequence[str], values: Sequence[float],
                  sent: float | None = None) -> bool:
        """Add one feature frame as a CSV row labelled with the action demonstrated when it was sent.

        Labels and frames travel on two topics, and a recorder that falls behind takes a label before the
        frames queued ahead of it: labelled by arrival, the last samples of a reach were recorded as the
        grasp's (12 samples on a loaded machine). With send times, each frame gets the label sent last
        before it.

        Args:
            stamp: the frame's header stamp, seconds.
            names, values: the features (metres; NaN = not observed), same length.
            sent: when the frame was sent (seconds, the clock of :meth:`set_label`'s ``sent``); None: the
                current label. A frame sent before the start is not recorded (:meth:`sent_before_start`).

        Returns:
            False when the frame's feature names differ from the first frame's (it is mapped by
            name: missing features are NaN, new ones dropped), True otherwise. Ignored when not recording.
        """
        progress = self.progress
        if progress is None or self._csv_writer is None:
            return True
        if self.sent_before_start(sent):
            progress.before_start += 1
            return True
        if len(names) != len(values):
            raise RecordingError(f"frame has {len(names)} names but {len(values)} values")
        same = True
        if self._names is None:
            self._names = list(names)
            self._index = {n: i for i, n in enumerate(self._names)}
            self._t0 = stamp
            self._csv_writer.writerow(csv_header(self._names))
        elif len(names) != len(self._names) or list(names) != self._names:
            same = False
            progress.remapped += 1
            row = [math.nan] * len(self._names)
            for n, v in zip(names, values):
                i = self._index.get(n)
                if i is not None:
                    row[i] = v
            values = row
        t = stamp - (self._t0 or 0.0)
        if t <= self._last_t:
            progress.skipped += 1
            return same
        self._last_t = t
        label = self._label_at(sent)
        self._csv_writer.writerow(csv_row(t, label, values))
        progress.n_samples += 1
        if label:
            progress.n_labelled += 1
        return same

    def flush(self) -> None:
        """Flush the journal's CSV to the OS (called regularly while recording)."""
        if self._csv is not None:
            self._csv.flush()

    def stop(self, discard: bool = False) -> FinishedDemonstration | None:
        """Stop recording; write the demonstration (None when ``discard``).

        Raises:
            RecordingError: not recording, or no sample carries an action label (then nothing is written
                and the recording is over).
        """
        progress, journal = self.progress, self._journal
        if progress is None or journal is None:
            raise RecordingError("not recording")
        try:
            if discard or progress.n_labelled == 0:
                self._abort()
                if not discard:
                    raise RecordingError(
                        f"{progress.label}: none of its {progress.n_samples} samples carries an action label; "
                        "nothing written (publish the demonstrated action on action_label while recording)"
                    )
                return None
            assert self._csv is not None
            self._csv.flush()
            os.fsync(self._csv.fileno())
            self._csv.close()
            if self._bag is not None:
                self._bag.close()
            fsync_path(journal)
            state = json.loads((journal / JOURNAL_FILE).read_text(encoding="utf-8"))
            state["state"] = STATE_FINALISING
            atomic_write_text(journal / JOURNAL_FILE, json.dumps(state))
            csv_path = self._complete(progress.participant, progress.name, journal)
            bag_path = csv_path.with_suffix(BAG_SUFFIX) if self._bag is not None else None
            return FinishedDemonstration(progress.participant, progress.name, csv_path, bag_path, progress.n_samples)
        finally:
            self._reset()

    def _abort(self) -> None:
        if self._csv is not None:
            self._csv.close()
        if self._bag is not None:
            try:
                self._bag.writer.close()
            except Exception:  # the bag is thrown away anyway
                pass
        if self._journal is not None:
            shutil.rmtree(self._journal, ignore_errors=True)
            _remove_if_empty(self._journal.parent)

    def _reset(self) -> None:
        self.progress, self._journal, self._csv, self._csv_writer, self._bag = None, None, None, None, None
        self._names, self._index, self._t0, self._last_t = None, {}, None, -math.inf

    def close(self) -> None:
        """Shut down: a demonstration still recording stays in its journal (found interrupted on restart)."""
        if self._csv is not None:
            self._csv.flush()
            self._csv.close()
        self._reset()
