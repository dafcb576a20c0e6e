"""data/files.py: atomic writes and output folders; a file in the way is an OutputError naming it."""

from __future__ import annotations

from pathlib import Path

import pytest

from bt_learner_ros.data.files import atomic_write_text, ensure_folder
from bt_learner_ros.errors import OutputError


def test_atomic_write_creates_folders_replaces_the_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "out.txt"
    atomic_write_text(target, "first\n")
    atomic_write_text(target, "second ünïcode\n")
    assert target.read_text(encoding="utf-8") == "second ünïcode\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.txt"]


def test_ensure_folder_makes_parents_and_accepts_an_existing_folder(tmp_path: Path) -> None:
    assert ensure_folder(tmp_path / "x" / "y") == tmp_path / "x" / "y" and (tmp_path / "x" / "y").is_dir()
    assert ensure_folder(tmp_path / "x") == tmp_path / "x"


def test_a_file_where_a_folder_is_meant_is_an_output_error_naming_it(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("keep")
    with pytest.raises(OutputError, match=r"/f: exists and is not a folder; expected an output folder"):
        ensure_folder(tmp_path / "f")
    with pytest.raises(OutputError, match=rf"/f/deeper: cannot be created: {tmp_path / 'f'} is a file"):
        atomic_write_text(tmp_path / "f" / "deeper" / "out.txt", "x")
    (tmp_path / "x").mkdir()
    with pytest.raises(OutputError, match=r"/x: is a folder, expected a file name to write"):
        atomic_write_text(tmp_path / "x", "x")
    assert (tmp_path / "f").read_text() == "keep"
