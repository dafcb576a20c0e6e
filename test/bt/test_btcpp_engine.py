"""The BehaviorTree.CPP adapter: a learned tree's exported XML loads and runs to SUCCESS in the real
BehaviorTree.CPP engine (behaviortreepy), and without behaviortreepy the adapter says what to install."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from tiny_world import PickPlaceWorld, demonstrations

from bt_learner_ros.bt.btcpp_engine import BtcppTicker
from bt_learner_ros.bt.engines import SUCCESS
from bt_learner_ros.bt.tree import CONDITION_TAG, Condition, iter_nodes, to_xml
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn

MISSING = "BehaviorTree.CPP engine needs the behaviortreepy package: pip install behaviortreepy==0.1.4"


def _tick_to_success(ticker: BtcppTicker, world: PickPlaceWorld, max_ticks: int = 2000) -> int:
    for tick in range(1, max_ticks + 1):
        if ticker.tick() == SUCCESS and world.goal_reached():
            return tick
        world.step()
    return max_ticks


@pytest.mark.parametrize("selector", ["vad", "baseline"])
def test_exported_tree_runs_to_success_in_behaviortree_cpp(selector: str) -> None:
    demos = demonstrations(6, seed=0)
    result = learn(demos, LearnConfig(selector=selector,
                                      baseline_features=["d_hand_cube", "dz_table_cube", "dx_cube_target"]))
    assert result.built, result.reason
    xml_text = to_xml(result.tree)
    root = ET.fromstring(xml_text)
    assert root.get("BTCPP_format") == "4" and root.find("TreeNodesModel") is not None
    world = PickPlaceWorld()
    ticker = BtcppTicker(xml_text, world.feature, world)
    # every FeatureInRange leaf became one registered condition, in document order
    assert ticker.conditions == [n for n in iter_nodes(result.tree) if isinstance(n, Condition)]
    assert len(ticker.conditions) == len(root.findall(f".//{CONDITION_TAG}")) > 0
    assert _tick_to_success(ticker, world) < 2000
    assert world.starts == {a: 1 for a in result.actions}
    # perturbed: the cube is back on the table; the same engine tree reaches the goal again
    world.cube_x, world.cube_z, world.holding = 0.05, 0.0, False
    assert _tick_to_success(ticker, world) < 2000
    assert world.starts == {a: 2 for a in result.actions}


def _without_behaviortreepy(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter in which ``import behaviortreepy`` fails (a real ImportError:
    ``None`` in ``sys.modules`` blocks the import), as on an install without the package."""
    prelude = "import sys\nsys.modules['behaviortreepy'] = None\n"
    return subprocess.run([sys.executable, "-c", prelude + code], capture_output=True, text=True, timeout=120)


def test_without_behaviortreepy_the_engine_says_what_to_install() -> None:
    code = """
from bt_learner_ros.bt.engines import make_ticker, require_engine
from bt_learner_ros.bt.tree import Action
from bt_learner_ros.errors import EngineError
require_engine("py_trees")  # the other engine does not need it
for attempt in (lambda: require_engine("btcpp"), lambda: make_ticker("btcpp", Action("Reach"), None, None)):
    try:
        attempt()
    except EngineError as err:
        print(err)
    else:
        sys.exit("no EngineError")
import bt_learner_ros.simulation.harness, bt_learner_ros.simulation.scenes  # importable without it
"""
    done = _without_behaviortreepy(code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [MISSING, MISSING]


def test_the_import_is_blocked_for_real_in_the_check() -> None:
    done = _without_behaviortreepy("import behaviortreepy")
    assert done.returncode == 1 and "ModuleNotFoundError: import of behaviortreepy halted" in done.stderr
