"""Fixtures of the world tests: the hand-written trees of :mod:`hand_trees`."""

from __future__ import annotations

import pytest
from hand_trees import stacking_tree, trash_tree

from bt_learner_ros.bt.tree import Node


@pytest.fixture
def correct_trash_tree() -> Node:
    return trash_tree()


@pytest.fixture
def correct_stacking_tree() -> Node:
    return stacking_tree()
