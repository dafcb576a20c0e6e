"""``bt-learn simulate``: write a simulated demonstration set of one of the paper's tasks or the tidy-up task.

``bt-learn simulate --task {trash,stacking,tidy} --out DATASET [--participants N] [--demos M] [--seed S]
[--fixed-order] [--style {descend,lift}]``
writes ``DATASET/<participant>/<demo>.csv`` and ``DATASET/task.yaml`` (see
:func:`bt_learner_ros.simulation.demonstrations.simulate_dataset`). ``--style`` is the skill style
(:data:`~bt_learner_ros.simulation.tasks.SKILL_STYLES`), written to ``task.yaml`` as ``skill_style`` so
that ``bt-learn evaluate`` runs the robot's skills of the same style.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from bt_learner_ros.simulation.tasks import DEFAULT_SKILL_STYLE, SKILL_STYLES, TASK_NAMES, get_task

HELP = "write simulated human demonstrations of the paper's trash or stacking task, or of the tidy-up task"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", required=True, choices=TASK_NAMES, help="which task to demonstrate")
    parser.add_argument("--out", required=True, type=Path, help="dataset folder to write")
    parser.add_argument("--participants", type=int, default=None,
                        help="number of participants (default: the paper's, trash 19, stacking 10; tidy 10)")
    parser.add_argument("--demos", type=int, default=None,
                        help="demonstrations per participant (default: the paper's, trash 3, stacking 6; tidy 4)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (same seed, same dataset)")
    parser.add_argument("--fixed-order", action="store_true",
                        help="a task demonstrated in several orders (tidy: either piece first) in its first "
                             "order only (default: drawn per demonstration, every participant shows both)")
    parser.add_argument("--style", choices=SKILL_STYLES, default=DEFAULT_SKILL_STYLE,
                        help="skill style: descend = the reach stops above the object, the grasp descends and "
                             "closes (default); lift = the reach ends at the grasp pose, the grasp closes and "
                             "lifts the object")


def run(args: argparse.Namespace) -> int:
    from bt_learner_ros.simulation.demonstrations import simulate_dataset

    started = time.perf_counter()
    dataset = simulate_dataset(args.task, args.out, args.participants, args.demos, args.seed, args.fixed_order,
                               args.style)
    task = get_task(args.task, args.style)
    samples = sum(d.n_samples for d in dataset.demonstrations)
    print(f"{args.task} ({args.style} style): {len(dataset.participants())} participants x "
          f"{len(dataset.demonstrations) // max(1, len(dataset.participants()))} demonstrations, "
          f"{len(task.feature_names)} features, {samples} samples, "
          f"{len(task.necessary_conditions)} necessary conditions -> {args.out} "
          f"({time.perf_counter() - started:.1f} s)", file=sys.stdout)
    return 0
