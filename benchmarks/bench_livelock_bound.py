"""The measurement behind :data:`bt_learner_ros.bt.restarts.MAX_STARTS` (the executor's and the evaluation's
bound): how many times one action is started in runs that succeed.

Run: ``scripts/with_env.sh python benchmarks/bench_livelock_bound.py [--tasks trash stacking tidy]
[--style descend] [--seed 21] [--participants N]``

For each task it simulates the dataset (``bt-learn simulate --seed S --style STYLE``), learns every
participant's tree with the defaults, runs it in the evaluation's new scenes (undisturbed and disturbed at
a random moment of a random action) with the livelock bound lifted out of the way, and prints, over the
runs that succeed, how many reached each largest count of starts of one action, and the largest. A bound
at or below that largest count would cut a successful recovery short.
"""

from __future__ import annotations

import argparse
import tempfile
from collections import Counter
from pathlib import Path

import bt_learner_ros.simulation.harness as harness
from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.evaluation.runner import _participant_seed
from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn
from bt_learner_ros.simulation.demonstrations import simulate_dataset
from bt_learner_ros.simulation.scenes import make_scenes, run_scene
from bt_learner_ros.simulation.tasks import SKILL_STYLES, TASK_NAMES, get_task

UNBOUNDED = 1000
"""The bound while measuring: far above any count a run reaches within its time limit."""


def measure(task_name: str, style: str, seed: int, participants: int | None, folder: Path) -> Counter[int]:
    """Successful runs by the largest number of starts of one action in them."""
    simulate_dataset(task_name, folder, participants=participants, seed=seed, skill_style=style)
    dataset = read_dataset(folder)
    task = get_task(task_name, style)
    config = LearnConfig.from_options(task=dataset.task, seed=0, jitter_copies=task.jitter_copies,
                                      jitter_sigma=task.jitter_sigma)
    counts: Counter[int] = Counter()
    for participant in dataset.participants():
        result = learn(dataset.of_participant(participant), config)
        if not result.built or result.tree is None:
            continue
        for scene in make_scenes(task, _participant_seed(0, participant)):
            for perturbed in (False, True):
                run = run_scene(result.tree, task, scene, perturbed)
                if run.success:
                    counts[max(Counter(run.actions).values(), default=0)] += 1
    return counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", choices=TASK_NAMES, default=list(TASK_NAMES))
    parser.add_argument("--style", choices=SKILL_STYLES, default="descend")
    parser.add_argument("--seed", type=int, default=21)
    parser.add_argument("--participants", type=int, default=None, help="default: the task's")
    args = parser.parse_args()
    harness.LIVELOCK_STARTS = UNBOUNDED  # run_simulated reads the module's bound at each run
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.tasks:
            counts = measure(name, args.style, args.seed, args.participants, Path(tmp) / name)
            largest = max(counts, default=0)
            print(f"{name} ({args.style}): {sum(counts.values())} successful runs; by the most starts of one "
                  f"action: {dict(sorted(counts.items()))}; largest {largest} (bound {harness.LIVELOCK_STARTS} "
                  f"while measuring)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
