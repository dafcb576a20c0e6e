"""bt/pictures.py: a picture of a tree is written, and it shows every node."""

from __future__ import annotations

import shutil
from pathlib import Path

from bt_learner_ros.bt.pictures import render_picture
from bt_learner_ros.bt.tree import Action, Condition, Control


def test_render_picture_writes_png_with_graphviz_else_the_dot_text(tmp_path: Path) -> None:
    tree = Control("ReactiveSequence", [Condition("d_hand_trash", 0.0, 0.05), Action("Grasp-Trash")], name="root")
    path = render_picture(tree, tmp_path)
    assert path.parent == tmp_path and path.is_file()
    if shutil.which("dot") is not None:
        assert path.name == "tree.png" and path.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    else:
        text = path.read_text()
        assert path.name == "tree.dot" and text.lstrip().startswith("digraph")
        assert "Grasp-Trash" in text and "d_hand_trash in [0, 0.05]" in text and "root" in text
