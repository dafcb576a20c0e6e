"""Shared test set-up.

Every pytest session talks DDS on a domain of its own (ROS_DOMAIN_ID drawn from the process id) and
only on this machine, so parallel runs and other ROS users on the network never see each other.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


@pytest.fixture(scope="session")
def stacking(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small simulated stacking dataset (2 participants x 6 demonstrations, with task.yaml); read-only."""
    from bt_learner_ros.simulation.demonstrations import simulate_dataset

    root = tmp_path_factory.mktemp("eval") / "stacking"
    simulate_dataset("stacking", root, participants=2, demos=6, seed=0)
    return root
