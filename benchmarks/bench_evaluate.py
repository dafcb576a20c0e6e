"""Benchmark: the whole Tables 1-4 grid (18 configurations + baseline) on both simulated tasks.

    scripts/with_env.sh python benchmarks/bench_evaluate.py [--execute] [--workers N]

Simulates the paper-sized datasets (trash 19 x 3, stacking 10 x 6) into a temporary folder, then runs
the grid on each and prints wall-clock times. Target: the grid on both tasks, with execution
(``--execute``: the default learner in 10 new scenes per participant, the paper's columns in 3, each
undisturbed and perturbed, plus the demonstrated scene), under 2 minutes on this 2-core machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bt_learner_ros.commands.evaluate import GRID_PAPER_SCENES
from bt_learner_ros.data.dataset import read_dataset
from bt_learner_ros.evaluation.methods import grid_methods
from bt_learner_ros.evaluation.runner import evaluate
from bt_learner_ros.simulation.demonstrations import simulate_dataset

TARGET_SECONDS = 120.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--execute", action="store_true", help="also run every built tree in the world")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    total = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for task in ("trash", "stacking"):
            started = time.perf_counter()
            simulate_dataset(task, Path(tmp) / task)
            simulated = time.perf_counter() - started
            dataset = read_dataset(Path(tmp) / task)
            started = time.perf_counter()
            evaluation = evaluate(dataset, grid_methods(), execute=args.execute, workers=args.workers,
                                  paper_scenes=GRID_PAPER_SCENES, progress=False)
            seconds = time.perf_counter() - started
            total += seconds
            runs = len(evaluation.methods) * len(evaluation.participants)
            learn = sum(p.learn_seconds for m in evaluation.methods for p in m.participants)
            print(f"{task:9s} simulate {simulated:5.1f} s | grid {len(evaluation.methods)} methods x "
                  f"{len(evaluation.participants)} participants = {runs} runs in {seconds:5.1f} s "
                  f"(mean learn {learn / runs * 1000:.0f} ms/run, execute={args.execute})")
    verdict = "OK" if total < TARGET_SECONDS else "SLOW"
    print(f"grid on both tasks: {total:.1f} s (target < {TARGET_SECONDS:.0f} s) {verdict}")
    return 0 if total < TARGET_SECONDS else 1


if __name__ == "__main__":
    raise SystemExit(main())
