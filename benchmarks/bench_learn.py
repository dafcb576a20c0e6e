"""Benchmark of :func:`bt_learner_ros.learning.pipeline.learn` at the stacking task's size, and at ten times the
demonstrations.

Run: ``scripts/with_env.sh python benchmarks/bench_learn.py [--repeats 3]``

The data are simulated stacking demonstrations of one participant (97 features; the simulator's
demonstrations have 400-600 samples each). For every selector and pre-selection it prints the median
learning time over the repeats (no pre-selection cache is passed, so every figure includes the
pre-selection), for 6 demonstrations as :func:`learn` runs by default -- with the replay of
the tree on its demonstrations (:mod:`bt_learner_ros.learning.replay`) -- and without it
(``replay=False``), and for 60 demonstrations without it, and the ratio of the two times without it;
then, for the default, the time of leaving each demonstration out (``bt-learn learn``, ``check`` and
``evaluate`` do that, :func:`learn` does not).
Targets: under 1 s per learn at 6 demonstrations, the replay included; learning 60 demonstrations at
most 12 times 6. The replay itself grows with the samples times the tree's size: at 60 demonstrations
the paper's SSD without pre-selection builds a tree of 1849 nodes, whose replay on the 26664 samples
takes 4.4 s of CPU time (measured), against 0.1 s for the default's 279-node tree on 6 demonstrations.
"""

from __future__ import annotations

from dataclasses import replace

import argparse
import statistics
import sys
import time

from bt_learner_ros.learning.config import LearnConfig
from bt_learner_ros.learning.pipeline import learn
from bt_learner_ros.learning.replay import leave_one_out
from bt_learner_ros.simulation.demonstrations import simulate_demonstration
from bt_learner_ros.simulation.tasks import get_task

COMBINATIONS = ([("vad", "task")] + [(s, p) for s in ("vad", "ssd", "vca") for p in ("none", "dt", "corr")]
                + [("baseline", "none")])
"""The default (``LearnConfig()``: VAD on the ``task`` pre-selection, automatic threshold) first, then the
paper's selectors and pre-selections at their default thresholds."""


def _time(demos, config: LearnConfig, repeats: int, replay: bool = True) -> float:
    seconds = []
    for _ in range(repeats):
        started = time.perf_counter()
        learn(demos, config, replay=replay)
        seconds.append(time.perf_counter() - started)
    return statistics.median(seconds)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    task = get_task("stacking")
    baseline = task.task_spec().extra.get("baseline_features")
    small = [simulate_demonstration(task, 0, k, 0) for k in range(6)]
    large = [simulate_demonstration(task, 0, k, 0) for k in range(60)]
    samples = sum(d.n_samples for d in small)
    print(f"stacking, one participant: {len(small)} demonstrations x {len(small[0].feature_names)} features, "
          f"{samples} samples ({samples // len(small)} per demonstration); 10x: {len(large)} demonstrations")
    learn(small, LearnConfig(preselect="dt"))  # warm-up: imports (sklearn, scipy)
    print(f"{'selector':9s} {'preselect':9s} {'6 demos [s]':>12s} {'no replay':>10s} {'60, no replay':>13s} "
          f"{'ratio':>6s} {'nodes':>6s}")
    worst_small, worst_ratio = 0.0, 0.0
    for selector, preselect in COMBINATIONS:
        config = LearnConfig(selector=selector, preselect=preselect, baseline_features=baseline)
        if preselect != "task":
            config = replace(config.as_in_paper(), threshold=None if selector == "baseline" else
                             {"vad": 1e-3, "ssd": 1e-4, "vca": -1e-3}[selector])
        t_small = _time(small, config, args.repeats)
        t_plain = _time(small, config, args.repeats, replay=False)
        t_large = _time(large, config, max(1, args.repeats // 2), replay=False)
        nodes = learn(small, config, replay=False).n_nodes
        worst_small, worst_ratio = max(worst_small, t_small), max(worst_ratio, t_large / t_plain)
        print(f"{selector:9s} {preselect:9s} {t_small:12.3f} {t_plain:10.3f} {t_large:13.3f} {t_large / t_plain:6.1f} "
              f"{nodes:6d}")
    started = time.perf_counter()
    leave_one_out(small, LearnConfig())
    print(f"leaving each of the 6 demonstrations out (default, not part of learn): "
          f"{time.perf_counter() - started:.3f} s")
    print(f"slowest learn at 6 demonstrations (replay included): {worst_small:.3f} s (target < 1 s); "
          f"largest 60/6 ratio of learning: {worst_ratio:.1f} (target <= 12)")
    return 0 if worst_small < 1.0 and worst_ratio <= 12.0 else 1


if __name__ == "__main__":
    sys.exit(main())
