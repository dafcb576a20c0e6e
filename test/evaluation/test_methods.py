"""evaluation/methods.py: the paper's columns and our thresholds."""

from __future__ import annotations

from bt_learner_ros.evaluation.methods import THRESHOLDS, default_method, grid_methods, paper_methods
from bt_learner_ros.learning.config import LearnConfig


def test_grid_has_the_papers_columns_and_our_default_first() -> None:
    grid = grid_methods()
    assert len(grid) == 1 + 3 * 2 * 3 + 1
    assert grid[0] == default_method() and grid[0].label == "default" and not grid[0].paper
    assert all(m.paper for m in grid[1:])
    default = LearnConfig()
    assert (grid[0].selector, grid[0].threshold, grid[0].preselect) == (default.selector, None, "task")
    assert [m.label for m in paper_methods("dt")] == ["VAD+DT"] * 2 + ["SSD+DT"] * 2 + ["VCA+DT"] * 2
    assert grid[-1].label == "ILBERT" and grid[-1].threshold is None
    restrictive, permissive = THRESHOLDS["vad"]
    assert restrictive < permissive
    assert THRESHOLDS["vca"][0] > THRESHOLDS["vca"][1]  # VCA: a more negative M admits more
