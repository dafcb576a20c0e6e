"""The recording core: naming, streaming to the journal, finalisation order, recovery after a crash."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from bt_learner_ros.data.dataset import read_demonstration
from bt_learner_ros.data.recording import (
    DemonstrationRecorder,
    RawTopic,
    finished_demonstrations,
    make_typestore,
    next_demonstration_name,
)
from bt_learner_ros.errors import RecordingError

STRING = "std_msgs/msg/String"


def cdr_string(store: object, text: str) -> bytes:
    msg = store.types[STRING](data=text)  # type: ignore[attr-defined]
    return bytes(store.serialize_cdr(msg, STRING))  # type: ignore[attr-defined]


def record(recorder: DemonstrationRecorder, participant: str = "alice", name: str = "", n: int = 4) -> None:
    recorder.start(participant, name)
    for i in range(n):
        recorder.set_label("Grasp" if i >= n // 2 else "")
        recorder.add_frame(10.0 + 0.1 * i, ["a", "b"], [float(i), math.nan])


def test_frames_take_the_label_sent_before_them_whatever_order_they_arrive_in(tmp_path: Path) -> None:
    # sent (after the start): reach frames at 1.0-1.2 s, the grasp label at 1.25 s, grasp frames at 1.3-1.4 s,
    # the drop label at 1.45 s. The recorder fell behind: it takes the grasp label before the reach frames
    # queued ahead of it, and the drop label before the last grasp frame.
    recorder = DemonstrationRecorder(tmp_path)
    recorder.set_label("Reach")
    t0 = recorder.start("alice", "demo1").started
    recorder.add_frame(10.0, ["a"], [0.0], sent=t0 + 1.0)
    recorder.set_label("Grasp", sent=t0 + 1.25)
    assert recorder.label == "Grasp"  # the latest label received (the status says it)
    recorder.add_frame(10.1, ["a"], [1.0], sent=t0 + 1.1)
    recorder.add_frame(10.2, ["a"], [2.0], sent=t0 + 1.2)
    recorder.add_frame(10.3, ["a"], [3.0], sent=t0 + 1.3)
    recorder.set_label("Drop", sent=t0 + 1.45)
    recorder.add_frame(10.4, ["a"], [4.0], sent=t0 + 1.4)
    recorder.add_frame(10.5, ["a"], [5.0], sent=t0 + 1.5)
    recorder.add_frame(10.6, ["a"], [6.0])  # no send time: the latest label
    demo = read_demonstration(recorder.stop().csv_path)
    assert list(demo.actions) == ["Reach", "Reach", "Reach", "Grasp", "Grasp", "Drop", "Drop"]


def test_frames_sent_before_the_start_are_not_part_of_the_demonstration(tmp_path: Path) -> None:
    # a recorder that fell behind gets, after the start, three frames the world sent before it asked for it
    recorder = DemonstrationRecorder(tmp_path)
    recorder.set_label("Reach")
    progress = recorder.start("alice", "demo1")
    t0 = progress.started
    assert recorder.sent_before_start(t0 - 0.01) and not recorder.sent_before_start(t0 + 0.01)
    assert not recorder.sent_before_start(None)  # no send time: recorded as it comes
    for k in range(3):
        recorder.add_frame(9.7 + 0.1 * k, ["a"], [-1.0], sent=t0 - 0.3 + 0.1 * k)
    for k in range(4):
        recorder.add_frame(10.0 + 0.1 * k, ["a"], [float(k)], sent=t0 + 0.1 * k)
    assert progress.before_start == 3 and progress.n_samples == 4
    demo = read_demonstration(recorder.stop().csv_path)
    assert demo.values[:, 0].tolist() == [0.0, 1.0, 2.0, 3.0]
    assert demo.t.tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3])


def test_next_name_continues_numbering(tmp_path: Path) -> None:
    assert next_demonstration_name(tmp_path, "alice") == "demo_001"
    (tmp_path / "alice").mkdir()
    (tmp_path / "alice" / "demo_006.csv").write_text("")
    (tmp_path / "alice" / "demo_009.mcap").mkdir()  # a bag left without its CSV still takes the number
    (tmp_path / "alice" / "other.csv").write_text("")
    assert next_demonstration_name(tmp_path, "alice") == "demo_010"
    assert finished_demonstrations(tmp_path) == ["alice/demo_006", "alice/other"]


def test_stop_writes_contract_csv_with_relative_time(tmp_path: Path) -> None:
    recorder = DemonstrationRecorder(tmp_path)
    record(recorder)
    recorder.add_frame(10.4, ["b", "a", "c"], [7.0, 5.0, 1.0])  # other names: mapped by name
    recorder.add_frame(10.4, ["a", "b"], [9.0, 9.0])  # t does not increase: kept out of the CSV
    assert recorder.progress.remapped == 1 and recorder.progress.skipped == 1
    finished = recorder.stop()
    assert finished.csv_path == tmp_path / "alice" / "demo_001.csv" and finished.bag_path is None
    assert finished.n_samples == 5
    demo = read_demonstration(finished.csv_path)
    assert demo.t.tolist() == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
    assert list(demo.actions) == ["", "", "Grasp", "Grasp", "Grasp"]
    assert demo.values[:, 0].tolist() == [0.0, 1.0, 2.0, 3.0, 5.0] and demo.values[4, 1] == 7.0
    assert math.isnan(demo.values[0, 1])
    assert not (tmp_path / ".recording" / "alice").exists()


def test_remapped_frame_keeps_known_features(tmp_path: Path) -> None:
    recorder = DemonstrationRecorder(tmp_path)
    recorder.start("alice")
    recorder.set_label("Grasp")
    recorder.add_frame(1.0, ["a", "b"], [1.0, 2.0])
    assert recorder.add_frame(1.5, ["b", "c"], [7.0, 3.0]) is False
    demo = read_demonstration(recorder.stop().csv_path)
    assert demo.feature_names == ["a", "b"]
    assert math.isnan(demo.values[1, 0]) and demo.values[1, 1] == 7.0


def test_unlabelled_stop_raises_and_writes_nothing(tmp_path: Path) -> None:
    recorder = DemonstrationRecorder(tmp_path)
    recorder.start("alice")
    recorder.add_frame(1.0, ["a"], [1.0])
    with pytest.raises(RecordingError, match="carries an action label"):
        recorder.stop()
    assert not recorder.recording and finished_demonstrations(tmp_path) == []
    assert not any(p.is_file() for p in tmp_path.rglob("*"))
    with pytest.raises(RecordingError, match="not recording"):
        recorder.stop()


def test_names_are_checked_and_never_overwritten(tmp_path: Path) -> None:
    recorder = DemonstrationRecorder(tmp_path)
    for bad in ("../x", ".hidden", "a/b", ""):
        with pytest.raises(RecordingError, match="participant name"):
            recorder.start(bad)
    record(recorder, name="demo_001")
    recorder.stop()
    with pytest.raises(RecordingError, match="exists already"):
        recorder.start("alice", "demo_001")


def test_bag_is_written_and_readable(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Reader

    store = make_typestore()
    recorder = DemonstrationRecorder(tmp_path, [RawTopic("/action_label", STRING)], store)
    recorder.start("alice")
    recorder.set_label("Grasp")
    recorder.write_raw("/action_label", 5_000_000_000, cdr_string(store, "Grasp"))
    recorder.add_frame(1.0, ["a"], [1.0])
    finished = recorder.stop()
    assert finished.bag_path == tmp_path / "alice" / "demo_001.mcap"
    with Reader(finished.bag_path) as reader:
        (conn, stamp, raw), = list(reader.messages())
        assert conn.topic == "/action_label" and stamp == 5_000_000_000
        assert store.deserialize_cdr(raw, STRING).data == "Grasp"  # type: ignore[attr-defined]


def test_recover_sets_an_interrupted_demonstration_aside(tmp_path: Path) -> None:
    store = make_typestore()
    recorder = DemonstrationRecorder(tmp_path, [RawTopic("/action_label", STRING)], store)
    record(recorder)
    recorder.stop()
    record(recorder)  # demo_002, never stopped: the process "dies" here
    recorder.flush()
    report = DemonstrationRecorder(tmp_path).recover()
    assert report.interrupted == ["alice/demo_002"] and report.rolled_forward == []
    assert finished_demonstrations(tmp_path) == ["alice/demo_001"]
    assert next_demonstration_name(tmp_path, "alice") == "demo_002"
    kept, = (tmp_path / ".recording" / "interrupted" / "alice").iterdir()
    assert (kept / "demo_002.csv.partial").read_text().startswith("t,action,a,b\n")
    assert DemonstrationRecorder(tmp_path).recover().interrupted == []  # idempotent


def test_recover_rolls_a_finalising_demonstration_forward(tmp_path: Path) -> None:
    """A kill after the journal was marked finalising but before the CSV rename: the demo is finished."""
    store = make_typestore()
    recorder = DemonstrationRecorder(tmp_path, [RawTopic("/action_label", STRING)], store)
    record(recorder)
    journal = tmp_path / ".recording" / "alice" / "demo_001"
    # do stop()'s work up to the renames, as a crash there would leave it
    recorder._csv.close()  # noqa: SLF001 - simulating the crash point
    recorder._bag.close()  # noqa: SLF001
    state = json.loads((journal / "journal.json").read_text())
    (journal / "journal.json").write_text(json.dumps({**state, "state": "finalising"}))
    (tmp_path / "alice").mkdir()
    (journal / "demo_001.mcap").rename(tmp_path / "alice" / "demo_001.mcap")  # the bag rename happened
    assert finished_demonstrations(tmp_path) == []  # no CSV yet: not finished
    report = DemonstrationRecorder(tmp_path).recover()
    assert report.rolled_forward == ["alice/demo_001"] and report.interrupted == []
    assert read_demonstration(tmp_path / "alice" / "demo_001.csv").n_samples == 4
    assert (tmp_path / "alice" / "demo_001.mcap" / "metadata.yaml").is_file()
    assert not journal.exists()
