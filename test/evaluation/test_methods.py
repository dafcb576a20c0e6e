"""evaluation/methods.py: the paper's columns and our thresholds."""

from __future__ import annotations

from bt_learner_ros.evaluation.methods import THRESHOLDS, grid_methods, paper_methods


def test_grid_has_the_papers_columns() -> None:
    grid = grid_methods()
    assert len(grid) == 3 * 2 * 3 + 1
    assert [m.label for m in paper_methods("dt")] == ["VAD+DT"] * 2 + ["SSD+DT"] * 2 + ["VCA+DT"] * 2
    assert grid[-1].label == "ILBERT" and grid[-1].threshold is None
    restrictive, permissive = THRESHOLDS["vad"]
    assert restrictive < permissive
    assert THRESHOLDS["vca"][0] > THRESHOLDS["vca"][1]  # VCA: a more negative M admits more
