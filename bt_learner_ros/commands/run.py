"""``bt-learn run``: execute a learned tree in the simulated world and say where it gets stuck.

``bt-learn run OUT_DIR --task {trash,stacking,tidy} [--style {descend,lift}] [--seed S] [--time-limit T]
[--stuck-timeout T]`` ticks ``OUT_DIR/tree.xml`` at 10 Hz with the executor's core
(:class:`~bt_learner_ros.bt.executor.TreeExecutor`, the same stuck detection as the executor node) against
the simulated task world: the robot's skills end where the demonstrations ``report.json`` lists ended each
action, the scene is drawn from ``--seed``. ``--style`` is the robot's skill style
(:data:`~bt_learner_ros.simulation.tasks.SKILL_STYLES`, default ``descend``): give the style the
demonstrations were made in (``bt-learn simulate --style``, ``skill_style`` in the dataset's ``task.yaml``).
Prints the actions started and ``goal reached``, or where it got stuck with the condition that blocks
(``blocked: ...``) -- what ``bt-learn edit`` corrects. Exit 0 when the goal was reached, 1 when not, 2 on
bad input.

``--engine btcpp`` runs the exported XML in BehaviorTree.CPP instead (:mod:`bt_learner_ros.bt.btcpp_engine`,
needs the ``behaviortreepy`` package: without it, one line saying what to install and exit 2), with the
evaluation's run protocol (:func:`~bt_learner_ros.simulation.harness.run_simulated`: the run ends at the
first root SUCCESS, at the time limit, when nothing moves for a second, or when one action was started
:data:`~bt_learner_ros.simulation.harness.LIVELOCK_STARTS` times without the root succeeding), against the
same world: it prints the same first line, with the reason the run ended, and names no blocking condition
(the default engine does).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from bt_learner_ros.bt.engines import ENGINES
from bt_learner_ros.bt.restarts import MAX_STARTS
from bt_learner_ros.errors import BtLearnerError
from bt_learner_ros.simulation.tasks import DEFAULT_SKILL_STYLE, SKILL_STYLES, TASK_NAMES

if TYPE_CHECKING:
    from bt_learner_ros.bt.tree import Node
    from bt_learner_ros.simulation.world import World

HELP = "run a learned tree in the simulated world; name the condition that blocks when it gets stuck"
EXIT_NOT_REACHED = 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out_dir", type=Path, metavar="OUT_DIR", help="a folder with tree.xml and report.json")
    parser.add_argument("--task", choices=TASK_NAMES, required=True, help="the simulated task")
    parser.add_argument("--style", choices=SKILL_STYLES, default=DEFAULT_SKILL_STYLE,
                        help="the robot's skill style, as the demonstrations' (bt-learn simulate --style; "
                             f"default {DEFAULT_SKILL_STYLE})")
    parser.add_argument("--seed", type=int, default=0, help="the start scene")
    parser.add_argument("--demos", type=Path, default=None, metavar="DEMOS_DIR",
                        help="the demonstrations (default: the files report.json lists)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="simulated seconds (60)")
    parser.add_argument("--stuck-timeout", type=float, default=2.0,
                        help="no action running and no success for this long = stuck, simulated seconds (2)")
    parser.add_argument("--stuck-restarts", type=int, default=MAX_STARTS,
                        help=f"one action started this many times without success = stuck ({MAX_STARTS})")
    parser.add_argument("--engine", choices=ENGINES, default="py_trees",
                        help="py_trees: the executor's core (default); btcpp: the XML in BehaviorTree.CPP")


def run(args: argparse.Namespace) -> int:
    from bt_learner_ros.bt.engines import require_engine
    from bt_learner_ros.bt.tree import from_xml
    from bt_learner_ros.learning.corrections import REPORT_FILE, report_demonstrations
    from bt_learner_ros.simulation.tasks import get_task
    from bt_learner_ros.simulation.world import World, skill_geometry

    require_engine(args.engine)  # before anything is read: a missing engine is one line, exit 2
    tree_path, report_path = args.out_dir / "tree.xml", args.out_dir / REPORT_FILE
    if not tree_path.is_file():
        raise BtLearnerError(f"{tree_path}: no such file (learn or build a tree first)")
    try:
        report = json.loads(report_path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise BtLearnerError(f"{report_path}: cannot be read: {err}") from None
    tree = from_xml(tree_path.read_text())
    task = get_task(args.task, args.style)
    demos = report_demonstrations(report, args.out_dir, args.demos, str(report_path))
    world = World(task, seed=args.seed, geometry=skill_geometry(task, demos))
    if args.engine != "py_trees":
        return _run_in_engine(tree, world, args)
    return _run_in_executor(tree, world, args)


def _run_in_executor(tree: Node, world: World, args: argparse.Namespace) -> int:
    """Tick ``tree`` at 10 Hz with the executor's core against ``world``; print the outcome (module doc)."""
    from bt_learner_ros.bt.executor import STATE_SUCCESS, TreeExecutor

    names = world.feature_names
    executor = TreeExecutor(world, feature_timeout_s=1.0, clock=lambda: world.time,
                            stuck_timeout_s=args.stuck_timeout, stuck_restarts=args.stuck_restarts)
    executor.set_tree(tree)
    dt = 0.1
    try:
        while True:
            executor.features.update(dict(zip(names, world.features().tolist())), world.time)
            tick = executor.tick(world.time)
            if tick.state == STATE_SUCCESS and world.goal_reached():
                print(f"goal reached after {world.time:.1f} s: {' > '.join(world.started)}")
                return 0
            if tick.stuck_reason and tick.blocked:
                print(f"stuck after {world.time:.1f} s ({tick.stuck_reason}): {' > '.join(world.started)}")
                print(tick.blocked)
                return EXIT_NOT_REACHED
            if world.time >= args.time_limit:
                print(f"time limit ({args.time_limit:g} s): {' > '.join(world.started)}")
                return EXIT_NOT_REACHED
            world.step(dt)
    finally:
        executor.halt()


def _run_in_engine(tree: Node, world: World, args: argparse.Namespace) -> int:
    """Run ``tree`` in ``args.engine`` with the evaluation's protocol at 10 Hz; print the outcome (module doc)."""
    from bt_learner_ros.simulation.harness import run_simulated

    result = run_simulated(tree, world, time_limit=args.time_limit, tick_hz=10.0, engine=args.engine)
    actions = " > ".join(result.actions)
    if result.success:
        print(f"goal reached after {result.time:.1f} s: {actions}")
        return 0
    print(f"not reached after {result.time:.1f} s ({result.reason}): {actions}")
    return EXIT_NOT_REACHED
