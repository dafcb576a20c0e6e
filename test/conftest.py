"""Shared test set-up.

Every pytest session talks DDS on a domain of its own and only on this machine, so parallel runs and
other ROS users on the network never see each other: the session takes the highest ROS_DOMAIN_ID in
1..101 whose lock file (in the temporary folder) no other session holds, and holds it until it ends.
Two sessions drawing a domain from their process ids (as this file did before) share one now and then,
and then the same test of both (same namespaces, same topics) cross-talks: a test got the answer of
another session's learner. Counting down from 101 also keeps clear of sessions that still draw 1..100
from their process ids. A ROS_DOMAIN_ID set by the caller is kept.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import IO

import pytest

_DOMAIN_LOCK: IO[bytes] | None = None


def _free_domain() -> str:
    """The highest DDS domain in 1..101 (the range that is safe on Linux) that no other session holds."""
    global _DOMAIN_LOCK
    for domain in range(101, 0, -1):
        handle = open(Path(tempfile.gettempdir()) / f"bt_learner_ros_test_domain_{domain}.lock", "ab")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _DOMAIN_LOCK = handle  # held (open) for the whole session; the system releases it at exit
        return str(domain)
    return str(1 + os.getpid() % 100)


if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = _free_domain()
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


@pytest.fixture(scope="session")
def stacking(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small simulated stacking dataset (2 participants x 6 demonstrations, with task.yaml); read-only."""
    from bt_learner_ros.simulation.demonstrations import simulate_dataset

    root = tmp_path_factory.mktemp("eval") / "stacking"
    simulate_dataset("stacking", root, participants=2, demos=6, seed=0)
    return root
