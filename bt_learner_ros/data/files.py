"""Crash-safe file writing: atomic text writes and fsync helpers, used by every part that writes files.

A file written with :func:`atomic_write_text` is either the old one or the whole new one after a crash
or power cut (temporary file in the same folder, flushed and fsynced, renamed over the target, the
folder fsynced).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from bt_learner_ros.errors import OutputError


def ensure_folder(path: str | Path) -> Path:
    """Create the folder ``path`` (and its parents) if needed; returns it.

    Raises:
        OutputError: ``path`` (or a parent) exists and is not a folder, or cannot be created.
    """
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as err:
        blocking = Path(err.filename) if err.filename else path
        while blocking != blocking.parent and not blocking.is_file():  # the file that is in the way
            blocking = blocking.parent
        where = "exists and is not a folder" if blocking == path else f"cannot be created: {blocking} is a file"
        raise OutputError(f"{path}: {where}; expected an output folder") from err
    except OSError as err:
        raise OutputError(f"{path}: cannot create the output folder ({err.strerror})") from err
    return path


def fsync_path(path: Path) -> None:
    """fsync a file, or a folder's entries (so renames and new files inside it survive a power cut)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_tree(folder: Path) -> None:
    """fsync every file directly inside ``folder``, then the folder itself."""
    for entry in folder.iterdir():
        if entry.is_file():
            fsync_path(entry)
    fsync_path(folder)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a crash leaves either the old file or the whole new one.

    The text goes to a temporary file in the same folder, is flushed and fsynced, then renamed over
    ``path``; the folder is fsynced so the rename itself survives a power cut.

    Raises:
        OutputError: ``path`` is a folder, or its folder cannot be created (a file is in the way).
    """
    path = Path(path)
    ensure_folder(path.parent)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder, expected a file name to write")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, path)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise
    fsync_path(path.parent)
